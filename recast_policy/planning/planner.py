"""The training-free navigator's planning step: MPC plus the safety rules around it.

`TrainingFreePlanner.plan` turns a `CostGrid` and a body-frame goal into a `Plan`, deciding
in this order (the first rule that fires wins):

1. GOAL_REACHED when the goal is within `goal_tolerance`.
2. ROTATE in place when the goal bearing is outside the camera's field of view
   (|bearing| > hfov / 2 - `fov_margin_deg`): nothing toward the goal can be seen, so no
   trajectory there can be trusted (DESIGN.md "Scoring details").
3. The MPC (`MPPIPlanner.solve`). STOP_INFEASIBLE when no sampled rollout, not even a brake,
   is feasible (everything around is unsafe).
4. STOP_NO_PROGRESS, a documented failure, when the best feasible trajectory gains less than
   `min_progress` toward the goal: the goal is behind a wall or inside an obstacle, and the
   robot stops short of it rather than enter unsafe cells.
5. The current-map safety veto of Eq. 7 on the returned trajectory (densified to 0.1 m,
   r_cur = 10th percentile of M_score,cur over trusted samples 1-4 m away): STOP_VETOED when
   r_cur < tau. When the window holds no trusted sample although the trajectory reaches the
   window (it runs through ground the current camera does not cover), ROTATE. A trajectory
   that never reaches the window's near edge has no window samples by geometry: on a final
   approach (goal nearer than the window) it goes, the MPC having checked every footprint
   sample against the map (current cells against tau itself); toward a farther goal (creeping
   up to an obstacle) the veto is taken over its samples from 0 m instead, and with none in
   the current view it is STOP_UNVERIFIED.
6. GO with the trajectory.

With a route (`plan(route=)`, the route memory's guide), the route point a little ahead
stands for the goal in rules 2-4 and the route's cost-to-go for the distance; rule 1 and the
veto keep the real goal. `plan(stalled=)` backs the robot off (or turns it the other way) when
the base refused two Delta of a moving plan.

The rotate-in-place rule (DESIGN.md "Scoring details": "the robot rotates in place toward
the goal side with the lower cost"): each direction s (left, right) gets
J_s = (angle to turn toward the goal in direction s) / pi + `rotate_side_weight` * (mean cell
cost of the half-disc of radius `rotate_side_radius` on that side); the lower J wins (left on
a tie). The goal bearing decides unless the goal is nearly behind, where the cheaper side
does. An ongoing turn keeps its direction while that way faces the goal within half a turn
and one Delta (a named addition: choosing afresh every Delta swung the robot to and fro
across a goal straight behind), and a search turn keeps it throughout. A rotation whose
footprint sweep touches a blocked cell is refused (STOP_INFEASIBLE), unless only keep-away
zones' cells lie there (the robot stands in a zone's edge): then it turns, a way that keeps
the footprint within `MPCConfig.zone_turn_depth` of the zone's edge.
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import logging
import math
from collections.abc import Callable
from dataclasses import dataclass

import torch

from recast_policy.acmap.bev import bev_cell_centres
from recast_policy.acmap.config import ACMapConfig, BEVConfig, SelectionConfig
from recast_policy.planning.config import MPCConfig
from recast_policy.planning.grid import CostGrid, GridSource, zone_depth
from recast_policy.planning.mpc import MPCSolution, MPPIPlanner, as_goal
from recast_policy.selection import StopReason, current_term, densify

__all__ = [
    "Plan",
    "PlanStatus",
    "RouteTarget",
    "TrainingFreePlanner",
    "goal_in_view",
    "rotation_direction",
    "zone_turn_depths",
]

logger = logging.getLogger(__name__)


class PlanStatus(enum.IntEnum):
    """What the planner decided. Only GO and ROTATE move the robot."""

    GO = 0
    """Track `Plan.waypoints`."""
    ROTATE = 1
    """Rotate in place in direction `Plan.rotate` (empty window or goal out of view)."""
    GOAL_REACHED = 2
    """Within `goal_tolerance` of the goal: stop."""
    STOP_VETOED = 3
    """The MPC's trajectory failed the current-map veto (r_cur < tau): stop."""
    STOP_INFEASIBLE = 4
    """No feasible rollout (or a blocked rotation): everything reachable is unsafe; stop."""
    STOP_NO_PROGRESS = 5
    """Documented failure: no safe trajectory gets closer to the goal (goal behind a wall or
    inside an obstacle); stop short of it."""
    STOP_STALE_FRAME = 6
    """Watchdog: the newest camera frame is too old (or missing)."""
    STOP_STALE_ODOMETRY = 7
    """Watchdog: the newest odometry is too old (or missing)."""
    STOP_UNVERIFIED = 8
    """A short trajectory (never reaching the r_cur window) toward a farther goal, none of
    whose samples the current camera sees: nothing vouches for it; stop."""
    BACK_OFF = 9
    """Recovery: boxed in (rotation blocked, nothing feasible ahead), reverse straight for
    one Delta at `back_off_speed` over cells the grid does not block."""
    WAIT = 10
    """People close ahead leave no way toward the goal: hold still facing them instead of
    turning to search (`MPCConfig.wait_people_distance`, a named addition)."""
    LOOK = 11
    """A turn on the spot to look round (the navigator's survey and look-around) holds still
    until the judge is asked on a frame at this heading (`NavigatorConfig.turn_pace`)."""
    STOP_BAD_INPUT = 12
    """The frame is unusable (a non-finite pose or goal, or a step before the last frame's):
    stop, and leave every memory as it was."""

    @property
    def moves(self) -> bool:
        return self in (PlanStatus.GO, PlanStatus.ROTATE, PlanStatus.BACK_OFF)


@dataclass(frozen=True)
class Plan:
    """One planning step's decision, in the body frame at planning time.

    Attributes:
        status: the decision.
        waypoints: (H, 2) metres, Delta apart; zeros unless GO.
        controls: (H, 2) the MPC's (v, w) command per Delta (speed profile for the controller)
            on GO, (0, rotate * rotate_speed) on ROTATE, zeros on a stop.
        rotate: +1 (left, counter-clockwise), -1 (right) on ROTATE, else 0.
        solution: the MPC's answer when the MPC ran (diagnostics: cost, feasible count).
        r_cur: the veto's r_cur of the trajectory (0 when not evaluated).
        n_window: trusted samples in the r_cur window.
        selection_reason: the veto's outcome in `recast_policy.selection.StopReason` terms.
        message: a human-readable reason.
    """

    status: PlanStatus
    waypoints: torch.Tensor
    controls: torch.Tensor
    rotate: int = 0
    solution: MPCSolution | None = None
    r_cur: float = 0.0
    n_window: int = 0
    selection_reason: StopReason = StopReason.GO
    message: str = ""

    @property
    def is_stop(self) -> bool:
        return not self.status.moves

    @classmethod
    def stopped(cls, status: PlanStatus, horizon: int, message: str = "", **kw: object) -> Plan:
        """A plan that holds the robot still (or rotates, for ROTATE with `rotate=`)."""
        z = torch.zeros(horizon, 2)
        return cls(status, z, z.clone(), message=message, **kw)

    @classmethod
    def rotation(cls, direction: int, horizon: int, rate: float, message: str = "", **kw: object) -> Plan:
        """A ROTATE plan: on the spot at `rate` rad/s, `direction` +1 (left) or -1 (right)."""
        ctrl = torch.zeros(horizon, 2)
        ctrl[:, 1] = direction * rate
        return cls(PlanStatus.ROTATE, torch.zeros(horizon, 2), ctrl, rotate=direction, message=message, **kw)


@dataclass(frozen=True)
class RouteTarget:
    """A route to the goal in the planning step's body frame (`recast_policy.planning.route`).

    Attributes:
        field: (nx, ny) cost-to-go to the goal on the BEV grid (route metres); the MPC measures
            goal progress on it.
        aim: (2,) body-frame route point a little ahead: the view and rotation rules and the
            MPC's goal primitives aim at it instead of at the goal.
        distance: the route's cost-to-go from the robot (replaces the straight-line distance
            in the progress and explore rules).
        free: optional test of body-frame points (N, 2) -> (N,) bool: the memory observed them
            as free ground (`RouteMemory.free_at`). It vouches for a short trajectory the
            current camera cannot see (rule 5's STOP_UNVERIFIED case).
    """

    field: torch.Tensor
    aim: torch.Tensor
    distance: float
    free: Callable[[torch.Tensor], torch.Tensor] | None = None


def goal_in_view(goal: torch.Tensor, hfov_deg: float, margin_deg: float = 0.0) -> bool:
    """True when the body-frame goal (2,) lies within the horizontal field of view."""
    bearing = math.atan2(float(goal[1]), float(goal[0]))
    return abs(bearing) <= math.radians(hfov_deg / 2.0 - margin_deg)


def _turn_angle(bearing: float, direction: int) -> float:
    """Radians a turn in `direction` (+1 left, -1 right) takes to face `bearing` (radians)."""
    left = bearing % (2.0 * math.pi)
    return left if direction > 0 else 2.0 * math.pi - left


def rotation_direction(bearing: float, cost_left: float, cost_right: float, side_weight: float) -> int:
    """+1 (left) or -1 (right): the rotate-in-place rule (see the module docstring).

    `bearing` is the goal bearing in radians (left positive); `cost_left`/`cost_right` the
    mean cell cost in [0, 1] on each side.
    """
    j_left = _turn_angle(bearing, 1) / math.pi + side_weight * cost_left
    j_right = _turn_angle(bearing, -1) / math.pi + side_weight * cost_right
    return 1 if j_left <= j_right else -1


def person_closing_in(people: torch.Tensor | None, cfg: MPCConfig) -> bool:
    """True when a tracked person (P, 4) body-frame (x, y, vx, vy), walking on at constant
    velocity, comes within `threat_gap` of a robot standing still during `threat_horizon` s
    while closing in: turning in place to face the route would leave the robot in their way."""
    if people is None or len(people) == 0 or cfg.threat_horizon <= 0:
        return False
    p = torch.as_tensor(people, dtype=torch.float32).reshape(-1, 4)
    t = torch.arange(0.0, cfg.threat_horizon + 1e-6, 0.25)
    pos = p[None, :, :2] + t[:, None, None] * p[None, :, 2:]  # (T, P, 2)
    discs = torch.tensor([[o, 0.0] for o in cfg.footprint_offsets])
    gap = torch.linalg.norm(pos[:, :, None] - discs[None, None], dim=-1).amin(-1)
    gap = gap - cfg.footprint_radius - cfg.person_radius
    closing = (p[:, :2] * p[:, 2:]).sum(-1) < 0  # moving toward the robot
    return bool(((gap < cfg.threat_gap) & closing[None]).any())


def people_ahead(
    people: torch.Tensor | None,
    distance: float,
    cone_deg: float,
    closing: float | None = None,
    slower_than: float | None = None,
) -> bool:
    """True when a tracked person (P, 4) body-frame (x, y, vx, vy) stands within `distance`
    m of the robot's centre and `cone_deg` of its heading (and, with `closing`, walks toward
    the robot faster than that many m/s; a negative `closing` -s: is not walking away faster
    than s; with `slower_than`, moves slower than that many m/s)."""
    if people is None or len(people) == 0 or distance <= 0:
        return False
    p = torch.as_tensor(people, dtype=torch.float32).reshape(-1, 4)
    dist = torch.linalg.norm(p[:, :2], dim=-1)
    hit = (dist < distance) & (torch.atan2(p[:, 1], p[:, 0]).abs() < math.radians(cone_deg))
    if closing is not None:
        hit &= -(p[:, :2] * p[:, 2:]).sum(-1) / dist.clamp_min(1e-6) > closing
    if slower_than is not None:
        hit &= torch.linalg.norm(p[:, 2:], dim=-1) < slower_than
    return bool(hit.any())


def _sweep_blocked_seen(grid: CostGrid, sweep: torch.Tensor) -> torch.Tensor:
    """(nx, ny) blocked cells of the rotation `sweep` mask that refuse a turn on the spot: all
    but those only the route memory recalls (`GridSource.ROUTE_MEMORY`, under
    `NavigatorConfig.memory_in_grid`); remembered forbidden ground (`GridSource.MEMORY`, the
    ground memory) still refuses it. The route memory's coarse, inflated cells beside a robot
    in a doorway or an aisle held it still to the timeout (hospital 21 of dynanav85 offset 0
    stood 45 s, "rotation blocked"); a turn into something real is refused by the base, and
    the stall rule then turns the other way (`TrainingFreePlanner.plan(stalled=)`)."""
    return grid.blocked[0] & sweep & (grid.source[0] != int(GridSource.ROUTE_MEMORY))


def _sweep_blocked_beyond_zones(grid: CostGrid, sweep: torch.Tensor) -> bool:
    """Whether a cell of the rotation `sweep` mask is blocked by more than a keep-away zone
    (`CostGrid.zone_only`) or the route memory (`_sweep_blocked_seen`)."""
    blocked = _sweep_blocked_seen(grid, sweep)
    if grid.zone_only is not None:
        blocked = blocked & ~grid.zone_only[0]
    return bool(blocked.any())


def zone_turn_depths(
    grid: CostGrid, offsets: tuple[float, ...], angle: float, step: float = 0.05
) -> tuple[float, float, float]:
    """(now, left, right): metres by which the deepest footprint disc centre (body-axis
    `offsets`) stands inside a keep-away zone of `grid.zone_discs` now, and at its deepest
    over a turn on the spot of `angle` rad to the left (+) and to the right (-), sampled every
    `step` rad (<= 0: outside every zone; -inf without zones)."""
    if angle < 0 or step <= 0:
        raise ValueError(f"angle must be >= 0 and step > 0, got {angle} and {step}")
    o = torch.tensor(offsets, dtype=torch.float32)
    now = float(zone_depth(grid, torch.stack([o, torch.zeros_like(o)], -1)).max())
    n = max(1, math.ceil(angle / step))
    phi = torch.arange(1, n + 1, dtype=torch.float32) * (angle / n)
    out = []
    for s in (1.0, -1.0):
        a = s * phi[:, None]
        pts = torch.stack([o * torch.cos(a), o * torch.sin(a)], -1)  # (S, F, 2)
        out.append(float(zone_depth(grid, pts).max()))
    return now, out[0], out[1]


@functools.lru_cache(maxsize=8)
def _near_masks(bev: BEVConfig, side_radius: float, sweep_radius: float) -> tuple[torch.Tensor, ...]:
    cells = bev_cell_centres(bev)
    r = torch.linalg.norm(cells, dim=-1)
    near = r <= side_radius
    left, right = near & (cells[..., 1] > 0), near & (cells[..., 1] < 0)
    sweep = r <= sweep_radius + 0.5 * math.sqrt(2.0) * bev.resolution
    return left, right, sweep


class TrainingFreePlanner:
    """MPC on the cost grid with the veto, rotate-in-place and failure rules.

    Args:
        cfg: planner configuration (default `MPCConfig()`).
        acmap: map configuration (tau, window, camera fov; default the `sim` preset).
    """

    def __init__(self, cfg: MPCConfig | None = None, acmap: ACMapConfig | None = None) -> None:
        self.cfg = cfg or MPCConfig()
        self.acmap = acmap or ACMapConfig.preset("sim")
        self.mpc = MPPIPlanner(self.cfg)
        self._last_status: PlanStatus | None = None
        self._stopped = 0  # consecutive Delta steps stopped by the veto or infeasibility
        self._rot_dir = 0  # the direction of an ongoing search rotation (hysteresis)
        self._search = 0  # consecutive search rotations (< 0: cooling down after a full turn)
        self._rot_lock = 0  # a rotation direction forced after the other one stalled (until GO)
        self._waited = 0  # WAIT Delta steps since the last GO
        self._pinned = 0  # Delta steps stood still with a standing person ahead (give way)
        self._giving = 0  # Delta steps of the ongoing give-way back-off
        self._people: object | None = None
        self._yield_zone: tuple[float, float, float] | None = None
        self._traffic: torch.Tensor | None = None

    def reset(self, seed: int | None = None) -> None:
        """Start a new episode: forget the warm start and reseed."""
        self.mpc.reset(seed)
        self._last_status = None
        self._stopped = 0
        self._rot_dir = 0
        self._search = 0
        self._rot_lock = 0
        self._waited = 0
        self._pinned = 0
        self._giving = 0

    def _give_way(self, grid: CostGrid, v0: float) -> Plan | None:
        """The give-way back-off (`MPCConfig.give_way_after`) when it is due, else None."""
        c = self.cfg
        zone = self._yield_zone
        if zone is not None:
            after, most, note = c.give_way_after, c.give_way_max, "a person stands waiting ahead: giving way"
        else:  # no yield instruction: the standoff rule (`MPCConfig.standoff_after`)
            zone = (c.standoff_distance, c.standoff_deg)
            after, most, note = c.standoff_after, c.standoff_max, "standoff with a person ahead: giving way"
        if after <= 0:
            return None
        standing = people_ahead(self._people, zone[0], zone[1], slower_than=c.give_way_speed)
        if not standing or self._giving >= most:  # nobody waits, or one back-off done
            self._pinned = self._giving = 0
        if not standing:
            return None
        if self._giving > 0 or abs(v0) < 0.05:
            self._pinned += 1
        else:
            self._pinned = 0
        if self._pinned <= after:
            return None
        back = self._back_off(grid)
        if back is None:
            self._giving = 0
            return None
        self._giving += 1
        self.mpc.reset_warm_start()
        return dataclasses.replace(back, message=note)

    def _wait_or_rotate(self, grid: CostGrid, goal: torch.Tensor, reason: StopReason, message: str) -> Plan:
        """WAIT while tracked people close ahead are what blocks the way (at most
        `wait_max_delta` Delta steps between two GOs), else the search rotation."""
        c = self.cfg
        distance, cone = c.wait_people_distance, c.wait_people_deg
        if self._yield_zone is not None:  # a yield instruction: wait for the people it names
            distance, cone = max(distance, self._yield_zone[0]), max(cone, self._yield_zone[1])
        if self._waited < c.wait_max_delta and people_ahead(self._people, distance, cone):
            self._waited += 1
            self.mpc.reset_warm_start()
            if c.wait_back_off and people_ahead(self._people, distance, cone, closing=0.3):
                back = self._back_off(grid)
                if back is not None:
                    note = f"people walking at the robot: backing off ({message})"
                    return dataclasses.replace(back, message=note)
            return Plan.stopped(PlanStatus.WAIT, c.horizon, f"people ahead: waiting ({message})")
        return self._rotate(grid, goal, reason, message)

    def _rotate(self, grid: CostGrid, goal: torch.Tensor, reason: StopReason, message: str) -> Plan:
        c, h = self.cfg, self.cfg.horizon
        left, right, sweep = _near_masks(
            grid.bev, c.rotate_side_radius, max(abs(o) for o in c.footprint_offsets)
        )
        self.mpc.reset_warm_start()
        allowed = {1: True, -1: True}
        if bool(_sweep_blocked_seen(grid, sweep).any()):
            if not _sweep_blocked_beyond_zones(grid, sweep):
                # Only a keep-away zone's cells lie in the sweep (the robot stands in its edge):
                # turn. A stop here never ended (office 16 of offset 2 stood 42 s to the
                # timeout), and a back-off only brought the robot back to the same edge
                # (outdoor 3 of offset 1: 27 s of backing off and creeping forward). But a robot
                # no deeper in than `MPCConfig.zone_turn_depth` turns a way that keeps every
                # footprint disc centre within that depth, else the shallower way: turning
                # either way let the end discs ratchet in, Delta by Delta.
                message = f"{message} (turning within a keep-away zone's edge)"
                if math.isfinite(c.zone_turn_depth):
                    now, d_left, d_right = zone_turn_depths(
                        grid, tuple(c.footprint_offsets), c.rotate_speed * c.delta
                    )
                    if now <= c.zone_turn_depth:
                        allowed = {1: d_left <= c.zone_turn_depth, -1: d_right <= c.zone_turn_depth}
                        if not any(allowed.values()):
                            allowed = {1: d_left <= d_right, -1: d_right < d_left}
            else:
                return self._back_off(grid) or Plan.stopped(
                    PlanStatus.STOP_INFEASIBLE, h, "rotation blocked: unsafe cells within the footprint sweep"
                )
        cost = grid.cell_cost(c.unknown_cost)[0]
        bearing = math.atan2(float(goal[1]), float(goal[0]))
        s = rotation_direction(
            bearing, float(cost[left].mean()), float(cost[right].mean()), c.rotate_side_weight
        )
        searching = reason != StopReason.EMPTY_WINDOW
        if self._last_status == PlanStatus.ROTATE and self._rot_dir != 0:
            if searching:
                s = self._rot_dir  # keep searching the same way (no left-right dithering)
            elif _turn_angle(bearing, self._rot_dir) <= math.pi + c.rotate_speed * c.delta:
                # A route nearly behind: the ongoing turn faces it within half a turn and one
                # Delta, so it goes on; choosing afresh every Delta swung the robot 0.4 rad left
                # and right for 36 s with nobody about (office 3 of offset 0 without its people,
                # the route behind it and a keep-away zone's edge refusing the shorter way).
                s = self._rot_dir
        if self._rot_lock:
            s = self._rot_lock  # the other way stalled against something the grid does not hold
        if not allowed[s] and not self._rot_lock:
            s = -s  # the other way keeps out of the keep-away zone, or less deep (checked above)
        self._rot_dir = s
        # A search lasts until the next GO; turning back toward the goal is part of it.
        self._search = self._search + 1 if (searching or self._search > 0) else 0
        if self._search > c.max_search_delta:
            self._search = -c.search_cooldown_delta
            return Plan.stopped(
                PlanStatus.STOP_NO_PROGRESS, h, "searched a full turn: no safe way toward the goal"
            )
        return Plan.rotation(s, h, c.rotate_speed, message, selection_reason=reason)

    def turn(self, grid: CostGrid, direction: int, message: str = "turning in place") -> Plan | None:
        """A ROTATE plan in `direction` (+1 left, -1 right), or None when the footprint's
        rotation sweep touches a blocked cell other than the route memory's
        (`_sweep_blocked_seen`; the navigator's survey turn)."""
        c, h = self.cfg, self.cfg.horizon
        if direction not in (-1, 1):
            raise ValueError(f"direction must be +1 or -1, got {direction}")
        _, _, sweep = _near_masks(grid.bev, c.rotate_side_radius, max(abs(o) for o in c.footprint_offsets))
        if bool(_sweep_blocked_seen(grid, sweep).any()):
            return None
        self.mpc.reset_warm_start()
        self._last_status = PlanStatus.ROTATE
        self._rot_dir = direction
        return Plan.rotation(direction, h, c.rotate_speed, message)

    def _back_off(self, grid: CostGrid) -> Plan | None:
        """A straight reverse of `back_off_distance` when no grid cell under the disc centres'
        line after it is blocked (unknown cells allowed: the robot came from there), else None."""
        c, h = self.cfg, self.cfg.horizon
        if c.back_off_speed <= 0:
            return None
        bev = grid.bev
        # The footprint line after the reverse (the rear disc's whole path is part of it; the
        # front disc leaves the cells it may already touch).
        lo, hi = min(c.footprint_offsets), max(c.footprint_offsets)
        xs = torch.arange(lo - c.back_off_distance, hi - c.back_off_distance + 1e-6, bev.resolution / 2)
        i = ((xs - bev.x_min) / bev.resolution).floor().long()
        j = torch.full_like(i, int((0.0 - bev.y_min) / bev.resolution))
        if bool((i < 0).any()) or bool(grid.blocked[0][i, j].any()):
            return None
        ctrl = torch.zeros(h, 2)
        ctrl[0, 0] = -c.back_off_speed
        return Plan(
            PlanStatus.BACK_OFF, torch.zeros(h, 2), ctrl, message="boxed in: backing off", solution=None
        )

    @staticmethod
    def _veto_term(grid: CostGrid, pts: torch.Tensor, sel: SelectionConfig) -> tuple[float, int]:
        r_cur, n_win, _ = current_term(pts, grid.score_cur, grid.coverage_cur, grid.bev, sel)
        return float(r_cur[0, 0]), int(n_win[0, 0])

    def plan(
        self,
        grid: CostGrid,
        goal: object,
        v0: float = 0.0,
        w0: float = 0.0,
        route: RouteTarget | None = None,
        people: object | None = None,
        stalled: int = 0,
        yield_zone: tuple[float, float, float] | None = None,
        traffic: torch.Tensor | None = None,
    ) -> Plan:
        """One planning step (call every Delta).

        Args:
            grid: cost grid in the current body frame (B = 1), from `build_cost_grid`.
            goal: body-frame goal (x, y), metres (may lie beyond the grid).
            v0: current speed, m/s. w0: current yaw rate, rad/s.
            route: optional route to the goal (the route memory's guide); without it the
                straight line to the goal stands in for the route.
            people: optional (P, 4) tracked people, body frame (x, y, vx, vy), for the MPC.
            stalled: consecutive Delta steps the robot did not move although the last plan
                moved it (it is in contact: the base refuses the motion). From 2 on, the
                planner backs off, or turns the other way when backing off is unsafe.
            yield_zone: optional (radius m, cone degrees, away m/s) of a yield instruction
                (`MPPIPlanner.solve`); while people stand in it, a plan that gains no ground
                waits facing them instead of turning to search.
            traffic: optional (nx, ny) people traffic on the BEV grid for the MPC
                (`MPPIPlanner.solve(traffic=)`).
        """
        g = as_goal(goal)
        aim = g if route is None else as_goal(route.aim)
        if stalled >= 2 and self._last_status is not None and self._last_status.moves:
            self.mpc.reset_warm_start()
            if self._last_status == PlanStatus.ROTATE and self._rot_dir:
                # A rotation the base refused hit something beside or behind the robot, where
                # the camera does not look: after any back-off, turn the other way until the
                # next GO, even the long way round (measured: a robot whose route lay to its
                # right beside a wall turned right, stalled, backed off, turned back for one
                # Delta and right again, for 40 s).
                self._rot_lock = -self._rot_dir
            plan = None
            if self._last_status != PlanStatus.BACK_OFF:
                plan = self._back_off(grid)
            if plan is None:
                s = -(self._rot_dir or 1)
                self._rot_dir = s
                plan = Plan.rotation(
                    s, self.cfg.horizon, self.cfg.rotate_speed, "stalled: turning the other way"
                )
            self._last_status = plan.status
            return plan
        self._people = people
        self._yield_zone = yield_zone
        self._traffic = traffic
        plan = self._give_way(grid, v0)
        if plan is not None:
            self._last_status = plan.status
            return plan
        if self._lattice_now():
            plan = self._lattice_plan(grid, g, v0, w0, route)
        else:
            plan = self._decide(grid, g, v0, w0, route)
        if plan.status in (PlanStatus.STOP_INFEASIBLE, PlanStatus.STOP_VETOED):
            self._stopped += 1
            if self._stopped > self.cfg.stuck_rotate_after and "rotation" not in plan.message:
                # A stop that persists is a dead end, not a passing hazard: turn to look for a
                # way out (the rotation is refused when its footprint sweep is unsafe).
                plan = self._rotate(grid, aim, StopReason.ALL_VETOED, f"stuck: {plan.message}")
        else:
            self._stopped = 0
        if plan.status == PlanStatus.GO:
            self._search = 0
            self._rot_lock = 0
            self._waited = 0
        # Decisions change every few Delta in a crowd: DEBUG, so evaluation logs stay readable.
        if plan.status != self._last_status:
            logger.debug("plan: %s (%s)", plan.status.name, plan.message)
        self._last_status = plan.status
        return plan

    def _optimise(
        self,
        method: Callable[..., MPCSolution],
        grid: CostGrid,
        aim: torch.Tensor,
        v0: float,
        w0: float,
        route: RouteTarget | None,
    ) -> MPCSolution:
        """`MPPIPlanner.solve` or `.search` toward `aim` with this step's route field, people,
        yield zone and traffic."""
        field = None if route is None else route.field
        return method(
            grid,
            aim,
            v0,
            w0,
            field=field,
            people=self._people,
            yield_zone=self._yield_zone,
            traffic=self._traffic,
        )

    def _lattice_now(self) -> bool:
        """Whether this planning step is the lattice search's (`MPCConfig.search`)."""
        c = self.cfg
        if c.search == "lattice":
            return True
        if c.search != "people" or self._people is None or len(self._people) == 0:
            return False
        p = torch.as_tensor(self._people, dtype=torch.float32).reshape(-1, 4)
        return bool((torch.linalg.norm(p[:, :2], dim=-1) < c.search_people_distance).any())

    def _lattice_plan(
        self, grid: CostGrid, g: torch.Tensor, v0: float, w0: float, route: RouteTarget | None = None
    ) -> Plan:
        """The lattice search's decision (`MPCConfig.search` "lattice"): the cheapest feasible
        sequence is the plan, none of `_decide`'s view, progress or wait rules; a plan that
        stands still for its first Delta is a WAIT, so the stall rule does not take it for
        a refused motion."""
        c, h = self.cfg, self.cfg.horizon
        d0 = float(torch.linalg.norm(g))
        if d0 <= c.goal_tolerance:
            self.mpc.reset_warm_start()
            return Plan.stopped(PlanStatus.GOAL_REACHED, h, f"goal {d0:.2f} m away")
        aim = g if route is None else as_goal(route.aim)
        sol = self._optimise(self.mpc.search, grid, aim, v0, w0, route)
        if not sol.feasible:
            return Plan.stopped(PlanStatus.STOP_INFEASIBLE, h, "no feasible rollout", solution=sol)
        first = sol.controls[0]
        if abs(float(first[0])) < 0.05 and abs(float(first[1])) < 0.05:
            return Plan.stopped(PlanStatus.WAIT, h, "standing is the cheapest plan", solution=sol)
        return Plan(PlanStatus.GO, sol.waypoints.clone(), sol.controls.clone(), solution=sol, message="go")

    def _decide(
        self, grid: CostGrid, g: torch.Tensor, v0: float, w0: float, route: RouteTarget | None = None
    ) -> Plan:
        c, acm, h = self.cfg, self.acmap, self.cfg.horizon
        d0 = float(torch.linalg.norm(g))
        if d0 <= c.goal_tolerance:
            self.mpc.reset_warm_start()
            return Plan.stopped(PlanStatus.GOAL_REACHED, h, f"goal {d0:.2f} m away")
        if self._search < 0:  # resting after a fruitless full turn
            self._search += 1
            return Plan.stopped(PlanStatus.STOP_NO_PROGRESS, h, "resting after a full search turn")
        # With a route, its point a little ahead stands for the goal in the view rules, and its
        # cost-to-go for the straight-line distance.
        aim = g if route is None else as_goal(route.aim)
        d_route = d0 if route is None else float(route.distance)
        bearing = abs(math.degrees(math.atan2(float(aim[1]), float(aim[0]))))
        # Someone walking at the robot: evading (the MPC's people term) beats turning to look.
        threat = person_closing_in(self._people, c)
        if (
            not threat
            and not goal_in_view(aim, acm.camera.hfov_deg, c.fov_margin_deg)
            and not (self._search > 0 and bearing <= c.search_max_bearing_deg)
        ):
            what = "goal" if route is None else "route"
            return self._rotate(
                grid, aim, StopReason.EMPTY_WINDOW, f"{what} bearing outside the field of view"
            )

        sol = self._optimise(self.mpc.solve, grid, aim, v0, w0, route)
        if not sol.feasible:
            self.mpc.reset_warm_start()
            return Plan.stopped(PlanStatus.STOP_INFEASIBLE, h, "no feasible rollout", solution=sol)
        needed = min(c.min_progress, 0.5 * (d_route - c.goal_tolerance))
        if sol.progress < needed and not threat:
            self.mpc.reset_warm_start()
            if d_route > c.explore_distance:
                # Nothing in view gains ground toward a far goal: turn to look for a way
                # (DESIGN.md: rotate in place instead of a permanent STOP).
                return self._wait_or_rotate(
                    grid, aim, StopReason.ALL_ZERO, f"no progress ({sol.progress:.2f} m): turning to search"
                )
            return Plan.stopped(
                PlanStatus.STOP_NO_PROGRESS,
                h,
                f"best safe trajectory gains {sol.progress:.2f} m < {needed:.2f} m",
                solution=sol,
            )

        sel = acm.selection
        pts, _, _ = densify(sol.waypoints[None, None], sel.densify_spacing)  # K = 1: no padding
        r, n = self._veto_term(grid, pts, sel)
        reach = float(torch.linalg.norm(sol.path, dim=-1).max())
        if n == 0 and reach >= sel.window[0]:
            return self._wait_or_rotate(
                grid, aim, StopReason.EMPTY_WINDOW, "no trusted sample in the r_cur window"
            )
        vouched = False
        if n == 0 and d0 >= sel.window[0]:
            # A short move toward a far goal: vet it on whatever part of it the camera sees.
            r, n = self._veto_term(grid, pts, dataclasses.replace(sel, window=(0.0, sel.window[1])))
            if n == 0 and c.memory_vouch and route is not None and route.free is not None:
                # The camera sees the ground only from ~0.56 m: a short move (evading someone,
                # creeping round a corner) runs over ground it saw a moment ago. The route
                # memory vouches for it when every sample lies on ground it observed free.
                vouched = bool(route.free(pts.reshape(-1, 2)).all())
            if n == 0 and not vouched:
                self.mpc.reset_warm_start()
                return self._wait_or_rotate(
                    grid, aim, StopReason.NOTHING_TRUSTED, "short trajectory with no sample in view: turning"
                )
        if n > 0 and r < acm.selection.tau:
            self.mpc.reset_warm_start()
            return Plan.stopped(
                PlanStatus.STOP_VETOED,
                h,
                f"veto: r_cur {r:.3f} < tau {acm.selection.tau}",
                solution=sol,
                r_cur=r,
                n_window=n,
                selection_reason=StopReason.ALL_VETOED,
            )
        return Plan(
            PlanStatus.GO,
            sol.waypoints.clone(),
            sol.controls.clone(),
            solution=sol,
            r_cur=r,
            n_window=n,
            message="go (short, over remembered free ground)" if vouched else "go",
        )
