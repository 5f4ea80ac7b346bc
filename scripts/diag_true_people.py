"""Diagnostic: RECAST-MPC with simulator-truth people in place of its person tracker.

    python scripts/diag_true_people.py --method=mpc_true_people --suite=dynanav85 --workers=2 \\
        --out=outputs/eval/mpc_true_people [every other scripts/eval.py flag]

**Not a method, and it breaks the data-flow rule on purpose**: the planner is handed every
started pedestrian's true position and velocity (360 degrees, no occlusion, no lag, within
`RANGE` metres) where it would read the tracker's constant-velocity tracks of the people the
camera detected. Everything else (judge, maps, route, MPC) is RECAST-MPC at its defaults. It
measures how much of the collision rate comes from perceiving people (a 90-degree camera, a
ground point per detection) rather than from what the planner does with them.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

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


if __name__ == "__main__":
    ev.METHODS["mpc_true_people"] = TruePeopleMPC
    ev.RECAST_METHODS = (*ev.RECAST_METHODS, "mpc_true_people")
    ev.main(ev.cli(description=__doc__))
