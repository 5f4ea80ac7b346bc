"""Diagnostic: the privileged expert with less and less of its privilege, one rung at a time.

    python scripts/diag_expert_ladder.py --method=expert_cv_unknown --suite=dynanav85 \\
        --workers=2 --out=outputs/eval/expert_cv_unknown [every other scripts/eval.py flag]

`expert_cv` (the expert with constant-velocity people, `envs.methods`) still reads the
simulator's truth: the whole map, every person's present state all round, and who ignores the
robot. RECAST-MPC has none of these, and collides about twice as often. The rungs below take
privileges away from `expert_cv`'s own local planner (its rollout lattice, its hard people
margins, its cost-to-go), so the collision rate of each rung is what that planner reaches with
that much knowledge:

* `expert_cv_unknown`: nobody is known to see the robot. Every person gets the margin and the
  full horizon of one who ignores it (`ExpertParams.person_margin`), and the speed cap near
  people who see it never applies.
* `expert_cv_unknown_fwd`: also no reversing (speeds >= 0, as RECAST-MPC's `v_min` 0).
* `expert_cv_camera`: also people only as a forward camera and a tracker would give them: a
  person counts once seen within `HALF_FOV` of the heading and `RANGE` metres, and is kept
  at constant velocity from the last sighting for `MEMORY` seconds. The view has no occlusion
  test and the velocity is the true one, so this rung is still generous; the map stays true.
* `expert_cv_camera_map`: also the static map as a forward camera builds it: a body is known
  once the camera has seen part of it (`CameraMap`); until then its ground is free to the
  planner.

Two rungs sit between `expert` and `expert_cv` and split the crowd foresight `expert_cv` drops
(`foresight`): `expert_model_horizon` predicts people with the crowd model over its 3 s
rollouts but has no charge for the 8 s after; `expert_cv_future` predicts them at constant
velocity but keeps that charge. `expert_model_route_blind` is `expert_model_horizon` whose
crowd prediction does not know the routes (`predict_route_blind`); `expert_model_no_turnback`
knows them up to their ends but not the turn back there (`predict_no_turnback`).

Session 39, offset 0, SR / CR / compliance: `expert_model_horizon` 92.9 / 4.7 / 95.3 (the
full `expert`'s CR, 4.7, without the 8 s charge), `expert_model_route_blind` 96.5 / 30.6 /
95.3, `expert_cv` 94.1 / 37.6 / 98.4: predicting people by the crowd model over the 3 s
rollouts is worth 33 CR points, about 26 of them from knowing the routes, the rest from the
social forces. Session 45 (`docs/results/dynanav85_avx512/`): `expert_model_no_turnback`
92.9 / 7.1 / 93.8, so of those 26 points the turn back at a route's end is about 2.
`expert_cv_future` 97.6 / 31.8 / 95.3: the 8 s charge on top of constant velocity
gives a little of it.

Measured on dynanav85 offset 0 (session 38, `docs/results/dynanav85_epyc/expert_cv_*.md`),
SR / CR / compliance: `expert_cv` 94.1 / 37.6 / 98.4, `_unknown` 95.3 / 32.9 / 100,
`_unknown_fwd` 97.6 / 30.6 / 93.8, `_camera` 96.5 / 38.8 / 93.8 (offset 3: 97.6 / 37.6 /
87.5, against `expert_cv`'s 92.9 / 31.8 / 95.3). RECAST-MPC on offset 0: 82.4 / 74.1 / 92.2;
on the 69 episodes both it and `_camera` completed (`scripts/compare_runs.py`), CR 69.6
against 34.8, median time 26.2 s against 17.2 s on paths of 13.8 and 13.7 m. The hospital's
CR stays at 68-72 on the three rungs (84 for `expert_cv`). Session 39, offset 0:
`_camera_map` 97.6 / 35.3 / 93.8 (hospital CR 60, office 28, warehouse 28, outdoor 10; mean
episode 21.8 s), against `_camera`'s 96.5 / 38.8 / 93.8 (CR 4 episodes better, 7 worse): the
expert's planner loses nothing with a camera's knowledge of the static scene either.

Session 41, offset 0: `expert_cv_camera_map_slow` (the same planner, its speeds scaled to a
0.6 m/s top, `SLOW_SPEEDS`) 95.3 / 67.1 / 87.5, mean episode 30.3 s and exposure 5.8 s, against
`_camera_map`'s 97.6 / 35.3 / 93.8 at 21.8 s (CR 3 episodes better, 30 worse, McNemar p < 0.001;
on the 80 both completed, median time 27.5 s against 18.8 s). RECAST-MPC's 74.1, at 33.7 s, is
about what that pace gives the expert's own planner. The converse does not follow: RECAST-MPC
made 2-4 s faster per episode by relaxing its look-before-you-go rules (`mpc_optimistic_unknown`,
session 41) changed its CR by -9.4, -1.1 and +9.4 points on offsets 0-2, so a shorter episode
alone is not enough. `expert_cv_camera_map_slow_near`, slowed to 0.6 m/s only while a person is
within `NEAR_PERSON` (1.5 m), 96.5 / 50.6 / 89.1 at 23.7 s (exposure 4.2 s; CR 3 episodes better,
16 worse than `_camera_map`, McNemar p 0.004; on the 82 both completed, median time 20.0 s
against 19.0 s): half the slow rung's collisions come from its speed among people, at a
second's difference in episode length.

Session 42 (`scripts/fig_exposure.py`, `docs/results/exposure.*`): `_camera_map` at offsets
0-2 gives CR 35.3 / 36.5 / 43.5 with a mean exposure (seconds with a person within 0.5 m of
the footprint) of 2.9 / 2.7 / 3.0 s, against RECAST-MPC's 74.1 / 68.2 / 65.9 at 7.9 / 7.3 /
7.1 s. Per exposed second the two planners collide with people at about the same rate (0.19-
0.29 across the rungs and RECAST-MPC's variants), and the rungs lie on CR = 11.2 + 9.6 x
exposure: the rungs differ in how long they stay near people, not in how they fare there.

From the other side, RECAST-MPC handed every person's true state and the true static map in its
route memory and its MPC grid (`scripts/diag_true_map.py --method=mpc_true_map_people --set
memory_in_grid=all`) still gets CR 56.5 (mean episode 33.1 s): what separates the two is the
planner and its rules, not what they know.

Session 43, offset 0: which of RECAST-MPC's rules that hold the robot in place cost the expert's
planner its collisions (`RulesCameraMap`). `expert_cv_camera_map_rotate` (turning on the spot
whenever the route point 1.5 m ahead is more than 75 degrees off the heading) 97.6 / 38.8 / 89.1
at 21.1 s (CR 5 episodes better, 8 worse than `_camera_map`, p 0.58);
`expert_cv_camera_map_first_wait` (standing still for the first 2 s, RECAST-MPC's wait for its
judge's first answer) 95.3 / 47.1 / 90.6 at 24.1 s (9 better, 19 worse, p 0.087); both
(`expert_cv_camera_map_rules`) 96.5 / 52.9 / 93.8 at 23.4 s, exposure 4.0 s (8 better, 23
worse, p 0.011). Of the first collisions the wait adds, 3 of 19 begin within 4 s; the rest at
8-16 s, when the people timed to cross the robot's path meet it (`envs.scenes.common._crosser`
times them for a robot at 0.7 m/s from t = 0). `_first_wait` at offsets 1 and 2: CR 42.4 against
36.5 (9 better, 14 worse) and 48.2 against 43.5 (7 better, 11 worse); over offsets 0-2, 25
better and 44 worse (exact binomial p 0.029). `diag_first_answer.py` measures the same wait on
RECAST-MPC.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import eval as ev

from envs.methods import METHODS
from envs.methods.expert import ExpertMethod, ExpertParams
from envs.planning import extract_path
from envs.world import EgoCamera

CAMERA_MOUNT = EgoCamera().mount_x
"""Metres ahead of the robot's centre at which its camera sits."""
HALF_FOV = math.radians(45.0)
"""Half the simulated camera's 90-degree horizontal field of view."""
RANGE = 8.0
"""Metres within which the `_camera` rung sees a person."""
MEMORY = 2.0
"""Seconds a person out of sight is kept at constant velocity from the last sighting."""
FORWARD = (0.0, 0.2, 0.4, 0.6, 0.8, 1.0)
"""The expert's speeds without its reverse (-0.3 m/s)."""


class PeopleView:
    """What the expert reads of the crowd (`started`, `pos`, `vel`, `heading`, `ignores`), with
    every person taken to ignore the robot; any other attribute is the crowd's own."""

    def __init__(
        self, crowd: Any, started: np.ndarray | None = None, pos: np.ndarray | None = None, vel=None
    ) -> None:
        self._crowd = crowd
        n = len(crowd)
        self.started = crowd.started.copy() if started is None else started
        self.pos = crowd.pos if pos is None else pos
        self.vel = crowd.vel if vel is None else vel
        self.heading = crowd.heading
        self.ignores = np.ones(n, bool)

    def __len__(self) -> int:
        return len(self._crowd)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._crowd, name)


class EnvView:
    """The environment with its crowd replaced by a `PeopleView`."""

    def __init__(self, env: Any) -> None:
        self._env = env
        self.crowd: Any = PeopleView(env.crowd)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._env, name)


class UnknownIntent(ExpertMethod):
    """`expert_cv` that does not know who sees the robot (everyone ignores it)."""

    name = "expert_cv_unknown"
    privileged = True

    def __init__(self, forward_only: bool = False, name: str | None = None) -> None:
        params = ExpertParams(simulate_people=False, w_future=0.0)
        if forward_only:
            params = ExpertParams(simulate_people=False, w_future=0.0, speeds=FORWARD)
        super().__init__(params)
        if name is not None:
            self.name = name

    def reset(self, obs: dict, info: dict, env: Any = None) -> None:
        super().reset(obs, info, env)
        self._raw = env
        self.env = EnvView(env)

    def people_view(self) -> PeopleView:
        return PeopleView(self._raw.crowd)

    def act(self, obs: dict, info: dict) -> np.ndarray:
        self.env.crowd = self.people_view()
        return super().act(obs, info)


class CameraPeople(UnknownIntent):
    """`expert_cv_unknown_fwd` that knows only the people a forward camera has seen lately."""

    name = "expert_cv_camera"

    def __init__(self) -> None:
        super().__init__(forward_only=True)

    def reset(self, obs: dict, info: dict, env: Any = None) -> None:
        super().reset(obs, info, env)
        self._clock = 0.0
        self._seen: dict[int, tuple[float, np.ndarray, np.ndarray]] = {}

    def people_view(self) -> PeopleView:
        crowd, s = self._raw.crowd, self._raw.state
        self._clock += self.p.dt
        n = len(crowd)
        started, pos, vel = np.zeros(n, bool), np.zeros((n, 2)), np.zeros((n, 2))
        if n:
            visible = self._visible(crowd, s) & crowd.started
            for i in np.flatnonzero(visible):
                self._seen[int(i)] = (self._clock, crowd.pos[i].copy(), crowd.vel[i].copy())
            for i, (t0, p0, v0) in list(self._seen.items()):
                age = self._clock - t0
                if age > MEMORY + 1e-9:
                    del self._seen[i]
                    continue
                started[i], pos[i], vel[i] = True, p0 + v0 * age, v0
        return PeopleView(crowd, started, pos, vel)

    def _visible(self, crowd: Any, s: Any) -> np.ndarray:
        """(N,) the people in the camera's view now: within `HALF_FOV` and `RANGE` of the
        robot's heading (no occlusion test)."""
        return in_view(crowd.pos, (s.x, s.y, s.yaw))


MAP_RANGE = 8.0
"""Metres within which the `_camera_map` rung's camera reveals a static body."""
OCCLUDER_HEIGHT = 0.55
"""Bodies at least this tall (the camera's mount height) hide what lies behind them."""
SEE_EVERY = 5
"""Env steps between two looks of the `_camera_map` rung (RECAST-MPC's Delta)."""


def outline(body: Any, spacing: float = 0.1) -> np.ndarray:
    """(K, 2) world points every `spacing` m round a body's footprint (box or cylinder)."""
    if body.shape == "cylinder":
        r = float(body.size[0])
        a = np.linspace(0.0, 2 * math.pi, max(8, math.ceil(2 * math.pi * r / spacing)), endpoint=False)
        return np.stack([body.x + r * np.cos(a), body.y + r * np.sin(a)], 1)
    hx, hy = body.size[0] / 2, body.size[1] / 2
    corners = ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy))
    pts = []
    for (ax, ay), (bx, by) in zip(corners, corners[1:] + corners[:1], strict=True):
        k = max(1, math.ceil(math.hypot(bx - ax, by - ay) / spacing))
        t = np.arange(k) / k
        pts.append(np.stack([ax + t * (bx - ax), ay + t * (by - ay)], 1))
    local = np.concatenate(pts)
    c, s = math.cos(body.yaw), math.sin(body.yaw)
    x = body.x + c * local[:, 0] - s * local[:, 1]
    return np.stack([x, body.y + s * local[:, 0] + c * local[:, 1]], 1)


def seen_points(
    points: np.ndarray, eye: np.ndarray, yaw: float, occluders: Any, own: np.ndarray, step: float = 0.05
) -> np.ndarray:
    """(K,) whether each world point is in the forward view from `eye` (within `HALF_FOV`
    and `MAP_RANGE`) with no occluder footprint on the segment to it. `own` (K,) is each
    point's body index into `occluders.sdf_each`'s columns (-1: none): a point's own body
    never hides it, and every other body's interior does."""
    ok = in_view(points, (float(eye[0]), float(eye[1]), yaw)) & (
        np.linalg.norm(points - eye, axis=1) < MAP_RANGE
    )
    idx = np.flatnonzero(ok)
    if not len(idx) or occluders.sdf_each(eye[None]).shape[1] == 0:
        return ok
    rel = points[idx] - eye
    n = max(2, math.ceil(float(np.linalg.norm(rel, axis=1).max()) / step))
    t = (np.arange(1, n) / n)[None, :, None]
    ray = (eye[None, None] + t * rel[:, None]).reshape(-1, 2)
    each = occluders.sdf_each(ray).reshape(len(idx), n - 1, -1)  # (K', S, B)
    mine = own[idx]
    cols = np.arange(each.shape[2])[None, None, :]
    each = np.where((cols == mine[:, None, None]) & (mine[:, None, None] >= 0), np.inf, each)
    ok[idx] = (each > 0.0).all(axis=(1, 2))
    return ok


class CameraMap(CameraPeople):
    """`expert_cv_camera` whose static map holds only the bodies a forward camera has seen.

    A body is revealed, whole and for good, once a point of its footprint's outline has been
    within `HALF_FOV` and `MAP_RANGE` of the camera (at the robot's camera mount) with no
    footprint of a body at least `OCCLUDER_HEIGHT` tall in between, looked at every
    `SEE_EVERY` steps; the grid, the clearance distances and the cost-to-go are rebuilt from
    the revealed bodies when one is added. Bodies not yet seen are free ground to the planner.
    Still generous: a wall glimpsed at one end is known along its whole length, the scene's
    bounds are known, and the instruction stays the truth (its terrain, and the bodies it names,
    which are known from the start)."""

    name = "expert_cv_camera_map"

    def reset(self, obs: dict, info: dict, env: Any = None) -> None:
        super().reset(obs, info, env)
        lay = self.layout
        named = set(self.instruction.objects) if self.instruction is not None else set()
        self._known = np.array([bool(b.name) and b.name in named for b in lay.bodies], bool)
        tall = [i for i, b in enumerate(lay.bodies) if b.height >= OCCLUDER_HEIGHT]
        self._occluders = dataclasses.replace(lay, bodies=tuple(lay.bodies[i] for i in tall)).footprints()
        # `Footprints.sdf_each` puts boxes before discs: each tall body's column there.
        boxes = [i for i in tall if lay.bodies[i].shape == "box"]
        order = boxes + [i for i in tall if lay.bodies[i].shape != "box"]
        column = {b: k for k, b in enumerate(order)}
        outlines = [outline(b) for b in lay.bodies] or [np.zeros((0, 2))]  # a bare floor: none
        self._points = np.concatenate(outlines)
        self._owner = np.concatenate([np.full(len(o), i) for i, o in enumerate(outlines)]).astype(int)
        self._own_col = np.array([column.get(int(i), -1) for i in self._owner], int)
        self._look_in = 0
        self._look()

    def _look(self) -> None:
        """Reveal the bodies the camera sees now; rebuild the maps when any is new."""
        s = self._raw.state
        eye = np.array([s.x + CAMERA_MOUNT * math.cos(s.yaw), s.y + CAMERA_MOUNT * math.sin(s.yaw)])
        todo = ~self._known[self._owner]
        if not todo.any():
            return
        sel = np.flatnonzero(todo)
        seen = seen_points(self._points[sel], eye, s.yaw, self._occluders, self._own_col[sel])
        new = np.unique(self._owner[sel[seen]])
        if not len(new):
            return
        self._known[new] = True
        bodies = tuple(b for b, k in zip(self.layout.bodies, self._known, strict=True) if k)
        self.build_maps(dataclasses.replace(self.layout, bodies=bodies))

    def act(self, obs: dict, info: dict) -> np.ndarray:
        self._look_in -= 1
        if self._look_in <= 0:
            self._look()
            self._look_in = SEE_EVERY
        return super().act(obs, info)


class CameraMapOccluded(CameraMap):
    """`expert_cv_camera_map` whose camera also cannot see people through what hides them: a
    person counts as seen only when the segment from the camera (at the robot's mount) to
    their centre, or to a point `PERSON_SIDE` m to either side of it across the view, crosses
    no footprint of a body at least `OCCLUDER_HEIGHT` tall (`seen_points`, within
    `MAP_RANGE`, as the map rung's bodies). Other people hide nobody. The velocity is still
    the true one, kept at constant velocity `MEMORY` seconds after the last sighting."""

    name = "expert_cv_camera_map_occluded"

    def _visible(self, crowd: Any, s: Any) -> np.ndarray:
        ok = super()._visible(crowd, s)
        if not ok.any():
            return ok
        eye = np.array([s.x + CAMERA_MOUNT * math.cos(s.yaw), s.y + CAMERA_MOUNT * math.sin(s.yaw)])
        pos = crowd.pos[ok]
        rel = pos - eye
        side = np.stack([-rel[:, 1], rel[:, 0]], 1) / np.maximum(np.linalg.norm(rel, axis=1), 1e-9)[:, None]
        pts = np.concatenate([pos, pos + PERSON_SIDE * side, pos - PERSON_SIDE * side])
        seen = seen_points(pts, eye, s.yaw, self._occluders, np.full(len(pts), -1)).reshape(3, -1).any(0)
        out = ok.copy()
        out[ok] = seen
        return out


PERSON_SIDE = 0.2
"""Metres either side of a person's centre, across the camera's view, also tested for a line
of sight (the drawn body is 0.36-0.5 m wide): a person half behind a door frame is seen."""


def in_view(points: np.ndarray, pose: tuple[float, float, float]) -> np.ndarray:
    """(P,) whether world points (P, 2) lie within `HALF_FOV` of the heading of `pose` (x, y,
    yaw) and `RANGE` metres of it."""
    rel = np.asarray(points, float).reshape(-1, 2) - np.array(pose[:2], float)
    dist = np.linalg.norm(rel, axis=1)
    bearing = np.abs(np.angle(np.exp(1j * (np.arctan2(rel[:, 1], rel[:, 0]) - pose[2]))))
    return (dist < RANGE) & (bearing <= HALF_FOV)


def foresight(simulate_people: bool, future: bool, name: str) -> ExpertMethod:
    """The full `expert` with one of its two kinds of crowd foresight: the crowd model's own
    prediction over the rollout's horizon (`simulate_people`; else constant velocity), and the
    charge for ending where people who ignore the robot walk over the next 8 s (`future`,
    `ExpertParams.w_future`). Both read the crowd model (its routes and reactions)."""
    m = ExpertMethod(ExpertParams(simulate_people=simulate_people, w_future=3.0 if future else 0.0))
    m.name = name
    return m


def predict_route_blind(crowd: Any, steps: int, dt: float, robot_xy: np.ndarray, robot_yaw: float = 0.0):
    """(steps, N, 2) `Crowd.predict` with every person's route replaced by a straight walk
    along their present velocity at their preferred speed: the social forces (people, walls,
    the robot held still) stay, the waypoints (turns, doors, the turn back at a route's end)
    go. A person slower than 0.1 m/s is taken to stand."""
    twin = crowd.twin()
    speed = np.linalg.norm(crowd.vel, axis=1)
    unit = np.where(speed[:, None] > 0.1, crowd.vel / np.maximum(speed, 1e-9)[:, None], 0.0)
    far = crowd.pos + 100.0 * unit
    twin.specs = tuple(
        dataclasses.replace(sp, route=(tuple(crowd.pos[i]), tuple(far[i])), loop=False)
        for i, sp in enumerate(crowd.specs)
    )
    twin.target = np.ones(len(crowd), np.int64)
    twin.direction = np.ones(len(crowd), np.int64)
    twin.done = crowd.done | (speed <= 0.1)
    return twin.walk(steps, dt, robot_xy, robot_yaw)


class RouteBlindCrowd:
    """A crowd whose `predict` is `predict_route_blind`; every other attribute is the crowd's."""

    def __init__(self, crowd: Any) -> None:
        self._crowd = crowd

    def predict(self, steps: int, dt: float, robot_xy: np.ndarray, robot_yaw: float = 0.0) -> np.ndarray:
        return predict_route_blind(self._crowd, steps, dt, robot_xy, robot_yaw)

    def __len__(self) -> int:
        return len(self._crowd)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._crowd, name)


def predict_no_turnback(crowd: Any, steps: int, dt: float, robot_xy: np.ndarray, robot_yaw: float = 0.0):
    """(steps, N, 2) `Crowd.predict` that knows each person's route up to its end in the
    direction they walk now, but not the turn back there: past the route's last waypoint the
    person walks on along its last leg. The social forces stay: of the crowd model, this
    leaves out the turn back alone."""
    twin = crowd.twin()
    routes = []
    for i, sp in enumerate(crowd.specs):
        pts = [tuple(map(float, crowd.pos[i]))]
        if len(sp.route) >= 2 and not crowd.done[i]:
            t, d = int(crowd.target[i]), int(crowd.direction[i])
            ahead = sp.route[t:] if d > 0 else sp.route[t::-1]
            pts += [tuple(map(float, q)) for q in ahead]
        if len(pts) >= 2:
            a, b = np.asarray(pts[-2]), np.asarray(pts[-1])
            leg = b - a
            n = float(np.linalg.norm(leg))
            if n > 1e-6:
                pts.append(tuple(map(float, b + 100.0 * leg / n)))
        if len(pts) < 2:
            pts.append(pts[0])
        routes.append(tuple(pts))
    twin.specs = tuple(
        dataclasses.replace(sp, route=routes[i], loop=False) for i, sp in enumerate(crowd.specs)
    )
    twin.target = np.ones(len(crowd), np.int64)
    twin.direction = np.ones(len(crowd), np.int64)
    twin.done = crowd.done.copy()
    return twin.walk(steps, dt, robot_xy, robot_yaw)


class NoTurnBackCrowd(RouteBlindCrowd):
    """A crowd whose `predict` is `predict_no_turnback`."""

    def predict(self, steps: int, dt: float, robot_xy: np.ndarray, robot_yaw: float = 0.0) -> np.ndarray:
        return predict_no_turnback(self._crowd, steps, dt, robot_xy, robot_yaw)


class RouteBlind(ExpertMethod):
    """`expert_model_horizon` whose crowd prediction does not know the people's routes."""

    name = "expert_model_route_blind"
    crowd_view: type[RouteBlindCrowd] = RouteBlindCrowd
    """The crowd the planner predicts with, wrapping the environment's."""

    def __init__(self) -> None:
        super().__init__(ExpertParams(simulate_people=True, w_future=0.0))

    def reset(self, obs: dict, info: dict, env: Any = None) -> None:
        super().reset(obs, info, env)
        self.env = EnvView(env)
        self.env.crowd = self.crowd_view(env.crowd)


class NoTurnBack(RouteBlind):
    """`expert_model_horizon` whose crowd prediction knows the routes but not the turn back at
    their ends (`predict_no_turnback`)."""

    name = "expert_model_no_turnback"
    crowd_view = NoTurnBackCrowd


SLOW_SPEEDS = (0.0, 0.12, 0.24, 0.36, 0.48, 0.6)
"""`FORWARD` scaled to a 0.6 m/s top speed (the `_slow` rung)."""


class SlowCameraMap(CameraMap):
    """`expert_cv_camera_map` that drives no faster than 0.6 m/s (`SLOW_SPEEDS`): its episodes
    take about as long as RECAST-MPC's, so its collision rate says how much of the gap between
    the two is the time spent among people rather than the way the planner avoids them."""

    name = "expert_cv_camera_map_slow"

    def __init__(self) -> None:
        super().__init__()
        self.p = dataclasses.replace(self.p, speeds=SLOW_SPEEDS)


NEAR_PERSON = 1.5
"""Metres (robot centre to a person's centre) within which the `_slow_near` rung slows."""


class SlowNearCameraMap(CameraMap):
    """`expert_cv_camera_map` that drives no faster than 0.6 m/s (`SLOW_SPEEDS`) while a person
    stands within `NEAR_PERSON` m of it, and at its full speeds otherwise: whether the slow
    rung's collisions come from its speed among people or from the length of its episodes. The
    trigger reads every person's true position (a diagnostic's choice: the rung varies the
    expert's speed, not what it knows)."""

    name = "expert_cv_camera_map_slow_near"

    def reset(self, obs: dict, info: dict, env: Any = None) -> None:
        super().reset(obs, info, env)
        self._full = (self._v_cmd, self._w_cmd, self._v2, self._w2)
        self._slow = self.lattice(SLOW_SPEEDS)

    def act(self, obs: dict, info: dict) -> np.ndarray:
        crowd, s = self._raw.crowd, self._raw.state
        near = bool(
            len(crowd)
            and crowd.started.any()
            and np.linalg.norm(crowd.pos[crowd.started] - np.array([s.x, s.y]), axis=1).min() < NEAR_PERSON
        )
        self._v_cmd, self._w_cmd, self._v2, self._w2 = self._slow if near else self._full
        return super().act(obs, info)


FIRST_ANSWER = 2.0
"""Seconds RECAST-MPC stands still at the start of an episode waiting for its judge's first
answer (its `STOP_UNVERIFIED`: 2.08 s per episode at offset 0, `diag_plan_time_rules.md`; the
judge's lag of 2-6 Delta of 0.5 s has a mean of 2 s)."""
VIEW_LIMIT = math.radians(75.0)
"""RECAST-MPC's view rule: beyond this bearing of its route point it turns on the spot (the
camera's 90-degree view less `MPCConfig.fov_margin_deg`, -30)."""
VIEW_DISTANCE = 1.5
"""Metres along the route of the point the view rule aims at (`RouteMemoryConfig.view_distance`)."""
ROTATE_SPEED = 0.8
"""rad/s of RECAST-MPC's turn on the spot (`MPCConfig.rotate_speed`)."""


class RulesCameraMap(CameraMap):
    """`expert_cv_camera_map` under two of RECAST-MPC's rules that hold the robot in place: it
    stands still for the first `FIRST_ANSWER` seconds (`first_wait`), and it turns on the spot at
    `ROTATE_SPEED`, towards its route, whenever the route point `VIEW_DISTANCE` m ahead lies more
    than `VIEW_LIMIT` off its heading (`rotate`). The route is the steepest descent on the
    planner's own cost-to-go. Everything else is the rung's planner: how much of the gap between
    it and RECAST-MPC those two rules make. The command is chosen by the planner first (so its
    camera and its memory of people go on as they would), then overridden by the rule."""

    name = "expert_cv_camera_map_rules"

    def __init__(self, rotate: bool = True, first_wait: bool = True, name: str | None = None) -> None:
        super().__init__()
        self.rotate, self.first_wait = rotate, first_wait
        if name is not None:
            self.name = name

    def reset(self, obs: dict, info: dict, env: Any = None) -> None:
        super().reset(obs, info, env)
        self._elapsed = 0.0

    def route_bearing(self) -> float | None:
        """Radians from the heading to the route point `VIEW_DISTANCE` m ahead (None at the
        goal or off every route)."""
        s = self._raw.state
        steps = math.ceil(VIEW_DISTANCE / self.grid.res) + 2
        path = extract_path(self.grid, self.fields[self.stage], (s.x, s.y), max_steps=steps)
        if path is None or len(path) < 2:
            return None
        seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
        k = int(np.searchsorted(np.cumsum(seg), VIEW_DISTANCE))
        aim = path[min(k + 1, len(path) - 1)]
        return float(np.angle(np.exp(1j * (math.atan2(aim[1] - s.y, aim[0] - s.x) - s.yaw))))

    def act(self, obs: dict, info: dict) -> np.ndarray:
        cmd = super().act(obs, info)
        self._elapsed += self.p.dt
        if self.first_wait and self._elapsed <= FIRST_ANSWER + 1e-9:
            return np.zeros(2, np.float32)
        if self.rotate:
            bearing = self.route_bearing()
            if bearing is not None and abs(bearing) > VIEW_LIMIT:
                return np.array([0.0, math.copysign(ROTATE_SPEED, bearing)], np.float32)
        return cmd


RUNGS = {
    "expert_model_route_blind": RouteBlind,
    "expert_model_no_turnback": NoTurnBack,
    "expert_model_horizon": lambda: foresight(True, False, "expert_model_horizon"),
    "expert_cv_future": lambda: foresight(False, True, "expert_cv_future"),
    "expert_cv_unknown": UnknownIntent,
    "expert_cv_unknown_fwd": lambda: UnknownIntent(forward_only=True, name="expert_cv_unknown_fwd"),
    "expert_cv_camera": CameraPeople,
    "expert_cv_camera_map": CameraMap,
    "expert_cv_camera_map_occluded": CameraMapOccluded,
    "expert_cv_camera_map_slow": SlowCameraMap,
    "expert_cv_camera_map_slow_near": SlowNearCameraMap,
    "expert_cv_camera_map_rules": RulesCameraMap,
    "expert_cv_camera_map_rotate": lambda: RulesCameraMap(
        first_wait=False, name="expert_cv_camera_map_rotate"
    ),
    "expert_cv_camera_map_first_wait": lambda: RulesCameraMap(
        rotate=False, name="expert_cv_camera_map_first_wait"
    ),
}


def main(argv: list[str] | None = None) -> dict:
    for name, cls in RUNGS.items():
        METHODS.setdefault(name, cls)
    return ev.main(ev.cli(argv, description=__doc__))


if __name__ == "__main__":
    main()
