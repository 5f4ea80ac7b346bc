"""Heading preference cost map M^H (Section III-A)."""

from __future__ import annotations

import torch

from recast_policy.acmap._checks import check_finite, check_shape
from recast_policy.acmap.smoothing import gaussian_blur

__all__ = ["heading_map"]


def heading_map(
    zone_scores: torch.Tensor,
    height: int,
    width: int,
    *,
    max_score: float = 10.0,
    sigma: float = 0.0,
) -> torch.Tensor:
    """Zone scores (B, Z) on 0..max_score -> M^H (B, H, W) in [0, 1].

    Scores are divided by `max_score`; zone i's centre sits at column (i + 0.5) / Z of the
    width; between centres the field is linearly interpolated, beyond the outer centres it is
    constant (DESIGN.md "M^H"). Every row is the same horizontal preference field.
    """
    check_shape(zone_scores, "zone_scores", 2)
    check_finite(zone_scores, "zone_scores")
    b, z = zone_scores.shape
    if z < 1:
        raise ValueError("zone_scores needs at least one zone")
    if bool(((zone_scores < 0) | (zone_scores > max_score)).any()):
        raise ValueError(f"zone_scores must lie in [0, {max_score}]")
    s = zone_scores.to(torch.float32) / max_score
    # Column centres in zone units: zone centre i sits at position i.
    pos = (torch.arange(width, dtype=torch.float32) + 0.5) / width * z - 0.5
    pos = pos.clamp(0.0, z - 1.0)
    lo = pos.floor().long().clamp(max=z - 1)
    hi = (lo + 1).clamp(max=z - 1)
    frac = pos - lo.to(torch.float32)
    row = s[:, lo] * (1 - frac) + s[:, hi] * frac  # (B, W)
    out = row[:, None, :].expand(b, height, width).contiguous()
    return gaussian_blur(out, sigma).clamp_(0.0, 1.0)
