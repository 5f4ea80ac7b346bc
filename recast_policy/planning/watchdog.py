"""Watchdog: stop the robot when its camera frames or its odometry go stale.

Stateless: every control tick the runtime passes the current time and the stamps of the
newest frame and odometry (seconds on one clock; in simulation env steps times 0.1 s). A
missing stamp (None), a non-finite one, or one in the future (clock fault) also stops the
robot: the safe answer to a broken input is to stand still.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

from recast_policy.planning.config import MPCConfig
from recast_policy.planning.planner import PlanStatus

__all__ = ["Watchdog", "WatchdogResult"]

logger = logging.getLogger(__name__)

_CLOCK_SLACK = 1e-6  # rounding of stamps (env steps * 0.1 s), not a clock fault or a stale input


@dataclass(frozen=True)
class WatchdogResult:
    """`ok` False means STOP with `status` (STOP_STALE_FRAME or STOP_STALE_ODOMETRY)."""

    ok: bool
    status: PlanStatus
    frame_age: float
    odom_age: float
    message: str = ""


class Watchdog:
    """Checks input freshness.

    Args:
        max_frame_age: newest camera frame older than this (s) -> STOP_STALE_FRAME.
        max_odom_age: newest odometry older than this (s) -> STOP_STALE_ODOMETRY.
    """

    def __init__(self, max_frame_age: float = 0.5, max_odom_age: float = 0.3) -> None:
        if not (max_frame_age > 0 and max_odom_age > 0):
            raise ValueError(f"watchdog limits must be > 0, got {max_frame_age}, {max_odom_age}")
        self.max_frame_age = float(max_frame_age)
        self.max_odom_age = float(max_odom_age)

    @classmethod
    def from_config(cls, cfg: MPCConfig) -> Watchdog:
        return cls(cfg.max_frame_age, cfg.max_odom_age)

    def check(self, now: float, frame_time: float | None, odom_time: float | None) -> WatchdogResult:
        """Freshness of the newest frame and odometry at time `now` (all in seconds)."""
        if not math.isfinite(now):
            raise ValueError(f"now must be finite, got {now}")

        def age(stamp: float | None) -> float:
            if stamp is None or not math.isfinite(stamp):
                return math.inf
            a = now - stamp
            return math.inf if a < -_CLOCK_SLACK else max(a, 0.0)

        fa, oa = age(frame_time), age(odom_time)
        if oa > self.max_odom_age + _CLOCK_SLACK:
            msg = f"odometry age {oa:.3f} s > {self.max_odom_age} s (or missing / from the future)"
            logger.warning("watchdog: %s", msg)
            return WatchdogResult(False, PlanStatus.STOP_STALE_ODOMETRY, fa, oa, msg)
        if fa > self.max_frame_age + _CLOCK_SLACK:
            msg = f"frame age {fa:.3f} s > {self.max_frame_age} s (or missing / from the future)"
            logger.warning("watchdog: %s", msg)
            return WatchdogResult(False, PlanStatus.STOP_STALE_FRAME, fa, oa, msg)
        return WatchdogResult(True, PlanStatus.GO, fa, oa)
