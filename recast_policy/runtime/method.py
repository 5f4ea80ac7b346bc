"""RECAST's navigators behind the benchmark's method interface (`envs.methods.Method`).

`scripts/eval.py` registers these by name (the environments know nothing of the policy):
`mpc` is the training-free navigator with the oracle judge on the simulated clock and the
simulator grounding backends, the embedded default. A method reads the observation and
`info` only through `recast_policy.perception.frame_from_env` (the whitelist).
"""

from __future__ import annotations

import dataclasses
import logging
from typing import Any

import numpy as np

from recast_policy.grounding import make_detector, make_segmenter
from recast_policy.judge.oracle import OracleConfig, OracleJudge, OracleNoise
from recast_policy.perception import frame_from_env
from recast_policy.runtime.navigator import NavigatorConfig, RecastMPCNavigator
from recast_policy.runtime.scheduler import JudgeScheduler

__all__ = ["RecastMPCMethod", "scaled_noise"]

log = logging.getLogger(__name__)


def scaled_noise(scale: float) -> OracleNoise:
    """The oracle's documented default noise levels multiplied by `scale` (0: a perfect
    oracle; rates are capped at 1)."""
    if not scale >= 0:
        raise ValueError(f"judge noise scale must be >= 0, got {scale}")
    base = OracleNoise()
    return OracleNoise(
        drop_rate=min(1.0, base.drop_rate * scale),
        hallucination_rate=min(1.0, base.hallucination_rate * scale),
        score_sigma=base.score_sigma * scale,
        heading_sigma=base.heading_sigma * scale,
        wrong_gap_rate=min(1.0, base.wrong_gap_rate * scale),
        failure_rate=min(1.0, base.failure_rate * scale),
    )


class RecastMPCMethod:
    """RECAST (MPC) with the oracle judge: noise at `judge_noise` x the documented defaults,
    latency drawn per query from `lag` = (min, max) Δ, deterministically from the episode seed."""

    name = "mpc"
    privileged = False

    def __init__(
        self,
        judge_noise: float = 1.0,
        lag: tuple[int, int] = (2, 6),
        config: NavigatorConfig | None = None,
        route: bool = True,
    ) -> None:
        lo, hi = (int(v) for v in lag)
        if not 1 <= lo <= hi:
            raise ValueError(f"lag must be (min, max) with 1 <= min <= max, got {lag}")
        self.noise = scaled_noise(float(judge_noise))
        self.lag = (lo, hi)
        self.config = config or NavigatorConfig()
        if not route:  # ablation: the memoryless planner
            self.config = dataclasses.replace(self.config, route=None)
        self.nav: RecastMPCNavigator | None = None

    def reset(self, obs: dict, info: dict, env: Any = None) -> None:
        seed = int(info.get("episode_seed", 0)) if info else 0
        judge = OracleJudge(OracleConfig(noise=self.noise, latency_delta=self.lag), seed=seed)
        sched = JudgeScheduler.simulated(judge, seed, latency_delta=self.lag)
        self.nav = RecastMPCNavigator(sched, make_segmenter("sim"), make_detector("sim"), self.config)
        self.nav.reset(seed)

    def act(self, obs: dict, info: dict) -> np.ndarray:
        if self.nav is None:
            raise RuntimeError("call reset() before act()")
        return self.nav.act(frame_from_env(obs, info))
