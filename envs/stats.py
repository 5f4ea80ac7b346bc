"""Uncertainty of the benchmark's rates: Wilson intervals and the exact paired McNemar test.

`dynanav85` has 85 episodes, so one episode is 1.2 SR points, and a change to a navigator
flips many episodes both ways (measured: RECAST-MPC's session-9 keep-away change won 3 and
lost 1 success on the held-out offset; memory variants flip about 20 records of 85). A rate
alone cannot tell a real gain from such churn; these two functions can:

* `wilson_interval(k, n)`: the score interval of a binomial proportion (Wilson 1927), which
  stays inside [0, 1] and keeps its coverage at small n and near 0 or 1, unlike the normal
  approximation;
* `mcnemar_exact(b, c)`: two runs on the *same* episodes are paired; only the discordant
  episodes (b: won by A only, c: won by B only) carry evidence, and under "no difference"
  each is A's with probability 1/2. The two-sided exact p-value is
  min(1, 2 P[Binomial(b + c, 1/2) <= min(b, c)]).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

__all__ = ["PairedCount", "mcnemar_exact", "paired_count", "wilson_interval"]


def wilson_interval(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """(lo, hi), fractions in [0, 1]: the Wilson score interval of k successes in n trials
    (z = 1.96: 95 %). n = 0 gives (0, 1): no information."""
    if n < 0 or k < 0 or k > n:
        raise ValueError(f"wilson_interval: need 0 <= k <= n, got k={k}, n={n}")
    if not (math.isfinite(z) and z > 0):
        raise ValueError(f"wilson_interval: z must be a finite number > 0, got {z}")
    if n == 0:
        return 0.0, 1.0
    p = k / n
    z2 = z * z
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = z * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / (1 + z2 / n)
    # Exact at the ends: k = 0 gives lo = 0 and k = n gives hi = 1 (rounding aside).
    lo = 0.0 if k == 0 else max(0.0, centre - half)
    hi = 1.0 if k == n else min(1.0, centre + half)
    return lo, hi


def mcnemar_exact(b: int, c: int) -> float:
    """Two-sided exact McNemar p-value of b episodes only A got and c only B got."""
    if b < 0 or c < 0:
        raise ValueError(f"mcnemar_exact: counts must be >= 0, got b={b}, c={c}")
    n = b + c
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, i) for i in range(min(b, c) + 1)) / 2.0**n
    return min(1.0, 2.0 * tail)


@dataclass(frozen=True)
class PairedCount:
    """How two runs' boolean outcomes on the same episodes agree."""

    both: int
    neither: int
    a_only: int
    b_only: int

    @property
    def n(self) -> int:
        return self.both + self.neither + self.a_only + self.b_only

    @property
    def p_value(self) -> float:
        """Exact McNemar p-value of the difference (`mcnemar_exact`)."""
        return mcnemar_exact(self.a_only, self.b_only)


def paired_count(a: Sequence[bool], b: Sequence[bool]) -> PairedCount:
    """Agreement of two equally long outcome sequences, episode by episode."""
    if len(a) != len(b):
        raise ValueError(f"paired_count: the runs must cover the same episodes, got {len(a)} and {len(b)}")
    pairs = [(bool(x), bool(y)) for x, y in zip(a, b, strict=True)]
    return PairedCount(
        both=sum(x and y for x, y in pairs),
        neither=sum(not x and not y for x, y in pairs),
        a_only=sum(x and not y for x, y in pairs),
        b_only=sum(y and not x for x, y in pairs),
    )
