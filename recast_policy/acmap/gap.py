"""Passable gap cost map M^P: Gaussian corridors that boost narrow passages (Section III-A).

M^P is 1 everywhere except inside the corridor of a passable pair, where it follows
1 + (gamma - 1) exp(-u^2 / 2 sigma^2) with sigma = gap width / 4 and u the offset from the
gap centre across the gap (DESIGN.md "M^P profile"). The corridor is cut at the two inner
edges (|u| <= width / 2), so the boost never spills onto the objects themselves.
"""

from __future__ import annotations

import torch

from recast_policy.acmap.bev import bev_cell_centres
from recast_policy.acmap.camera import body_to_camera
from recast_policy.acmap.config import BEVConfig, CameraConfig
from recast_policy.acmap.objects import GapPairs, ObjectSet

__all__ = ["gap_map_bev", "gap_map_image", "object_half_widths"]


def _profile(u: torch.Tensor, width: torch.Tensor, gamma: float) -> torch.Tensor:
    sigma = (width / 4.0).clamp_min(1e-6)
    boost = 1.0 + (gamma - 1.0) * torch.exp(-0.5 * (u / sigma) ** 2)
    return torch.where(u.abs() <= width / 2.0, boost, torch.ones_like(boost))


def gap_map_image(
    objects: ObjectSet, gaps: GapPairs, height: int, width: int, *, gamma: float
) -> torch.Tensor:
    """Image-space M^P (B, H, W) in [1, gamma].

    For a pair, the corridor spans the columns between the right edge of the left box and the
    left edge of the right box, from the bottom of the image up to the gap's ground row (the
    mean of the two box bottoms). Boxes that overlap horizontally leave no gap (M^P stays 1).
    """
    gaps.validate(objects)
    b = objects.batch
    out = torch.ones(b, height, width)
    if gaps.pairs.shape[1] == 0:
        return out
    u = torch.arange(width, dtype=torch.float32) + 0.5
    v = torch.arange(height, dtype=torch.float32) + 0.5
    boxes = objects.boxes.to(torch.float32)
    for bi, k in gaps.mask.nonzero().tolist():
        ba, bb = boxes[bi, gaps.pairs[bi, k, 0]], boxes[bi, gaps.pairs[bi, k, 1]]
        left, right = (ba, bb) if ba[0] + ba[2] <= bb[0] + bb[2] else (bb, ba)
        inner_l, inner_r = left[2], right[0]
        w = inner_r - inner_l
        if not w > 0:
            continue
        centre = 0.5 * (inner_l + inner_r)
        row = _profile(u - centre, w, gamma)  # (W,)
        ground_row = 0.5 * (ba[3] + bb[3])
        col = (v >= ground_row)[:, None]
        out[bi] = torch.maximum(out[bi], torch.where(col, row[None, :], torch.ones(1)))
    return out


def object_half_widths(objects: ObjectSet, cam: CameraConfig) -> torch.Tensor:
    """(B, O) metric half-width of each object: half its box width in pixels at the depth along
    the optical axis of its ground point (pinhole: width = w_px z / f_x).

    Until session 56 it took the ground point's horizontal range from the camera instead of
    its optical-axis depth: too wide by up to 1.4 times toward the image's edges (and a little
    straight ahead, the camera's pitch ignored), which narrowed or closed side gaps' corridors.
    """
    g = objects.ground_xy.to(torch.float32)
    z = body_to_camera(torch.cat([g, torch.zeros_like(g[..., :1])], dim=-1), cam)[..., 2]
    wpx = (objects.boxes[..., 2] - objects.boxes[..., 0]).clamp_min(0).to(torch.float32)
    return 0.5 * wpx * z.clamp_min(0.1) / cam.fx


def gap_map_bev(
    objects: ObjectSet,
    gaps: GapPairs,
    half_widths: torch.Tensor,
    bev: BEVConfig,
    *,
    gamma: float,
    corridor_length: float = 2.0,
) -> torch.Tensor:
    """Metric M^P on the BEV grid (B, nx, ny) in [1, gamma].

    The corridor of a pair is a segment through the gap between the two footprints: across
    the gap it spans the free width |p_b - p_a| - w_a - w_b (half-widths `half_widths`, (B, O)),
    along the passing direction it extends `corridor_length` metres centred on the gap.
    """
    gaps.validate(objects)
    b = objects.batch
    out = torch.ones(b, bev.nx, bev.ny)
    if gaps.pairs.shape[1] == 0:
        return out
    cells = bev_cell_centres(bev)
    g = objects.ground_xy.to(torch.float32)
    for bi, k in gaps.mask.nonzero().tolist():
        ia, ib = int(gaps.pairs[bi, k, 0]), int(gaps.pairs[bi, k, 1])
        pa, pb = g[bi, ia], g[bi, ib]
        span = torch.linalg.norm(pb - pa)
        w = span - half_widths[bi, ia] - half_widths[bi, ib]
        if not (span > 1e-6 and w > 0):
            continue
        e = (pb - pa) / span  # across the gap
        n = torch.stack([-e[1], e[0]])  # along the passing direction
        mid = pa + e * (half_widths[bi, ia] + w / 2.0)
        rel = cells - mid
        u = rel @ e
        along = rel @ n
        boost = _profile(u, w, gamma)
        boost = torch.where(along.abs() <= corridor_length / 2.0, boost, torch.ones_like(boost))
        out[bi] = torch.maximum(out[bi], boost)
    return out
