"""Small helpers shared by the library's benchmarks and scripts."""

from recast_policy.utils.timing import median_ms, time_ms

__all__ = ["median_ms", "time_ms"]
