"""Small helpers shared by the library's benchmarks and scripts."""

from recast_policy.utils.machine import machine_info
from recast_policy.utils.timing import median_ms, time_ms

__all__ = ["machine_info", "median_ms", "time_ms"]
