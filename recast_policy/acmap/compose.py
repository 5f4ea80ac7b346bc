"""Composition of the components: M_in (Eq. 2) and the BEV scoring map M_score (Eq. 5)."""

from __future__ import annotations

import torch

from recast_policy.acmap._checks import check_finite

__all__ = ["compose_input", "score_map"]


def _check_maps(**maps: torch.Tensor | None) -> None:
    """Same shape, finite: a NaN in a component must never become a silent NaN score."""
    ref = None
    for name, m in maps.items():
        if m is None:
            continue
        check_finite(m, name)
        if ref is None:
            ref = (name, m.shape)
        elif m.shape != ref[1]:
            raise ValueError(f"{name} has shape {tuple(m.shape)} but {ref[0]} has {tuple(ref[1])}")


def compose_input(
    terrain: torch.Tensor,
    collision: torch.Tensor,
    heading: torch.Tensor | None = None,
    gap: torch.Tensor | None = None,
    *,
    gamma: float = 1.3,
) -> torch.Tensor:
    """M_in = [gamma^-1 M^T (1 - M^C) M^H M^P]_0^1  (Eq. 2).

    All maps are (B, H, W). A current frame has no M^H or M^P (they are pivot-only): pass
    None and they count as ones, so M_in,cur = gamma^-1 M^T (1 - M^C) on the same scale.
    """
    if gamma < 1.0:
        raise ValueError(f"gamma must be >= 1, got {gamma}")
    _check_maps(terrain=terrain, collision=collision, heading=heading, gap=gap)
    out = terrain * (1.0 - collision)
    if heading is not None:
        out = out * heading
    if gap is not None:
        out = out * gap
    return (out / gamma).clamp(0.0, 1.0)


def score_map(
    bev_terrain_heading: torch.Tensor,
    bev_collision: torch.Tensor,
    bev_gap: torch.Tensor | None = None,
) -> torch.Tensor:
    """M_score = BEV(M^T M^H M^P) (1 - BEV(M^C))  (Eq. 5), on the BEV grid (B, nx, ny).

    `bev_terrain_heading` is BEV(M^T M^H) rasterised by ground-plane projection (M^T alone on
    a current frame); M^C is drawn in BEV from metric ground points after rasterisation so its
    holes stay metric. M^P enters as the metric BEV corridor of DESIGN.md ("M^P profile"),
    drawn from the gap's ground points (`gap.gap_map_bev`) instead of projecting the image
    corridor: a named departure from Eq. 5's letter. The two are not equal: the image
    column runs from the image's bottom edge to the gap's ground row, the BEV corridor is
    centred on the gap and metric in width. Rasterisation here samples bilinearly, so even
    BEV(M^T M^H) BEV(M^P) differs from BEV(M^T M^H M^P) by the interpolation of a product.
    Range: [0, gamma] on a pivot frame (no gamma^-1 in Eq. 5), [0, 1] on a current frame.
    """
    _check_maps(bev_terrain_heading=bev_terrain_heading, bev_collision=bev_collision, bev_gap=bev_gap)
    out = bev_terrain_heading * (1.0 - bev_collision)
    if bev_gap is not None:
        out = out * bev_gap
    return out
