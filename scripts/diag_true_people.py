"""Diagnostic: RECAST-MPC with simulator-truth people in place of its person tracker.

    python scripts/diag_true_people.py --method=mpc_true_people --suite=dynanav85 --workers=2 \\
        --out=outputs/eval/mpc_true_people [every other scripts/eval.py flag]

**Not a method, and it breaks the data-flow rule on purpose**: the planner is handed every
started pedestrian's true position and velocity (360 degrees, no occlusion, no lag, within
`RANGE` metres) where it would read the tracker's constant-velocity tracks of the people the
camera detected. Everything else (judge, maps, route, MPC) is RECAST-MPC at its defaults. It
measures how much of the collision rate comes from perceiving people (a 90-degree camera, a
ground point per detection) rather than from what the planner does with them.

    python scripts/diag_true_people.py --method=mpc_model_people ...

`mpc_model_people` (`ModelPeopleMPC`) also hands the MPC the crowd model's own prediction of
those people over its horizon in place of constant velocity: the foresight that takes the
privileged expert's collision rate from 37.6 to 4.7 (`diag_expert_ladder.py`).
`mpc_model_people_no_turnback` and `mpc_model_people_route_blind` hand it parts of that
foresight: the crowd model knowing the routes but not the turn back at their ends
(`diag_expert_ladder.predict_no_turnback`), and the crowd model with straight walks in place of
the routes (`predict_route_blind`). Session 45, offset 0, in session 44's lattice regime
(`--set mpc.people_veto_margin=0.3 --set mpc.search=lattice --set person_slow_factor=1.0
--lag=1 --judge-noise=0`; `docs/results/dynanav85_avx512/mpc_model_people_lattice*`), SR / CR /
compliance: constant velocity 82.4 / 57.6 / 100, route-blind 81.2 / 51.8 / 96.9, no turn back
74.1 / 36.5 / 98.4, the crowd model 72.9 / 29.4 / 98.4.

    python scripts/diag_true_people.py --method=mpc_true_people_camera ...

`mpc_true_people_camera` (`CameraTruePeopleMPC`) hands over only what a forward camera could
show: each person's true state while within the camera's 90 degrees and 8 m, kept 2 s at
constant velocity after the last sighting. Session 51 at the defaults
(`docs/results/dynanav85_avx512*/mpc_true_people_camera.*`, `mpc_true_people.*`), SR / CR /
compliance: offset 0 80.0 / 62.4 / 89.1 against every person's truth 80.0 / 58.8 / 96.9 and
the tracker's 82.4 / 69.4 / 92.2; offset 1 88.2 / 63.5 / 93.8 against the tracker's 85.9 /
64.7 / 95.3 (over offsets 0-1, CR 16 episodes better and 9 worse than the tracker).

    python scripts/diag_true_people.py --method=mpc_true_people_history ...

Three predictors a camera-limited runtime could carry, handed true people first to bound what
they are worth (session 53, `docs/results/dynanav85_avx512*/`): `mpc_true_people_route_follow`
(people walking along the robot's true shortest route follow it, `diag_prediction.
route_follow_prediction`), `mpc_true_people_history` (what walkers did next where they walked
before, `history_prediction`, from every person's true track) and
`mpc_true_people_camera_history` (the camera's true people, the history only of what the camera
showed). SR / CR / compliance at offset 0: 82.4 / 62.4 / 96.9, 81.2 / 54.1 / 95.3 and 81.2 /
60.0 / 90.6, against constant velocity's 80.0 / 58.8 / 96.9 (all round) and 80.0 / 62.4 / 89.1
(the camera's); the camera's history at offset 1 85.9 / 61.2 / 95.3 against 88.2 / 63.5 / 93.8.
Over offsets 0-1 the camera's history gains 4 of 170 collision-free episodes (6 better, 2 worse).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
import eval as ev  # registers mpc
from diag_expert_ladder import MEMORY, in_view, predict_no_turnback, predict_route_blind
from diag_prediction import history_prediction, route_follow_prediction

from envs.nav_env import DT
from envs.scenes.common import _shortest
from recast_policy.runtime.method import RecastMPCMethod

RANGE = 10.0
"""Metres: people farther from the robot are not handed to the planner."""


class TruePeopleMPC(RecastMPCMethod):
    name = "mpc_true_people"
    privileged = True

    def reset(self, obs: dict, info: dict, env: Any = None) -> None:
        if env is None:
            raise RuntimeError("mpc_true_people needs the environment (privileged)")
        super().reset(obs, info)
        tracker = self.nav.tracker
        if tracker is None:
            raise RuntimeError("mpc_true_people needs the navigator's person tracker (people=None)")

        def state_body(pose: np.ndarray, t: float | None = None) -> np.ndarray:
            crowd = env.crowd
            if crowd is None or not len(crowd.pos):
                return np.zeros((0, 4))
            c, s = math.cos(pose[2]), math.sin(pose[2])
            rot = np.array([[c, s], [-s, c]])  # world -> body
            pos = (crowd.pos - np.asarray(pose[:2], float)) @ rot.T
            vel = crowd.vel @ rot.T
            keep = crowd.started & (np.linalg.norm(pos, axis=1) < RANGE)
            return np.concatenate([pos, vel], 1)[keep]

        tracker.state_body = state_body  # the navigator asks the tracker for people here


def camera_people(env: Any) -> Any:
    """A `PersonTracker.state_body` stand-in: the true position and velocity of each person
    while within the camera's 90 degrees and 8 m of the robot (`diag_expert_ladder.in_view`, no
    occlusion test), then kept `MEMORY` s at constant velocity from the last sighting."""
    seen: dict[int, tuple[float, np.ndarray, np.ndarray]] = {}

    def state_body(pose: np.ndarray, t: float | None = None) -> np.ndarray:
        crowd, st = env.crowd, env.state
        if crowd is None or not len(crowd.pos):
            return np.zeros((0, 4))
        now = env.steps * DT
        visible = in_view(crowd.pos, (st.x, st.y, st.yaw)) & crowd.started
        for i in np.flatnonzero(visible):
            seen[int(i)] = (now, crowd.pos[i].copy(), crowd.vel[i].copy())
        at = now if t is None else float(t)
        rows = []
        for i, (t0, p0, v0) in list(seen.items()):
            if now - t0 > MEMORY + 1e-9:
                del seen[i]
                continue
            rows.append(np.concatenate([p0 + v0 * (at - t0), v0]))
        if not rows:
            return np.zeros((0, 4))
        world = np.array(rows)
        c, s = math.cos(pose[2]), math.sin(pose[2])
        rot = np.array([[c, s], [-s, c]])  # world -> body
        pos = (world[:, :2] - np.asarray(pose[:2], float)) @ rot.T
        return np.concatenate([pos, world[:, 2:] @ rot.T], 1)

    return state_body


class CameraTruePeopleMPC(RecastMPCMethod):
    """`mpc_true_people` limited to what a forward camera could show: each person's true
    position and velocity while they are within the camera's 90 degrees and 8 m of the robot
    (`diag_expert_ladder.in_view`, no occlusion test), then kept for 2 s at constant velocity
    from the last sighting (`diag_expert_ladder.MEMORY`), as the expert's `_camera` rung reads
    them. Against `mpc_true_people` (every person, 360 degrees) it measures what the camera's
    field of view costs; against the tracker, what the tracker's own estimates cost."""

    name = "mpc_true_people_camera"
    privileged = True

    def reset(self, obs: dict, info: dict, env: Any = None) -> None:
        if env is None:
            raise RuntimeError("mpc_true_people_camera needs the environment (privileged)")
        super().reset(obs, info)
        tracker = self.nav.tracker
        if tracker is None:
            raise RuntimeError("mpc_true_people_camera needs the navigator's person tracker (people=None)")
        tracker.state_body = camera_people(env)  # the navigator asks the tracker for people here


def mpc_prediction(body: np.ndarray, cfg: Any) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """What `MPPIPlanner._predict_people` returns, from (T, P, 2) body-frame positions at the
    MPC's T substeps: x (T, P), y (T, P) and the time weight (T,) of `cfg` (`MPCConfig`)."""
    t = (torch.arange(body.shape[0], dtype=torch.float32) + 1.0) * cfg.dt
    wt = torch.exp(-t / cfg.people_decay) * (t <= cfg.people_horizon)
    px = torch.as_tensor(body[..., 0], dtype=torch.float32).contiguous()
    py = torch.as_tensor(body[..., 1], dtype=torch.float32).contiguous()
    return px, py, wt


class ModelPeopleMPC(TruePeopleMPC):
    """`mpc_true_people` whose MPC also predicts the people by the crowd model itself
    (`Crowd.predict`, the robot held still) in place of constant velocity: the foresight the
    privileged expert has (`diag_expert_ladder.py --method=expert_model_horizon`). Every other
    rule still reads the people at constant velocity."""

    name = "mpc_model_people"

    def crowd_prediction(self, crowd: Any, steps: int, dt: float, xy: np.ndarray, yaw: float) -> np.ndarray:
        """(steps, N, 2) world positions of the crowd's people: the crowd model's own."""
        return crowd.predict(steps, dt, xy, yaw)

    def reset(self, obs: dict, info: dict, env: Any = None) -> None:
        super().reset(obs, info, env)
        mpc = self.nav.planner.mpc
        constant_velocity = mpc._predict_people

        def predict(people: Any) -> Any:
            crowd, st = env.crowd, env.state
            if people is None or people.shape[0] == 0 or crowd is None or not len(crowd.pos):
                return constant_velocity(people)
            pose = np.array([st.x, st.y, st.yaw])
            c, s = math.cos(pose[2]), math.sin(pose[2])
            rot = np.array([[c, s], [-s, c]])  # world -> body
            keep = crowd.started & (np.linalg.norm((crowd.pos - pose[:2]) @ rot.T, axis=1) < RANGE)
            if int(keep.sum()) != people.shape[0]:  # not the people handed over: no model
                return constant_velocity(people)
            cfg = mpc.cfg
            steps = cfg.horizon * cfg.substeps
            world = self.crowd_prediction(crowd, steps, cfg.dt, pose[:2], float(pose[2]))[:, keep]
            return mpc_prediction((world - pose[:2]) @ rot.T, cfg)

        mpc._predict_people = predict


class NoTurnBackPeopleMPC(ModelPeopleMPC):
    """`mpc_model_people` whose crowd prediction knows the routes but not the turn back at
    their ends (`diag_expert_ladder.predict_no_turnback`)."""

    name = "mpc_model_people_no_turnback"

    def crowd_prediction(self, crowd: Any, steps: int, dt: float, xy: np.ndarray, yaw: float) -> np.ndarray:
        return predict_no_turnback(crowd, steps, dt, xy, yaw)


class RouteBlindPeopleMPC(ModelPeopleMPC):
    """`mpc_model_people` whose crowd prediction does not know the routes
    (`diag_expert_ladder.predict_route_blind`): walls and the social forces only."""

    name = "mpc_model_people_route_blind"

    def crowd_prediction(self, crowd: Any, steps: int, dt: float, xy: np.ndarray, yaw: float) -> np.ndarray:
        return predict_route_blind(crowd, steps, dt, xy, yaw)


class _PredictedPeopleMPC(TruePeopleMPC):
    """`mpc_true_people` whose MPC predicts the people it is handed by `world_prediction` in
    place of constant velocity (every other rule still reads them at constant velocity)."""

    def world_prediction(self, pos: np.ndarray, vel: np.ndarray, steps: int, dt: float) -> np.ndarray:
        """(steps, P, 2) world positions of the people at `pos`, `vel` (P, 2): here constant
        velocity, the MPC's own prediction; each diagnostic below replaces it."""
        return pos[None] + vel[None] * (np.arange(1, steps + 1) * dt)[:, None, None]

    def reset(self, obs: dict, info: dict, env: Any = None) -> None:
        super().reset(obs, info, env)
        mpc = self.nav.planner.mpc
        self.env = env

        def predict(people: Any) -> Any:
            if people is None or people.shape[0] == 0:
                return None
            st = self.env.state
            c, s = math.cos(st.yaw), math.sin(st.yaw)
            rot = np.array([[c, s], [-s, c]])  # world -> body
            body = people.numpy().astype(float)
            pos = body[:, :2] @ rot + np.array([st.x, st.y])
            vel = body[:, 2:] @ rot
            cfg = mpc.cfg
            steps = cfg.horizon * cfg.substeps
            world = self.world_prediction(pos, vel, steps, cfg.dt)
            return mpc_prediction((world - np.array([st.x, st.y])) @ rot.T, cfg)

        mpc._predict_people = predict


class RouteFollowPeopleMPC(_PredictedPeopleMPC):
    """`mpc_true_people` whose MPC predicts each person walking along the robot's true
    shortest route (either way, within 0.7 m) to follow it (`diag_prediction.
    route_follow_prediction`): the suite's "oncoming" people walk that route. An upper bound
    for a lane-following predictor: true people, the true route (the robot's own is its route
    memory's)."""

    name = "mpc_true_people_route_follow"

    def reset(self, obs: dict, info: dict, env: Any = None) -> None:
        super().reset(obs, info, env)
        self.path = _shortest(env.layout, None)

    def world_prediction(self, pos: np.ndarray, vel: np.ndarray, steps: int, dt: float) -> np.ndarray:
        if self.path is None:
            return super().world_prediction(pos, vel, steps, dt)
        return route_follow_prediction(self.path, pos, vel, steps, dt)


class HistoryPeopleMPC(_PredictedPeopleMPC):
    """`mpc_true_people` whose MPC predicts the people by what walkers did next where they
    walked before in this episode (`diag_prediction.history_prediction`), read from every
    person's true track since the start (360 degrees, no occlusion): an upper bound for a
    predictor that learns the episode's walks from a camera's tracks."""

    name = "mpc_true_people_history"

    def reset(self, obs: dict, info: dict, env: Any = None) -> None:
        super().reset(obs, info, env)
        self.past: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []

    def seen(self, crowd: Any) -> np.ndarray:
        """(Q,) which people the history records this tick: everyone walking."""
        return crowd.started & ~crowd.done

    def act(self, obs: dict, info: dict) -> np.ndarray:
        crowd = self.env.crowd
        if crowd is not None and len(crowd.pos):
            self.past.append((crowd.pos.copy(), crowd.vel.copy(), self.seen(crowd)))
        return super().act(obs, info)

    def world_prediction(self, pos: np.ndarray, vel: np.ndarray, steps: int, dt: float) -> np.ndarray:
        t = np.arange(1, steps + 1) * dt
        if not self.past or abs(dt - DT) > 1e-9:  # the history is one moment per env step
            return super().world_prediction(pos, vel, steps, dt)
        p, v, a = (np.stack(x) for x in zip(*self.past, strict=True))
        # the earlier walks must be known as far ahead as the people term reads (its weights
        # are zero beyond `people_horizon`); constant velocity carries on past that
        n = min(steps, round(self.nav.planner.mpc.cfg.people_horizon / dt))
        out = pos[None] + vel[None] * t[:, None, None]
        out[:n] = history_prediction(p, v, a, pos, vel, n, dt)[0]
        out[n:] += out[n - 1] - (pos + vel * t[n - 1])
        return out


class CameraHistoryPeopleMPC(HistoryPeopleMPC):
    """`mpc_true_people_camera` whose MPC predicts the people by `history_prediction` read
    only from what the camera showed (each person's true track while within its 90 degrees
    and 8 m, `diag_expert_ladder.in_view`): an upper bound for learning the episode's walks
    from a forward camera's tracks, without their noise."""

    name = "mpc_true_people_camera_history"

    def reset(self, obs: dict, info: dict, env: Any = None) -> None:
        super().reset(obs, info, env)
        self.nav.tracker.state_body = camera_people(env)

    def seen(self, crowd: Any) -> np.ndarray:
        st = self.env.state
        return super().seen(crowd) & in_view(crowd.pos, (st.x, st.y, st.yaw))


METHODS = {
    cls.name: cls
    for cls in (
        TruePeopleMPC,
        CameraTruePeopleMPC,
        ModelPeopleMPC,
        NoTurnBackPeopleMPC,
        RouteBlindPeopleMPC,
        RouteFollowPeopleMPC,
        HistoryPeopleMPC,
        CameraHistoryPeopleMPC,
    )
}
"""Every diagnostic method of this script, by name."""


if __name__ == "__main__":
    ev.METHODS.update(METHODS)
    ev.RECAST_METHODS = (*ev.RECAST_METHODS, *METHODS)
    ev.main(ev.cli(description=__doc__))
