"""Track detected people across Δ steps and predict them at constant velocity.

**A named addition to the method.** The paper's M^C holes are static: a person is cut out of
the map where the current frame sees them, and the next frame moves the hole. People move
about 0.6 m per Δ, so a planner that treats them as standing still meets them where they walk
to (measured on `dynanav85`: most of RECAST-MPC's collisions are with people). The tracker
turns the current frame's person detections (their ground points, the same perception the AC
map uses, never simulator truth) into world-frame tracks with a velocity, and the MPC
(`MPPIPlanner.solve(people=)`) keeps its rollouts away from their constant-velocity
predictions.

Association is greedy nearest-neighbour within `gate` metres between consecutive updates;
a track's velocity is the exponentially smoothed displacement per second, with a weight that
depends on the time between updates (so the runtime may update every Δ or every control
tick); a track not seen for more than `max_unseen` seconds is dropped (the camera sees only
ahead, so a person beside the robot lives on briefly at its predicted position).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["PersonTracker", "TrackerConfig", "TrafficConfig", "TrafficMemory", "person_centres"]


def person_centres(ground_xy: np.ndarray, camera_x: float, depth: float) -> np.ndarray:
    """Body-frame centres (P, 2) of people from their detections' ground points (P, 2).

    A detection box's bottom row meets the ground at the person's near side, so its ground point
    (`grounding.geometry.box_ground_points`) lies about one body radius short of the person's
    centre along the camera's horizontal ray. Every people rule reads a track as the person's
    centre (the MPC's gap is the distance minus both radii), so each point is pushed `depth`
    metres on along the ray from the camera at body (camera_x, 0). Measured on dynanav85 (office
    12 of offset 2, 24 tracks of people 0.9-1.7 m ahead against the simulator's truth): the raw
    ground points lay 0.23-0.26 m nearer than the people's centres.

    Args:
        ground_xy: (P, 2) body-frame ground points (x forward, y left), metres; rows that are
            not finite, or lie at the camera, are returned as they are.
        camera_x: the camera's forward offset from the body origin, metres.
        depth: metres to push each point on (>= 0; 0 returns the points unchanged).

    Raises:
        ValueError: a shape other than (P, 2), or a negative or non-finite `depth`.
    """
    g = np.asarray(ground_xy, float)
    if g.ndim != 2 or g.shape[1] != 2:
        raise ValueError(f"ground_xy must be (P, 2), got shape {g.shape}")
    if not (math.isfinite(depth) and depth >= 0.0):
        raise ValueError(f"depth must be a finite distance >= 0 m, got {depth}")
    out = g.copy()
    if depth == 0.0 or len(g) == 0:
        return out
    ray = g - np.array([camera_x, 0.0])
    ok = np.isfinite(g).all(axis=1)
    n = np.linalg.norm(np.where(ok[:, None], ray, 0.0), axis=1)
    ok &= n > 1e-9
    out[ok] = g[ok] + depth * ray[ok] / n[ok, None]
    return out


@dataclass(frozen=True)
class TrackerConfig:
    gate: float = 1.2
    """Metres: a detection continues a track whose prediction lies this close."""
    smoothing: float = 0.5
    """Weight of the newest displacement in the velocity estimate for updates 0.5 s apart (1:
    no smoothing); updates dt apart weigh it 1 - (1 - smoothing)^(dt / 0.5). A new track's
    estimate reaches about 80% of a steady walker's speed after three updates, so a person
    walking at the robot is first predicted too slow (traced on office 0 of offset 0: 0.2 m/s
    for someone walking at 1.0). At 1.0 on dynanav85 offset 0 (session 38,
    `docs/results/dynanav85_epyc/mpc_tracker_smoothing1.*`) SR / CR / compliance 78.8 / 74.1 /
    93.8 against 82.4 / 74.1 / 92.2: no change in the collision rate."""
    max_speed: float = 2.0
    """m/s: velocity estimates are clamped to this (a mismatch is not a sprint)."""
    max_unseen: float = 1.0
    """Seconds a track survives unseen (predicted forward) before it is dropped. At 2.0 on the
    frozen dynanav85 (offset 0, session 10's defaults otherwise; docs/results/dynanav85/
    mpc_unseen2.*) SR / CR / compliance 69.4 / 67.1 / 84.4 against 69.4 / 71.8 / 90.6: four
    instructions newly broken by a few centimetres (two keep-away grazes, a rug, a missed
    pass-between), 156 collisions with people against 162."""
    max_unseen_hidden: float = 1.0
    """Seconds a track survives unseen while its prediction lies outside the camera's view
    (`PersonTracker.update(view=)`: beyond the field of view's edge), where no detection can
    continue it, and never less than `max_unseen`; a track unseen inside the view is dropped
    after `max_unseen`, as a missed or false detection. 1.0 (at most `max_unseen`): no
    difference. A person who walks out of the 90° view beside the robot was forgotten after
    1 s and the robot turned into them (traced:
    hospital 20 of offset 2 under a yield, the person lost at bearing -72° at t = 19.3 s,
    the yield broken at 20.2 s after a right turn at 0.8 m/s). At 3.0 on the 52 yield
    episodes of dynanav85 offsets 0-3 (session 29, `scripts/eval.py --instruction=yield --set
    people.max_unseen_hidden=3`, scratch runs): SR 18, compliant 44, with a collision 48,
    against 19, 49 and 46 at 1.0 (a track predicted on for 3 s drifts from the person it
    stood for: traced on hospital 2 of offset 1, a stale track beside the robot while the
    real person, out of view at 54°, was walked toward); not adopted."""
    merge_distance: float = 0.0
    """Metres: of two tracks closer than this (two people's 0.25 m bodies would overlap) the
    younger is dropped: a person whose box was split or cut at the image edge, not two. 0 (the
    default): off. At 0.45 on the frozen dynanav85 (offset 0, session 6's defaults otherwise)
    SR / CR / compliance 61.2 / 68.2 / 81.2 against 65.9 / 68.2 / 85.9 (1 success won, 5
    lost)."""

    def __post_init__(self) -> None:
        if not 0.0 < self.smoothing <= 1.0:
            raise ValueError(f"TrackerConfig: smoothing must be in (0, 1], got {self.smoothing}")
        if self.gate <= 0 or self.max_speed <= 0 or self.max_unseen < 0:
            raise ValueError("TrackerConfig: gate and max_speed must be > 0, max_unseen >= 0")
        if not (math.isfinite(self.max_unseen_hidden) and self.max_unseen_hidden >= 0.0):
            raise ValueError(
                f"TrackerConfig: max_unseen_hidden must be a finite time >= 0 s, got {self.max_unseen_hidden}"
            )


def _in_view(point: np.ndarray, cam_pose: np.ndarray, half_fov: float) -> bool:
    """Whether a world point lies ahead of the camera at world pose (x, y, yaw) within
    `half_fov` radians of its axis."""
    dx, dy = float(point[0]) - float(cam_pose[0]), float(point[1]) - float(cam_pose[1])
    c, s = math.cos(float(cam_pose[2])), math.sin(float(cam_pose[2]))
    fwd, side = c * dx + s * dy, -s * dx + c * dy
    return fwd > 0.0 and abs(math.atan2(side, fwd)) <= half_fov


@dataclass
class _Track:
    pos: np.ndarray
    vel: np.ndarray
    unseen: float = 0.0
    age: int = 0


class PersonTracker:
    """World-frame tracks of detected people."""

    def __init__(self, cfg: TrackerConfig | None = None) -> None:
        self.cfg = cfg or TrackerConfig()
        self.reset()

    def reset(self) -> None:
        self.tracks: list[_Track] = []
        self._time: float | None = None

    def update(
        self,
        points_world: np.ndarray,
        t: float,
        view: tuple[np.ndarray, float] | None = None,
    ) -> None:
        """Associate this frame's person ground points (P, 2), world frame, at time t (s).

        `view`: the camera's world pose (x, y, yaw) and half field of view (rad). A track
        unmatched with its prediction outside it survives `max_unseen_hidden` instead of
        `max_unseen` (None: every track is taken to be in view)."""
        pts = np.asarray(points_world, float).reshape(-1, 2)
        pts = pts[np.isfinite(pts).all(1)]
        dt = 0.0 if self._time is None else max(float(t) - self._time, 0.0)
        self._time = float(t)
        cfg = self.cfg
        pred = [tr.pos + tr.vel * dt for tr in self.tracks]
        used = np.zeros(len(pts), bool)
        pairs = []
        if len(pred) and len(pts):
            d = np.linalg.norm(np.asarray(pred)[:, None] - pts[None], axis=-1)
            for flat in np.argsort(d, axis=None):
                i, j = divmod(int(flat), len(pts))
                if d[i, j] > cfg.gate:
                    break
                if used[j] or any(p[0] == i for p in pairs):
                    continue
                pairs.append((i, j))
                used[j] = True
        matched = {i for i, _ in pairs}
        alpha = 1.0 - (1.0 - cfg.smoothing) ** (dt / 0.5)
        for i, j in pairs:
            tr = self.tracks[i]
            if dt > 0:
                v = (pts[j] - tr.pos) / dt
                v = v if tr.age > 0 else v * 0.5  # a first displacement is the least certain
                tr.vel = (1 - alpha) * tr.vel + alpha * v
                speed = float(np.linalg.norm(tr.vel))
                if speed > cfg.max_speed:
                    tr.vel *= cfg.max_speed / speed
            tr.pos = pts[j].copy()
            tr.unseen = 0.0
            tr.age += 1
        kept = []
        hidden = view is not None and cfg.max_unseen_hidden > cfg.max_unseen  # else no difference
        for i, tr in enumerate(self.tracks):
            limit = cfg.max_unseen
            if i not in matched:
                tr.pos = pred[i]
                tr.unseen += dt
                if hidden and not _in_view(tr.pos, *view):
                    limit = cfg.max_unseen_hidden
            if tr.unseen <= limit + 1e-9:
                kept.append(tr)
        kept += [_Track(pts[j].copy(), np.zeros(2)) for j in range(len(pts)) if not used[j]]
        self.tracks = self._merge(kept)

    def _merge(self, tracks: list[_Track]) -> list[_Track]:
        """Drop the younger of any two tracks closer than `merge_distance` (oldest first)."""
        if len(tracks) < 2 or self.cfg.merge_distance <= 0:
            return tracks
        out: list[_Track] = []
        for tr in sorted(tracks, key=lambda t: (-t.age, t.unseen)):
            if all(float(np.linalg.norm(tr.pos - o.pos)) >= self.cfg.merge_distance for o in out):
                out.append(tr)
        return out

    def state_body(self, pose: np.ndarray, t: float | None = None) -> np.ndarray:
        """(P, 4) tracks as body-frame (x, y, vx, vy) in the frame of world `pose` (x, y, yaw),
        predicted at constant velocity to time `t` (s; default: the last update's time)."""
        if not self.tracks:
            return np.zeros((0, 4))
        c, s = math.cos(pose[2]), math.sin(pose[2])
        rot = np.array([[c, s], [-s, c]])  # world -> body
        ahead = 0.0 if t is None or self._time is None else max(float(t) - self._time, 0.0)
        world = np.stack([tr.pos + tr.vel * ahead for tr in self.tracks])
        pos = (world - np.asarray(pose[:2], float)) @ rot.T
        vel = np.stack([tr.vel for tr in self.tracks]) @ rot.T
        return np.concatenate([pos, vel], 1)


@dataclass(frozen=True)
class TrafficConfig:
    """The people-traffic memory (`TrafficMemory`, a named addition to the method).

    People in the benchmark walk routes back and forth, and those who ignore the robot walk into
    it where it stands. Constant velocity foresees them 3 s ahead; what the privileged expert has
    beyond that (`ExpertParams.w_future`: it is charged for ending a rollout where they will walk
    in the next seconds) is measured by `scripts/diag_expert_ladder.py`. This memory is the
    camera's stand-in: the ground the tracked people have walked over lately, so the MPC can be
    charged for ending its rollouts in their lanes (`MPCConfig.w_traffic`)."""

    resolution: float = 0.2
    """Metres per cell of the world grid."""
    size: float = 60.0
    """Metres: the grid's side, centred where the robot stands at its first update."""
    radius: float = 0.45
    """Metres round a track's position that it marks: a person's and the robot's half-width."""
    min_speed: float = 0.2
    """m/s: slower tracks (standing people, fresh tracks) leave no trail."""
    decay: float = 60.0
    """Seconds: the e-folding time of a trail."""
    saturation: float = 0.5
    """Seconds of marking after which a cell's traffic reaches 1 - 1/e."""

    def __post_init__(self) -> None:
        for name in ("resolution", "size", "radius", "decay", "saturation"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"TrafficConfig: {name} must be a finite value > 0, got {v}")
        if not (math.isfinite(self.min_speed) and self.min_speed >= 0.0):
            raise ValueError(f"TrafficConfig: min_speed must be a finite speed >= 0, got {self.min_speed}")


class TrafficMemory:
    """World grid of how long walking people were tracked on each cell, decaying with time."""

    def __init__(self, cfg: TrafficConfig | None = None) -> None:
        self.cfg = cfg or TrafficConfig()
        self.n = max(1, round(self.cfg.size / self.cfg.resolution))
        r = math.ceil(self.cfg.radius / self.cfg.resolution)
        di, dj = np.meshgrid(np.arange(-r, r + 1), np.arange(-r, r + 1), indexing="ij")
        keep = np.hypot(di, dj) * self.cfg.resolution <= self.cfg.radius + 1e-9
        self._disc = np.stack([di[keep], dj[keep]], 1)
        self.reset()

    def reset(self) -> None:
        self.heat = np.zeros((self.n, self.n), np.float32)
        self.origin: np.ndarray | None = None
        self._time: float | None = None

    def index(self, xy: np.ndarray) -> np.ndarray:
        """(K, 2) integer cells (row: world x, column: world y) of world points (K, 2)."""
        if self.origin is None:
            raise RuntimeError("TrafficMemory.index called before the first update()")
        return np.floor((np.asarray(xy, float).reshape(-1, 2) - self.origin) / self.cfg.resolution).astype(
            int
        )

    def update(self, people_world: np.ndarray, t: float, anchor: np.ndarray) -> None:
        """Decay the trails to time `t` (s) and mark the cells within `radius` of every track
        (P, 4) world (x, y, vx, vy) walking at `min_speed` or more, for the seconds since the
        last update. `anchor`: a world (x, y) the grid is centred on at the first update."""
        p = np.asarray(people_world, float).reshape(-1, 4)
        if self.origin is None:
            self.origin = np.asarray(anchor, float).reshape(2)[:2] - 0.5 * self.n * self.cfg.resolution
        dt = 0.0 if self._time is None else max(float(t) - self._time, 0.0)
        self._time = float(t)
        if dt <= 0.0:
            return
        self.heat *= math.exp(-dt / self.cfg.decay)
        p = p[np.isfinite(p).all(1)]
        walking = p[np.hypot(p[:, 2], p[:, 3]) >= self.cfg.min_speed]
        if not len(walking):
            return
        cells = (self.index(walking[:, :2])[:, None, :] + self._disc[None]).reshape(-1, 2)
        cells = np.unique(cells[((cells >= 0) & (cells < self.n)).all(1)], axis=0)
        self.heat[cells[:, 0], cells[:, 1]] += dt

    def traffic_at(self, xy: np.ndarray) -> np.ndarray:
        """(K,) traffic in [0, 1) at world points (K, 2): 1 - exp(-seconds / saturation);
        0 off the grid and before the first update."""
        pts = np.asarray(xy, float).reshape(-1, 2)
        out = np.zeros(len(pts), np.float32)
        if self.origin is None:
            return out
        ij = self.index(pts)
        ok = ((ij >= 0) & (ij < self.n)).all(1)
        out[ok] = 1.0 - np.exp(-self.heat[ij[ok, 0], ij[ok, 1]] / self.cfg.saturation)
        return out
