"""Diagnostic: RECAST-MPC whose judge answers its first query of an episode after one Delta.

    python scripts/diag_first_answer.py --method=mpc_first_answer_fast --suite=dynanav85 \\
        --workers=2 --out=outputs/eval/mpc_first_answer_fast [every other scripts/eval.py flag]
    python scripts/diag_first_answer.py --method=mpc_true_map_model_people_first_answer_fast ...

**Not a method**: a real judge takes its 1-3 s on the first frame as on any other. Before the
first answer the robot holds still (DESIGN.md "Time and lag"; `STOP_UNVERIFIED`, 2.08 s per
episode at offset 0, `diag_plan_time_rules.md`). Here the first query's latency is
`FIRST_LATENCY` Delta (0.5 s, the least the scheduler allows: the lag N is at least 1); every
later query keeps the oracle's own draw. The run measures what that wait costs: an upper
bound on what driving before the first answer could gain.

Session 43 put the same wait (2 s) on the privileged expert's camera-map rung
(`diag_expert_ladder.py --method=expert_cv_camera_map_first_wait`): its CR rose by 5-12 points
at offsets 0-2, mostly through collisions that begin long after the wait. Session 43 read it
as the people who cross the robot's path being timed to meet a robot at 0.7 m/s from t = 0
(`envs.scenes.common._crosser`). Traced person by person in session 44
(`scripts/diag_collision_roles.py`, the records now naming each collision's person): over
offsets 0-2 the episodes the wait adds a collision to begin it with a crosser in 18 of 44, with
someone walking the route the other way in 14 and with a wanderer in 12, about as the camera-map
rung's own first collisions fall (46, 28 and 24 of 98). The crossers' timing is not the reason:
the wait moves every meeting, and the robot then spends longer near people of every kind.

Measured (session 43, `docs/results/dynanav85_epyc*/mpc_first_answer_fast.*`), SR / CR /
compliance against the defaults' `mpc.*`: offset 0 81.2 / 67.1 / 92.2 against 82.4 / 74.1 /
92.2 (CR 12 episodes better, 6 worse); offset 1 84.7 / 68.2 / 95.3 against 83.5 / 68.2 / 93.8
(8 and 8); offset 2 71.8 / 57.6 / 95.3 against 72.9 / 65.9 / 92.2 (17 and 10). Over the three,
CR 37 better and 24 worse (exact binomial p 0.12): the wait costs RECAST-MPC 0-8 CR points,
far from the gap to CR 25.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
import eval as ev  # registers mpc
from diag_true_map import TrueMapModelPeopleMPC

from envs.methods import METHODS
from recast_policy.judge.base import Judge
from recast_policy.runtime.method import RecastMPCMethod
from recast_policy.runtime.scheduler import SimulatedClock

FIRST_LATENCY = 1
"""Delta steps the first query of an episode takes."""


class FastFirstClock(SimulatedClock):
    """`SimulatedClock` whose query 0 takes `FIRST_LATENCY` Delta; the others their own draw."""

    def latency(self, judge: Judge, query_id: int) -> int:
        return FIRST_LATENCY if int(query_id) == 0 else super().latency(judge, query_id)


def install_fast_first(method: RecastMPCMethod) -> None:
    """Put `method`'s scheduler on a `FastFirstClock` with its own clock's seed and latencies."""
    sched = method.nav.scheduler
    old = sched.clock
    sched.clock = FastFirstClock(old.seed, old.latency_delta)


class FastFirstAnswerMPC(RecastMPCMethod):
    """RECAST-MPC at its defaults on a `FastFirstClock`."""

    name = "mpc_first_answer_fast"

    def reset(self, obs: dict, info: dict, env: Any = None) -> None:
        super().reset(obs, info, env)
        install_fast_first(self)


class TrueMapModelPeopleFastFirstMPC(TrueMapModelPeopleMPC):
    """`diag_true_map.py`'s `mpc_true_map_model_people` (privileged: the true static map, every
    person's true state predicted by the crowd model) on a `FastFirstClock`: with the judge's
    realistic lag (`--lag`), how much of what the lag costs it is the wait for the first answer
    (session 44)."""

    name = "mpc_true_map_model_people_first_answer_fast"

    def reset(self, obs: dict, info: dict, env: Any = None) -> None:
        super().reset(obs, info, env)
        install_fast_first(self)


def main(argv: list[str] | None = None) -> dict:
    names = (FastFirstAnswerMPC.name, TrueMapModelPeopleFastFirstMPC.name)
    METHODS.setdefault(FastFirstAnswerMPC.name, FastFirstAnswerMPC)
    METHODS.setdefault(TrueMapModelPeopleFastFirstMPC.name, TrueMapModelPeopleFastFirstMPC)
    ev.RECAST_METHODS = (
        *ev.RECAST_METHODS,
        *(n for n in names if n not in ev.RECAST_METHODS),
    )  # --set, --lag
    return ev.main(ev.cli(argv, description=__doc__))


if __name__ == "__main__":
    main()
