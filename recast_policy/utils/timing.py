"""Wall-clock timing of a callable, for the benchmark scripts (milliseconds)."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable

__all__ = ["median_ms", "time_ms"]


def time_ms(fn: Callable[[], object], repeats: int, warmup: int = 3) -> list[float]:
    """Call `fn` `warmup` times untimed, then `repeats` times; each call's duration in ms."""
    if repeats < 1 or warmup < 0:
        raise ValueError(f"repeats must be >= 1 and warmup >= 0, got {repeats}, {warmup}")
    for _ in range(warmup):
        fn()
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append((time.perf_counter() - t0) * 1e3)
    return out


def median_ms(fn: Callable[[], object], repeats: int, warmup: int = 3) -> float:
    """Median duration of `fn` in ms over `repeats` timed calls after `warmup` untimed ones."""
    return statistics.median(time_ms(fn, repeats, warmup))
