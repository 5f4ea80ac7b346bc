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


class ModelPeopleMPC(TruePeopleMPC):
    """`mpc_true_people` whose MPC also predicts the people by the crowd model itself
    (`Crowd.predict`, the robot held still) in place of constant velocity: the foresight the
    privileged expert has (`diag_expert_ladder.py --method=expert_model_horizon`). Every other
    rule still reads the people at constant velocity."""

    name = "mpc_model_people"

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
            world = crowd.predict(steps, cfg.dt, pose[:2], float(pose[2]))[:, keep]  # (T, P, 2)
            body = (world - pose[:2]) @ rot.T
            t = (torch.arange(steps, dtype=torch.float32) + 1.0) * cfg.dt
            wt = torch.exp(-t / cfg.people_decay) * (t <= cfg.people_horizon)
            px = torch.as_tensor(body[..., 0], dtype=torch.float32).contiguous()
            py = torch.as_tensor(body[..., 1], dtype=torch.float32).contiguous()
            return px, py, wt

        mpc._predict_people = predict


if __name__ == "__main__":
    ev.METHODS["mpc_true_people"] = TruePeopleMPC
    ev.METHODS["mpc_model_people"] = ModelPeopleMPC
    ev.RECAST_METHODS = (*ev.RECAST_METHODS, "mpc_true_people", "mpc_model_people")
    ev.main(ev.cli(description=__doc__))
