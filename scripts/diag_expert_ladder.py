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

Measured on dynanav85 offset 0 (session 38, `docs/results/dynanav85_epyc/expert_cv_*.md`),
SR / CR / compliance: `expert_cv` 94.1 / 37.6 / 98.4, `_unknown` 95.3 / 32.9 / 100,
`_unknown_fwd` 97.6 / 30.6 / 93.8, `_camera` 96.5 / 38.8 / 93.8 (offset 3: 97.6 / 37.6 /
87.5, against `expert_cv`'s 92.9 / 31.8 / 95.3). RECAST-MPC on offset 0: 82.4 / 74.1 / 92.2;
on the 69 episodes both it and `_camera` completed (`scripts/compare_runs.py`), CR 69.6
against 34.8, median time 26.2 s against 17.2 s on paths of 13.8 and 13.7 m. The hospital's
CR stays at 68-72 on the three rungs (84 for `expert_cv`).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import eval as ev

from envs.methods import METHODS
from envs.methods.expert import ExpertMethod, ExpertParams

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
            visible = in_view(crowd.pos, (s.x, s.y, s.yaw)) & crowd.started
            for i in np.flatnonzero(visible):
                self._seen[int(i)] = (self._clock, crowd.pos[i].copy(), crowd.vel[i].copy())
            for i, (t0, p0, v0) in list(self._seen.items()):
                age = self._clock - t0
                if age > MEMORY + 1e-9:
                    del self._seen[i]
                    continue
                started[i], pos[i], vel[i] = True, p0 + v0 * age, v0
        return PeopleView(crowd, started, pos, vel)


def in_view(points: np.ndarray, pose: tuple[float, float, float]) -> np.ndarray:
    """(P,) whether world points (P, 2) lie within `HALF_FOV` of the heading of `pose` (x, y,
    yaw) and `RANGE` metres of it."""
    rel = np.asarray(points, float).reshape(-1, 2) - np.array(pose[:2], float)
    dist = np.linalg.norm(rel, axis=1)
    bearing = np.abs(np.angle(np.exp(1j * (np.arctan2(rel[:, 1], rel[:, 0]) - pose[2]))))
    return (dist < RANGE) & (bearing <= HALF_FOV)


RUNGS = {
    "expert_cv_unknown": UnknownIntent,
    "expert_cv_unknown_fwd": lambda: UnknownIntent(forward_only=True, name="expert_cv_unknown_fwd"),
    "expert_cv_camera": CameraPeople,
}


def main(argv: list[str] | None = None) -> dict:
    for name, cls in RUNGS.items():
        METHODS.setdefault(name, cls)
    return ev.main(ev.cli(argv, description=__doc__))


if __name__ == "__main__":
    main()
