"""Route memory: what the robot has seen, in the world frame, and a cost-to-go route through it.

**A named addition to the method.** The paper's training-free variant lifts the pivot and
current maps into "a world BEV cost grid" and optimises 5 s rollouts on it; DESIGN.md's first
reading kept no memory beyond the carried pivot map. Measured on `dynanav85` that planner is
myopic: it drives toward the goal's bearing until a wall blocks it and then turns in place
looking for a way, so a robot that starts in a hospital side room, or behind a rack, rarely
finds the door (26 of 85 episodes never left the start area; docs/results/dynanav85/mpc.md).
This module adds the classic remedy of navigation stacks, kept separate and switchable
(`RouteConfig.enabled`; `NavigatorConfig.route=None` restores the memoryless planner):

* `RouteMemory.update` records, in a coarse world grid (default 0.2 m cells) anchored at the
  first pose, what each current frame *really* observes: ground cells a depth pixel meets
  (`grid.depth_ground`; the AC map's conservative shadow behind obstacles is not observation)
  with their current-map cost 1 - M_score,cur, and depth-lifted obstacle cells
  (`grid.depth_obstacles`, already inflated by the robot's half-width). A world cell is
  *blocked* when at least `blocked_share` of the fine body-frame cells falling in it this frame
  are blocked (a depth obstacle, or M_score,cur below tau: an obstacle hole, forbidden
  terrain); newer observations overwrite older ones. Nothing within `person_clearance` of a
  detected person is recorded: people move, and a remembered person would wall off a corridor
  long after they left.
* `RouteMemory.route` runs Dijkstra from the goal over that grid (8-connected; per metre
  1 + `cost_weight` * cost on observed ground, 1 + `cost_weight` * `unknown_cost` on ground
  never seen, plus `clearance_cost` * max(0, 1 - d / `clearance`) at distance d from the
  nearest blocked cell, blocked cells impassable), optimistic about the unknown as frontier
  planners are, on the crop that holds every observed cell, the robot and the goal plus
  `margin`. The clearance term, the decaying inflation of navigation costmaps, keeps the route
  off walls and through the middle of doors.
* `RouteGuide.body_field` resamples that cost-to-go into the current BEV grid; the MPC scores
  goal progress on it instead of on the straight-line distance (`MPPIPlanner.solve(field=)`),
  and the planner's view and rotation rules aim at the route point `view_distance` ahead
  instead of the goal itself (`TrainingFreePlanner.plan(route=)`).

The safety logic is untouched: feasibility, the current-map veto and every stop rule still read
the AC-map cost grid of the current step; the memory only tells the MPC which way is shorter.
"""

from __future__ import annotations

import dataclasses
import functools
import logging
import math

import numpy as np
import torch
import torch.nn.functional as F
from scipy.ndimage import distance_transform_edt
from scipy.sparse import csr_matrix

from recast_policy.acmap.bev import bev_cell_centres
from recast_policy.acmap.config import BEVConfig
from recast_policy.planning.kernel import grid_dijkstra

__all__ = ["RouteConfig", "RouteGuide", "RouteMemory", "bev_cells", "body_to_world", "world_to_body"]

log = logging.getLogger(__name__)

UNKNOWN, FREE, BLOCKED = 0, 1, 2
_NEIGHBOURS = ((0, 1), (1, 0), (1, 1), (1, -1))  # each undirected 8-neighbour edge once


def grid_graph(passable: np.ndarray, weight: np.ndarray, resolution: float) -> csr_matrix:
    """The route's 8-connected graph of a (h, w) window, each undirected edge once: an edge
    joins two passable neighbours (row-major cell indices), weighted by its length (m) times
    the mean of its ends' `weight`.

    Built straight in canonical CSR form (column indices sorted within each row, no
    duplicates): from cell i the edges of `_NEIGHBOURS` go to i + di w + dj, all greater
    than i, so sorting the directions by that offset sorts every row. These are the very
    arrays `csr_matrix((data, (rows, cols)))` builds through COO and a sort, without them.

    The route itself searches this graph without building it (`kernel.grid_dijkstra`); this
    is its reference, which the tests hand to scipy's dijkstra.
    """
    h, w = passable.shape
    if w < 2:  # the offsets' order below needs w >= 2; a one-column window has no sideways edges
        raise ValueError(f"the route window must be at least 2 cells wide, got shape {passable.shape}")
    dirs = sorted(_NEIGHBOURS, key=lambda d: d[0] * w + d[1])
    ok = np.zeros((h, w, len(dirs)), bool)
    wt = np.zeros((h, w, len(dirs)))
    for k, (di, dj) in enumerate(dirs):
        a = (slice(0, h - di), slice(max(0, -dj), w - max(0, dj)))  # cell (i, j)
        b = (slice(di, h), slice(max(0, dj), w + min(0, dj)))  # its neighbour (i + di, j + dj)
        ok[(*a, k)] = passable[a] & passable[b]
        wt[(*a, k)] = math.hypot(di, dj) * resolution * 0.5 * (weight[a] + weight[b])
    flat = ok.reshape(-1)  # cell-major, then direction: the CSR order
    itype = np.int32 if h * w < 2**31 else np.int64
    offsets = np.array([di * w + dj for di, dj in dirs], dtype=itype)
    cols = (np.arange(h * w, dtype=itype)[:, None] + offsets).reshape(-1)[flat]
    indptr = np.zeros(h * w + 1, itype)
    indptr[1:] = np.cumsum(flat, dtype=itype)[len(dirs) - 1 :: len(dirs)]  # edges before each row's end
    return csr_matrix((wt.reshape(-1)[flat], cols, indptr), shape=(h * w, h * w))


@functools.lru_cache(maxsize=4)
def _edge_lengths(resolution: float) -> np.ndarray:
    """(2,) the straight and diagonal edge lengths of `grid_graph`, computed as it does."""
    out = np.array([math.hypot(0, 1) * resolution, math.hypot(1, 1) * resolution])
    out.setflags(write=False)
    return out


def _point_along(path: np.ndarray, distance: float) -> np.ndarray:
    """The first vertex of the polyline `path` (K, 2) at least `distance` m along it from its
    start (its last vertex when it is shorter)."""
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    return path[min(int(np.searchsorted(arc, distance)), len(path) - 1)]


def proximity(free: np.ndarray, resolution: float, clearance: float) -> np.ndarray:
    """max(0, 1 - d / clearance) per cell of a 2-D grid, d the distance (m) from the cell to
    the nearest cell where `free` is False: the decaying inflation of navigation costmaps
    (the route's clearance cost, the MPC's optional wall-clearance term). All zero when
    `clearance` is 0 or every cell is free."""
    free = np.asarray(free, bool)
    if clearance <= 0 or free.all():
        return np.zeros(free.shape)
    d = distance_transform_edt(free) * resolution
    return np.clip(1.0 - d / clearance, 0.0, 1.0)


LANE_CONFINED = 1.5
"""Metres: the keep-right lane (`RouteConfig.lane_offset`) acts only on cells closer than this
to a blocked cell (corridors, aisles, doorways), not in open space, where nobody's path has a
middle; the reference path is drawn to the middle of that confined space."""
LANE_CENTRING = 2.0
"""Extra per-metre weight at a blocked cell's edge, falling linearly to 0 at `LANE_CONFINED`,
of the reference path's search (strong enough to pull it to a corridor's middle)."""
LANE_SKIP = 1.0
"""Metres of the reference path at each end that set no lane: at the robot's end it leads from
wherever the robot stands to the middle, at the goal's end the robot must reach the goal."""
LANE_REACH = 2.0
"""Metres from the reference path beyond which a cell gets no lane cost (another corridor)."""


def lane_penalty(free: np.ndarray, ref: np.ndarray, resolution: float, offset: float) -> np.ndarray:
    """(h, w) in [0, 1], the keep-right lane cost of each cell of a 2-D grid (rows world x,
    columns world y, as the route memory's) whose passable cells are `free`, against the
    reference path `ref` (K, 2) of integer cells, travelled from its first to its last.

    With s the signed distance (m) of a cell to the right of its nearest point of the path
    (its direction there taken over +-0.6 m), the cost is clip((offset - s) / offset, 0, 1):
    1 on the path and left of it, 0 from `offset` right of it on. It is 0 on cells farther than
    `LANE_CONFINED` from a blocked cell, than `LANE_REACH` from the path, on blocked cells, and
    where the nearest point lies within `LANE_SKIP` of either end of the path; all 0 for a
    path shorter than 2 * `LANE_SKIP` or an `offset` of 0."""
    free = np.asarray(free, bool)
    ref = np.asarray(ref, np.int64).reshape(-1, 2)
    out = np.zeros(free.shape)
    if offset <= 0 or len(ref) < 2:
        return out
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(ref, axis=0).T) * resolution)])
    keep = (arc >= LANE_SKIP) & (arc <= arc[-1] - LANE_SKIP)
    if not keep.any() or free.all():
        return out
    m = max(1, round(0.6 / resolution))
    idx = np.arange(len(ref))
    tan = (ref[np.minimum(idx + m, len(ref) - 1)] - ref[np.maximum(idx - m, 0)]).astype(float)
    tan /= np.maximum(np.linalg.norm(tan, axis=1, keepdims=True), 1e-9)
    on = np.ones(free.shape, bool)  # False on the kept path cells (the EDT's targets)
    tx, ty = np.zeros(free.shape), np.zeros(free.shape)
    k = idx[keep]
    on[ref[k, 0], ref[k, 1]] = False
    tx[ref[k, 0], ref[k, 1]], ty[ref[k, 0], ref[k, 1]] = tan[k, 0], tan[k, 1]
    d_path, (ni, nj) = distance_transform_edt(on, return_indices=True)
    rows, cols = np.indices(free.shape)
    rx, ry = rows - ni, cols - nj
    right = (rx * ty[ni, nj] - ry * tx[ni, nj]) * resolution  # (tx, ty) turned -90 degrees
    out = np.clip((offset - right) / offset, 0.0, 1.0)
    d_wall = distance_transform_edt(free) * resolution
    out[(d_wall > LANE_CONFINED) | (d_path * resolution > LANE_REACH) | ~free] = 0.0
    return out


def _path_cells(pred: np.ndarray, start: int, src: int, w: int) -> np.ndarray | None:
    """(K, 2) (row, col) cells of the path from flat cell `start` to `src` that the
    predecessors `pred` of a single-source search from `src` (grid `w` cells wide) hold; None
    when `start` was not reached."""
    nodes = [start]
    while nodes[-1] != src:
        nxt = int(pred[nodes[-1]])
        if nxt < 0 or len(nodes) > len(pred):
            return None
        nodes.append(nxt)
    n = np.array(nodes)
    return np.stack([n // w, n % w], -1)


def body_to_world(pose: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """World (x, y) of body-frame points (N, 2) of the frame at world `pose` (x, y, yaw)."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return np.stack([pose[0] + c * pts[:, 0] - s * pts[:, 1], pose[1] + s * pts[:, 0] + c * pts[:, 1]], -1)


def world_to_body(pose: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Body-frame (x, y) in the frame at world `pose` (x, y, yaw) of world points (..., 2); the
    inverse of `body_to_world`."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    d = np.asarray(pts, float) - np.asarray(pose[:2], float)
    return np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], -1)


@dataclasses.dataclass(frozen=True)
class RouteConfig:
    """Route memory settings (module docstring)."""

    enabled: bool = True
    resolution: float = 0.2
    """World cell size, m. Hospital doors leave ~0.6 m for the robot's centre once walls are
    inflated by its half-width: three cells."""
    extent: float = 80.0
    """Side (m) of the square world grid centred on the episode's first pose."""
    margin: float = 4.0
    """Metres of never-seen space around the observed cells, robot and goal that routes may use."""
    unknown_cost: float = 0.5
    """Cost in [0, 1] of ground never seen (per-metre weight 1 + cost_weight * unknown_cost).
    At 1.0 (session 46, `docs/results/dynanav85_avx512*/..._unknown1.*`), SR / CR / compliance
    on dynanav85 offsets 0-2: 80.0 / 65.9 / 95.3, 81.2 / 67.1 / 92.2, 70.6 / 74.1 / 93.8,
    against 84.7 / 72.9 / 92.2, 84.7 / 68.2 / 92.2, 76.5 / 69.4 / 95.3: SR lower at each."""
    cost_weight: float = 1.0
    """Per-metre weight of a cell's cost 1 - M_score,cur in the route length."""
    clearance: float = 0.4
    """Metres from a blocked cell within which ground costs extra, falling linearly from
    `clearance_cost` at the blocked cell to 0 (a named addition, the decaying inflation of
    navigation costmaps): without it the cheapest route hugs the inflated walls and cuts
    round door jambs, and the robot's 0.9 m body, whose middle and rear the camera cannot
    see, catches the jamb (traced in hospital 10 of dynanav85: 0.35 m off the door's centre,
    touching its right jamb). 0 disables it. Measured on dynanav85, SR / CR / compliance,
    offset 0: 60.0 / 65.9 / 78.1 at 0.4, 57.6 / 75.3 / 75.0 without (contact collisions 51
    to 24), 58.8 / 74.1 / 75.0 at 0.6; held-out offset 1: 62.4 / 62.4 / 78.1 at 0.4,
    57.6 / 65.9 / 78.1 without."""
    clearance_cost: float = 1.0
    """Extra per-metre weight next to a blocked cell (see `clearance`)."""
    blocked_share: float = 0.5
    """A world cell is blocked when this share of this frame's fine cells in it are blocked."""
    person_clearance: float = 1.0
    """Nothing within this distance (m) of a detected person's ground point is recorded.
    Known limit (session 11, `scripts/diag_route.py`): under a yield instruction a person's
    M^C hole reaches about 2 m, and the ring between 1 and 2 m is remembered as blocked ground;
    it walls the robot in (8 of the 11 dynanav85 episodes at offset 0 with a route outage of
    5 s or more are yield episodes, all failed). Clearing each person's whole hole instead was
    measured and not adopted (compliance 79.7 against 90.6)."""
    person_hole_free: float = 0.0
    """Metres round a detected person's ground point within which a cell the *map* blocked
    (`update(semantic=)`: M_score,cur below tau, not a depth obstacle) is recorded as observed
    ground at its cost instead of as blocked (a named addition, off by default: 0). Aimed at
    `person_clearance`'s known limit: a yielded-to person's M^C hole reaches about 2 m, and its
    ring beyond `person_clearance` walls the robot in the memory long after the person left.
    The MPC's grid still holds the hole, so the robot keeps away; only the route may plan
    through where the person stood. Measured and not adopted (session 16, at 2.5 on the 13
    yield episodes of each dynanav85 offset, `--instruction=yield`): SR 8 of 39 as without it
    (offset 0 2 -> 4, offset 1 5 -> 4, offset 2 1 -> 0), compliant 37 -> 31, with a collision
    31 -> 34: routed through where people stood, the robot meets the next ones there."""
    free_radius: float = 0.45
    """Cells within this distance (m) of the robot are passable for routing (the robot is
    there; inflated walls may claim its cell when it hugs one)."""
    goal_radius: float = 0.3
    """Cells within this distance (m) of the goal are passable (a goal next to furniture)."""
    view_distance: float = 1.5
    """The route point this far (m of path) ahead aims the view and rotation rules."""
    stale_after: int = 0
    """When no route exists, route once more with the blocked cells not observed in the last
    `stale_after` updates (the navigator updates once per Delta decision, 0.5 s) taken as
    never seen, the map's own blocks (`semantic`) excepted; 0 (the default) never retries.
    A named addition, measured and not adopted: a person the detector missed is remembered
    as an obstacle where it stood, and one in a doorway seals the room in the memory until
    the robot looks at the door again (hospital 8 of dynanav85, offset 0: no route from 11 s
    on, for 66 % of the decisions; 9 of the 17 failed hospital episodes had such outages).
    At 10 the outages vanish (hospital 8: 2 %) and the robots leave more rooms, but on
    dynanav85 offset 0 (session 14, AMD EPYC) SR / CR / compliance went from 68.2 / 74.1 /
    92.2 to 68.2 / 75.3 / 89.1: no episode changed its success, and two hospital yield
    episodes lost compliance. The retried routes change from one decision to the next (a
    door forgiven, then re-seen blocked), and the robot wanders between exits. Following the
    last route on instead (`NavigatorConfig.route_hold`) changed no success either."""
    lane_offset: float = 0.0
    """Metres right of the corridor's middle the route keeps to (a named addition, off by
    default: 0). People in corridors walk the middle, where shortest paths run: in
    `dynanav85` (offset 0, every other episode, 30 s of each crowd walking alone) people spend
    34 % fewer seconds within 0.6 m of the robot's shortest path shifted 0.7 m right than of
    the path itself. With it on, `route` first finds a reference path drawn to the middle of
    confined space (`LANE_CONFINED`), then charges every cell left of the line `lane_offset`
    right of it `lane_cost` per metre, in proportion (`lane_penalty`), and routes on that.
    Measured and not adopted (session 46, `python scripts/eval.py --method=mpc
    --suite=dynanav85 --workers=2 --set route.lane_offset=0.7`, offset 0,
    `docs/results/dynanav85_avx512/mpc_lane07.*`): SR / CR / compliance 76.5 / 74.1 / 93.8,
    exposure 8.5 s, against the defaults' 84.7 / 72.9 / 92.2, 7.6 s: 10 successes lost, all
    to the timeout, and 3 won; the collisions with people walking the route the other way stay (78 against
    77). Of the defaults' 61 first collisions with people, 28 begin within 2 m of the robot's
    start (`scripts/diag_plan_time.py`'s `start_zone`)."""
    lane_cost: float = 1.0
    """Extra per-metre weight of a cell on the reference path or left of it (see
    `lane_offset`), falling linearly to 0 at `lane_offset` right of it."""
    blocked_slope: float = 3.0
    """Cost-to-go growth per metre into blocked cells in the MPC's field (they are infeasible
    anyway; a finite slope keeps the field smooth where inflated walls and the coarse grid
    disagree)."""

    def __post_init__(self) -> None:
        for name in ("resolution", "extent", "view_distance"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"RouteConfig.{name} must be finite and > 0, got {v}")
        if not 0.0 <= self.unknown_cost <= 1.0:
            raise ValueError(f"RouteConfig.unknown_cost must be in [0, 1], got {self.unknown_cost}")
        if not 0.0 < self.blocked_share <= 1.0:
            raise ValueError(f"RouteConfig.blocked_share must be in (0, 1], got {self.blocked_share}")
        for name in (
            "margin",
            "cost_weight",
            "person_clearance",
            "person_hole_free",
            "free_radius",
            "goal_radius",
            "clearance",
            "clearance_cost",
            "stale_after",
            "lane_offset",
            "lane_cost",
        ):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"RouteConfig.{name} must be finite and >= 0, got {v}")


@dataclasses.dataclass(frozen=True)
class RouteGuide:
    """A route from the robot to the goal, in the world frame.

    Attributes:
        field: (h, w) cost-to-go (route metres) on the crop's cells, finite everywhere
            (blocked and unreachable cells are filled uphill from their nearest reachable one).
        origin: world (x, y) of the crop's cell (0, 0) corner.
        resolution: cell size, m.
        distance: route cost-to-go from the robot's position.
        path: (K, 2) world points of the route from the robot to the goal (cell centres, the
            goal itself last).
        view_point: world (x, y) of the route point `view_distance` ahead.
    """

    field: np.ndarray
    origin: tuple[float, float]
    resolution: float
    distance: float
    path: np.ndarray
    view_point: np.ndarray

    def to_body(self, points_world: np.ndarray, pose: np.ndarray) -> np.ndarray:
        """World points (..., 2) in the body frame of the world pose (x, y, yaw)."""
        return world_to_body(pose, points_world)

    def seen_from(self, xy: np.ndarray, view_distance: float) -> RouteGuide:
        """This route followed on from world point `xy` (the robot has moved since it was
        found): the view point `view_distance` m along the path from its point nearest `xy`,
        and the distance the field's cell under `xy` holds (the crop's edge cell beyond it)."""
        xy = np.asarray(xy, float).reshape(2)
        k = int(np.argmin(np.linalg.norm(self.path - xy, axis=1)))
        view = _point_along(np.concatenate([xy[None], self.path[k:]]), view_distance)
        ij = np.floor((xy - np.asarray(self.origin)) / self.resolution).astype(np.int64)
        ij = np.clip(ij, 0, np.array(self.field.shape) - 1)
        return dataclasses.replace(self, distance=float(self.field[ij[0], ij[1]]), view_point=view)

    def body_field(self, pose: np.ndarray, bev: BEVConfig) -> torch.Tensor:
        """(nx, ny) float32 cost-to-go at the BEV cell centres of the body frame at `pose`
        (bilinear; beyond the crop its border values)."""
        cx, cy = _cell_columns(bev)
        c, s = math.cos(pose[2]), math.sin(pose[2])
        wx = pose[0] + c * cx - s * cy
        wy = pose[1] + s * cx + c * cy
        h, w = self.field.shape
        # grid_sample, align_corners=False: -1 and 1 are the crop's outer edges.
        g = np.empty((len(cx), 2), np.float32)  # (gj, gi), rounded to float32 on assignment
        g[:, 1] = (wx - self.origin[0]) / (h * self.resolution) * 2.0 - 1.0  # rows: world x
        g[:, 0] = (wy - self.origin[1]) / (w * self.resolution) * 2.0 - 1.0  # cols: world y
        g = torch.from_numpy(g).view(1, bev.nx, bev.ny, 2)
        f = torch.from_numpy(self.field.astype(np.float32))[None, None]
        out = F.grid_sample(f, g, mode="bilinear", padding_mode="border", align_corners=False)
        return out[0, 0]


@functools.lru_cache(maxsize=4)
def bev_cells(bev: BEVConfig) -> np.ndarray:
    """(nx * ny, 2) float64 body-frame BEV cell centres (read-only)."""
    out = bev_cell_centres(bev, torch.float64).reshape(-1, 2).numpy()
    out.setflags(write=False)
    return out


@functools.lru_cache(maxsize=4)
def _cell_columns(bev: BEVConfig) -> tuple[np.ndarray, np.ndarray]:
    """`bev_cells`' x and y columns, each contiguous (nx * ny,) float64 (read-only)."""
    cells = bev_cells(bev)
    out = np.ascontiguousarray(cells[:, 0]), np.ascontiguousarray(cells[:, 1])
    for a in out:
        a.setflags(write=False)
    return out


class RouteMemory:
    """World-frame observation memory and Dijkstra route (module docstring). One per episode:
    call `reset` between episodes."""

    def __init__(self, cfg: RouteConfig | None = None, bev: BEVConfig | None = None) -> None:
        self.cfg = cfg or RouteConfig()
        self.bev = bev or BEVConfig()
        self._cells = bev_cells(self.bev)
        self.n = math.ceil(self.cfg.extent / self.cfg.resolution)
        self.reset()

    def reset(self) -> None:
        """Forget everything (a new episode)."""
        self.origin: np.ndarray | None = None  # world (x, y) of cell (0, 0)'s corner
        self.state = np.zeros((self.n, self.n), np.int8)
        self.cost = np.zeros((self.n, self.n), np.float32)
        self.semantic = np.zeros((self.n, self.n), bool)
        """Blocked by the map itself (an obstacle hole, a keep-away zone, forbidden ground), not
        by a depth obstacle."""
        self.updates = 0
        """Frames recorded so far (`update` calls that wrote cells)."""
        self.stamp = np.zeros((self.n, self.n), np.int32)
        """The value of `updates` when each cell was last written (0: never)."""
        self._lo = np.array([self.n, self.n])
        self._hi = np.array([-1, -1])

    # -- indexing ---------------------------------------------------------------------
    def _anchor(self, pose: np.ndarray) -> None:
        if self.origin is None:
            half = self.n * self.cfg.resolution / 2.0
            self.origin = np.asarray(pose[:2], float) - half

    def index(self, xy: np.ndarray) -> np.ndarray:
        """Integer (row, col) world cells of world points (..., 2) (may lie off the grid)."""
        if self.origin is None:
            raise RuntimeError("RouteMemory.index called before the first update()")
        return np.floor((np.asarray(xy, float) - self.origin) / self.cfg.resolution).astype(np.int64)

    def centre(self, ij: np.ndarray) -> np.ndarray:
        """World (x, y) centres of cells (..., 2)."""
        if self.origin is None:
            raise RuntimeError("RouteMemory.centre called before the first update()")
        return self.origin + (np.asarray(ij, float) + 0.5) * self.cfg.resolution

    # -- memory -----------------------------------------------------------------------
    def update(
        self,
        pose: np.ndarray,
        observed: torch.Tensor,
        blocked: torch.Tensor,
        cost: torch.Tensor,
        people: np.ndarray | None = None,
        semantic: torch.Tensor | None = None,
        obstacles: torch.Tensor | None = None,
    ) -> int:
        """Record one frame.

        Args:
            pose: world pose (x, y, yaw) of the frame's body.
            observed: (nx, ny) bool body-frame cells the frame observed (ground hits and depth
                obstacles).
            blocked: (nx, ny) bool body-frame cells that are blocked.
            cost: (nx, ny) float body-frame cell cost in [0, 1].
            people: (P, 2) body-frame ground points of detected people (nothing recorded near).
            semantic: optional (nx, ny) bool body-frame cells blocked by the map itself (not by
                depth), recorded as `semantic` with the same share rule.
            obstacles: optional (nx, ny) bool body-frame depth-obstacle cells; with
                `RouteConfig.person_hole_free` they stay blocked round a person.
        Returns:
            the number of world cells written.
        """
        pose = np.asarray(pose, float)
        if pose.shape != (3,) or not np.isfinite(pose).all():
            raise ValueError(f"pose must be a finite (x, y, yaw), got {pose!r}")
        self._anchor(pose)
        shape = (self.bev.nx, self.bev.ny)
        for name, t in (("observed", observed), ("blocked", blocked), ("cost", cost)):
            if tuple(t.shape) != shape:
                raise ValueError(f"{name} must have shape {shape}, got {tuple(t.shape)}")
        sel = np.flatnonzero(observed.reshape(-1).numpy())  # the observed fine cells only
        cells = self._cells[sel]
        if people is not None and len(people) and len(sel):
            keep = np.ones(len(sel), bool)
            for px, py in np.asarray(people, float).reshape(-1, 2):
                keep &= (cells[:, 0] - px) ** 2 + (cells[:, 1] - py) ** 2 > self.cfg.person_clearance**2
            sel, cells = sel[keep], cells[keep]
        if not len(sel):
            return 0
        world = body_to_world(pose, cells)
        ij = self.index(world)
        ok = ((ij >= 0) & (ij < self.n)).all(1)
        ij, sel, cells = ij[ok], sel[ok], cells[ok]
        if not len(ij):
            return 0
        blk = blocked.reshape(-1).numpy()[sel].astype(np.float64)
        sem = None if semantic is None else semantic.reshape(-1).numpy()[sel].astype(np.float64)
        if self.cfg.person_hole_free > 0 and sem is not None and people is not None and len(people):
            near = np.zeros(len(sel), bool)
            for px, py in np.asarray(people, float).reshape(-1, 2):
                near |= (cells[:, 0] - px) ** 2 + (cells[:, 1] - py) ** 2 <= self.cfg.person_hole_free**2
            hole = near & (sem > 0.5)  # map-blocked cells round a person: its M^C hole
            if obstacles is not None:  # but never what depth saw standing there
                hole &= ~obstacles.reshape(-1).numpy()[sel]
            blk[hole] = 0.0
            sem[hole] = 0.0
        cst = np.nan_to_num(cost.reshape(-1).numpy()[sel].astype(np.float64), nan=1.0).clip(0.0, 1.0)
        # Per world cell written: how many fine cells fell in it, and their blocked and cost sums
        # (bincount over the frame's bounding box of world cells is cheaper than sorting the
        # cells to group them; the box's row-major order is the grid's).
        lo_ij = ij.min(0)
        box_w = int(ij[:, 1].max() - lo_ij[1]) + 1
        flat = (ij[:, 0] - lo_ij[0]) * box_w + (ij[:, 1] - lo_ij[1])
        size = (int(ij[:, 0].max() - lo_ij[0]) + 1) * box_w
        cnt_all = np.bincount(flat, minlength=size)
        box = np.flatnonzero(cnt_all)
        uniq = (box // box_w + lo_ij[0]) * self.n + box % box_w + lo_ij[1]
        cnt = cnt_all[box]
        share = np.bincount(flat, weights=blk, minlength=size)[box] / cnt
        mean_cost = np.bincount(flat, weights=cst, minlength=size)[box] / cnt
        state = self.state.reshape(-1)
        state[uniq] = np.where(share >= self.cfg.blocked_share, BLOCKED, FREE)
        self.updates += 1
        self.stamp.reshape(-1)[uniq] = self.updates
        self.cost.reshape(-1)[uniq] = mean_cost
        if sem is not None:
            sem_share = np.bincount(flat, weights=sem, minlength=size)[box] / cnt
            self.semantic.reshape(-1)[uniq] = sem_share >= self.cfg.blocked_share
        self._lo = np.minimum(self._lo, ij.min(0))
        self._hi = np.maximum(self._hi, ij.max(0))
        return len(uniq)

    def body_layers(self, pose: np.ndarray, semantic_only: bool = False) -> tuple[torch.Tensor, torch.Tensor]:
        """The memory at the BEV cell centres of the body frame at world `pose`: `(state
        (nx, ny) int8 UNKNOWN/FREE/BLOCKED, score (nx, ny) float32 = 1 - remembered cost)`.
        `semantic_only`: only the cells the map itself blocked, as BLOCKED; all else UNKNOWN."""
        shape = (self.bev.nx, self.bev.ny)
        if self.origin is None:
            return torch.zeros(shape, dtype=torch.int8), torch.zeros(shape)
        pose = np.asarray(pose, float)
        cells = self._cells
        world = body_to_world(pose, cells)
        ij = self.index(world)
        ok = ((ij >= 0) & (ij < self.n)).all(1)
        st = np.zeros(len(cells), np.int8)
        sc = np.zeros(len(cells), np.float32)
        if semantic_only:
            st[ok] = np.where(self.semantic[ij[ok, 0], ij[ok, 1]], BLOCKED, UNKNOWN)
        else:
            st[ok] = self.state[ij[ok, 0], ij[ok, 1]]
        sc[ok] = 1.0 - self.cost[ij[ok, 0], ij[ok, 1]]
        return torch.from_numpy(st.reshape(shape)), torch.from_numpy(sc.reshape(shape))

    def unseen_ring(self, centre: np.ndarray, r_lo: float, r_hi: float, bins: int = 12) -> np.ndarray:
        """(bins,) int: per bearing bin round world `centre` (bin k spans bearings [k, k + 1) *
        2 pi / bins from +x), how many cells whose centres lie between `r_lo` and `r_hi`
        metres from it the memory never observed (off the grid counts as never observed)."""
        if not 0.0 <= r_lo < r_hi:
            raise ValueError(f"the ring needs 0 <= r_lo < r_hi, got {r_lo}, {r_hi}")
        if bins < 1:
            raise ValueError(f"bins must be at least 1, got {bins}")
        c = np.asarray(centre, float).reshape(2)
        if not np.isfinite(c).all():
            raise ValueError(f"centre must be a finite (x, y), got {centre!r}")
        if self.origin is None:
            return np.zeros(bins, np.int64)
        res = self.cfg.resolution
        k = math.ceil(r_hi / res) + 1
        ci = self.index(c)
        di, dj = np.meshgrid(np.arange(-k, k + 1), np.arange(-k, k + 1), indexing="ij")
        ij = np.stack([ci[0] + di, ci[1] + dj], -1).reshape(-1, 2)
        rel = self.centre(ij) - c
        r = np.hypot(rel[:, 0], rel[:, 1])
        ring = (r >= r_lo) & (r <= r_hi)
        ij, rel = ij[ring], rel[ring]
        ok = ((ij >= 0) & (ij < self.n)).all(1)
        unseen = ~ok
        unseen[ok] = self.state[ij[ok, 0], ij[ok, 1]] == UNKNOWN
        b = (np.floor(np.arctan2(rel[:, 1], rel[:, 0]) % (2.0 * math.pi) / (2.0 * math.pi / bins))).astype(
            int
        )
        return np.bincount(np.minimum(b[unseen], bins - 1), minlength=bins)

    def free_at(self, points_body: np.ndarray, pose: np.ndarray) -> np.ndarray:
        """(N,) bool: the body-frame points (N, 2) of the frame at world `pose` lie on cells the
        memory last observed as free ground (False off the grid, never seen or blocked)."""
        pts = np.asarray(points_body, float).reshape(-1, 2)
        if self.origin is None:
            return np.zeros(len(pts), bool)
        pose = np.asarray(pose, float)
        world = body_to_world(pose, pts)
        ij = self.index(world)
        ok = ((ij >= 0) & (ij < self.n)).all(1)
        out = np.zeros(len(pts), bool)
        out[ok] = self.state[ij[ok, 0], ij[ok, 1]] == FREE
        return out

    # -- route ------------------------------------------------------------------------
    def route(
        self,
        pose: np.ndarray,
        goal_world: np.ndarray,
        fences: tuple[tuple[np.ndarray, np.ndarray], ...] = (),
        discs: tuple[tuple[np.ndarray, float], ...] = (),
    ) -> RouteGuide | None:
        """The cheapest route from the robot at world `pose` to `goal_world`, or None when the
        memory is empty, the robot or goal lies off the grid, or every way is blocked.

        `fences`: world segments (a, b) that are impassable for this route only (the outer
        sides of a pair the instruction says to pass between, so the route cannot go round).
        `discs`: world (centre, radius) zones impassable for this route only (the keep-away
        zones the MPC grid blocks, `grid.with_zones`); a disc is shrunk to leave `free_radius`
        around the robot, so a robot at a zone's edge can still route out of it.

        When every way is blocked, it routes once more with the stale blocks (blocked cells
        not observed in the last `RouteConfig.stale_after` updates, the map's own excepted)
        taken as never seen."""
        cfg = self.cfg
        pose = np.asarray(pose, float)
        goal = np.asarray(goal_world, float).reshape(2)
        if self.origin is None or self._hi[0] < 0 or not np.isfinite(goal).all():
            return None
        r_ij, g_ij = self.index(pose[:2]), self.index(goal)
        if not (((r_ij >= 0) & (r_ij < self.n)).all() and ((g_ij >= 0) & (g_ij < self.n)).all()):
            return None
        m = math.ceil(cfg.margin / cfg.resolution)
        lo = np.maximum(np.minimum.reduce([self._lo, r_ij, g_ij]) - m, 0)
        hi = np.minimum(np.maximum.reduce([self._hi, r_ij, g_ij]) + m, self.n - 1)
        st = self.state[lo[0] : hi[0] + 1, lo[1] : hi[1] + 1]
        cs = self.cost[lo[0] : hi[0] + 1, lo[1] : hi[1] + 1]
        guide = self._route_in(st, cs, lo, pose, goal, r_ij, g_ij, fences, discs)
        if guide is None and cfg.stale_after > 0:
            win = (slice(lo[0], hi[0] + 1), slice(lo[1], hi[1] + 1))
            stale = (
                (st == BLOCKED) & ~self.semantic[win] & (self.stamp[win] <= self.updates - cfg.stale_after)
            )
            if stale.any():
                log.debug("route: retrying with %d stale blocked cells as never seen", int(stale.sum()))
                guide = self._route_in(
                    np.where(stale, UNKNOWN, st), cs, lo, pose, goal, r_ij, g_ij, fences, discs
                )
        return guide

    def _route_in(
        self,
        st: np.ndarray,
        cs: np.ndarray,
        lo: np.ndarray,
        pose: np.ndarray,
        goal: np.ndarray,
        r_ij: np.ndarray,
        g_ij: np.ndarray,
        fences: tuple[tuple[np.ndarray, np.ndarray], ...],
        discs: tuple[tuple[np.ndarray, float], ...],
    ) -> RouteGuide | None:
        """`route` on the window of states `st` and costs `cs` whose cell (0, 0) is the grid's
        cell `lo`; None when the goal is unreachable in it."""
        cfg = self.cfg
        assert self.origin is not None
        h, w = st.shape
        weight = np.where(st == FREE, 1.0 + cfg.cost_weight * cs, 1.0 + cfg.cost_weight * cfg.unknown_cost)
        passable = st != BLOCKED
        if cfg.clearance_cost > 0:
            weight = weight + cfg.clearance_cost * proximity(passable, cfg.resolution, cfg.clearance)
        xs = self.origin[0] + (np.arange(lo[0], lo[0] + h) + 0.5) * cfg.resolution  # cell centres
        ys = self.origin[1] + (np.arange(lo[1], lo[1] + w) + 0.5) * cfg.resolution

        def sq_dist(p: np.ndarray) -> np.ndarray:  # (h, w) squared distance of the centres to p
            return (xs[:, None] - p[0]) ** 2 + (ys[None, :] - p[1]) ** 2

        near_robot = sq_dist(pose[:2]) <= cfg.free_radius**2
        near_goal = sq_dist(goal) <= cfg.goal_radius**2
        near_robot[tuple(r_ij - lo)] = near_goal[tuple(g_ij - lo)] = True
        for a, b in fences:
            a, b = np.asarray(a, float), np.asarray(b, float)
            n_pts = max(2, math.ceil(np.linalg.norm(b - a) / (0.5 * cfg.resolution)) + 1)
            pts = a[None] + np.linspace(0.0, 1.0, n_pts)[:, None] * (b - a)[None]
            fij = self.index(pts) - lo
            for di in (-1, 0, 1):
                for dj in (-1, 0, 1):
                    q = fij + np.array([di, dj])
                    ok = (q[:, 0] >= 0) & (q[:, 0] < h) & (q[:, 1] >= 0) & (q[:, 1] < w)
                    passable[q[ok, 0], q[ok, 1]] = False
        for c, r in discs:
            c = np.asarray(c, float).reshape(2)
            r = min(float(r), float(np.linalg.norm(c - pose[:2])) - cfg.free_radius)
            if r > 0:  # only the disc's bounding window (a surface zone has many discs)
                i0, i1 = np.searchsorted(xs, c[0] - r), np.searchsorted(xs, c[0] + r, side="right")
                j0, j1 = np.searchsorted(ys, c[1] - r), np.searchsorted(ys, c[1] + r, side="right")
                d2 = (xs[i0:i1, None] - c[0]) ** 2 + (ys[None, j0:j1] - c[1]) ** 2
                passable[i0:i1, j0:j1] &= d2 > r * r
        weight = np.where(passable, weight, 1.0 + cfg.cost_weight)
        walls = passable  # as blocked before the robot's and the goal's cells are forced open
        passable = passable | near_robot | near_goal  # a new array: `walls` keeps its blocks
        gi, gj = g_ij - lo
        ri, rj = r_ij - lo
        src, start = int(gi * w + gj), int(ri * w + rj)
        if cfg.lane_offset > 0:  # keep right of the reference path (RouteConfig.lane_offset)
            centring = LANE_CENTRING * proximity(walls, cfg.resolution, LANE_CONFINED)
            _, pred_c = grid_dijkstra(passable, weight + centring, _edge_lengths(cfg.resolution), src)
            ref = _path_cells(pred_c, start, src, w)
            if ref is not None:
                weight = weight + cfg.lane_cost * lane_penalty(walls, ref, cfg.resolution, cfg.lane_offset)
        # The search of scipy's dijkstra on grid_graph(passable, weight), compiled without
        # building the graph (`kernel.grid_dijkstra`; the tests compare the two).
        dist, pred = grid_dijkstra(passable, weight, _edge_lengths(cfg.resolution), src)
        if not np.isfinite(dist[start]):
            log.debug("route: goal unreachable through the memory")
            return None
        ij_path = _path_cells(pred, start, src, w)
        assert ij_path is not None  # the start is reachable
        path = self.centre(ij_path + lo)
        path[0], path[-1] = pose[:2], goal
        view = _point_along(path, cfg.view_distance)
        field = dist.reshape(h, w)
        bad = ~np.isfinite(field)
        if bad.any():
            d_edt, (fi, fj) = distance_transform_edt(bad, return_indices=True)
            field = np.where(bad, field[fi, fj] + cfg.blocked_slope * d_edt * cfg.resolution, field)
        origin = (
            float(self.origin[0] + lo[0] * cfg.resolution),
            float(self.origin[1] + lo[1] * cfg.resolution),
        )
        return RouteGuide(
            field=field,
            origin=origin,
            resolution=cfg.resolution,
            distance=float(dist[start]),
            path=path,
            view_point=view,
        )
