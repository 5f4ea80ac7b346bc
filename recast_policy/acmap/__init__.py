"""The Actionable Cost map core: components (Eq. 1, M^C, M^H, M^P), composition (Eq. 2),
camera model, BEV rasterisation and the scoring map (Eq. 5). Pure, batched torch functions."""

from recast_policy.acmap.bev import (
    bev_cell_centres,
    bev_lookup,
    ground_coverage,
    rasterize_depth,
    rasterize_ground,
)
from recast_policy.acmap.camera import lift_depth, pixel_centres, pixel_to_ground, project_points
from recast_policy.acmap.collision import collision_map_bev, collision_map_image
from recast_policy.acmap.compose import compose_input, score_map
from recast_policy.acmap.config import ACMapConfig, BEVConfig, CameraConfig, SelectionConfig
from recast_policy.acmap.gap import gap_map_bev, gap_map_image, object_half_widths
from recast_policy.acmap.heading import heading_map
from recast_policy.acmap.maps import FrameMaps, build_frame_maps
from recast_policy.acmap.objects import GapPairs, ObjectSet
from recast_policy.acmap.smoothing import gaussian_blur
from recast_policy.acmap.terrain import terrain_map

__all__ = [
    "ACMapConfig",
    "BEVConfig",
    "CameraConfig",
    "FrameMaps",
    "GapPairs",
    "ObjectSet",
    "SelectionConfig",
    "bev_cell_centres",
    "bev_lookup",
    "build_frame_maps",
    "collision_map_bev",
    "collision_map_image",
    "compose_input",
    "gap_map_bev",
    "gap_map_image",
    "gaussian_blur",
    "ground_coverage",
    "heading_map",
    "lift_depth",
    "object_half_widths",
    "pixel_centres",
    "pixel_to_ground",
    "project_points",
    "rasterize_depth",
    "rasterize_ground",
    "score_map",
    "terrain_map",
]
