"""Building a frame's AC map from grounding outputs: the pivot and the current paths.

The pivot frame carries all four judgments (M^T, M^C, M^H, M^P); a current frame is rebuilt
from M^T and M^C alone with the pivot's labels and scores, no judge call (Section III-A,
"Composition").
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from recast_policy.acmap.bev import rasterize_ground
from recast_policy.acmap.collision import collision_map_bev, collision_map_image
from recast_policy.acmap.compose import compose_input, score_map
from recast_policy.acmap.config import ACMapConfig
from recast_policy.acmap.gap import gap_map_bev, gap_map_image, object_half_widths
from recast_policy.acmap.heading import heading_map
from recast_policy.acmap.objects import GapPairs, ObjectSet
from recast_policy.acmap.smoothing import gaussian_blur
from recast_policy.acmap.terrain import terrain_map

__all__ = ["FrameMaps", "build_frame_maps"]


@dataclass(frozen=True)
class FrameMaps:
    """Image-space components, the composite and the BEV scoring map of one frame.

    Image maps are (B, H, W); `score` is (B, nx, ny) and `coverage` (nx, ny).
    `heading` and `gap` are None on a current frame.
    """

    terrain: torch.Tensor
    collision: torch.Tensor
    heading: torch.Tensor | None
    gap: torch.Tensor | None
    m_in: torch.Tensor
    score: torch.Tensor
    coverage: torch.Tensor


def build_frame_maps(
    probs: torch.Tensor,
    label_scores: torch.Tensor,
    objects: ObjectSet,
    cfg: ACMapConfig,
    *,
    label_mask: torch.Tensor | None = None,
    zone_scores: torch.Tensor | None = None,
    gaps: GapPairs | None = None,
) -> FrameMaps:
    """Grounding outputs -> components -> M_in (Eq. 2) and M_score (Eq. 5).

    Args:
        probs: (B, C, H, W) segmentation probabilities of the pivot's surface labels.
        label_scores: (B, C) traversability of those labels.
        objects: detected objects with their verdicts (M^C, and M^P's footprints).
        cfg: map configuration.
        label_mask: (B, C) valid labels.
        zone_scores: (B, Z) heading scores on 0..10 (pivot frame only).
        gaps: passable pairs (pivot frame only).
    """
    cam = cfg.camera
    if probs.shape[-2:] != (cam.height, cam.width):
        raise ValueError(
            f"probs must be {cam.height}x{cam.width} (the camera's size), got {tuple(probs.shape[-2:])}"
        )
    if objects.batch != probs.shape[0]:
        raise ValueError(f"objects batch {objects.batch} != probs batch {probs.shape[0]}")
    kw = dict(radius=cfg.radius, half_width=cfg.robot_half_width, skirt_sigma=cfg.collision_skirt_sigma)
    mt = terrain_map(
        probs,
        label_scores,
        label_mask,
        sigma=cfg.sigma_terrain_px,
        unlabelled_score=cfg.unlabelled_terrain_score,
        min_prob=cfg.terrain_min_prob,
    )
    mc = gaussian_blur(collision_map_image(objects, cam, **kw), cfg.sigma_collision_px)
    mh = mp = bev_gap = None
    th = mt
    if zone_scores is not None:
        mh = heading_map(
            zone_scores, cam.height, cam.width, max_score=cfg.heading_max_score, sigma=cfg.sigma_heading_px
        )
        th = mt * mh
    if gaps is not None:
        mp = gaussian_blur(
            gap_map_image(objects, gaps, cam.height, cam.width, gamma=cfg.gamma), cfg.sigma_gap_px
        )
        bev_gap = gap_map_bev(objects, gaps, object_half_widths(objects, cam), cfg.bev, gamma=cfg.gamma)
    m_in = compose_input(mt, mc, mh, mp, gamma=cfg.gamma)
    bev_th, coverage = rasterize_ground(th, cam, cfg.bev)
    bev_c = collision_map_bev(objects, cfg.bev, **kw)
    score = score_map(bev_th, bev_c, bev_gap)
    return FrameMaps(mt, mc, mh, mp, m_in, score, coverage)
