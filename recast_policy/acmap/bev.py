"""Rasterisation of image-space maps onto the metric BEV grid, coverage, and grid lookup.

Two routes onto the grid (DESIGN.md "BEV and coverage"):

* `rasterize_ground` samples an image-space map through the inverse ground-plane homography:
  every BEV cell looks up the pixel its ground point projects to. A cell behind an obstacle
  projects onto the obstacle's pixels, so it keeps the obstacle's cost (a conservative
  shadow) and stays covered. This is the BEV(.) of Eq. 5.
* `rasterize_depth` lifts pixels with metric depth and scatters them (keeping the lowest
  value per cell); an above-ground point also paints the ground behind it along its ray
  (the same conservative shadow). This is the route the MPC's world grid takes.

Grid layout (nx, ny): row i grows with x (forward), column j with y (left).
"""

from __future__ import annotations

import functools
import math

import torch
import torch.nn.functional as F

from recast_policy.acmap._checks import check_finite, check_shape
from recast_policy.acmap.camera import lift_depth, pixel_centres, pixel_rays, project_points
from recast_policy.acmap.config import BEVConfig, CameraConfig

__all__ = [
    "bev_cell_centres",
    "bev_lookup",
    "ground_coverage",
    "rasterize_depth",
    "rasterize_ground",
]


def bev_cell_centres(bev: BEVConfig, dtype: torch.dtype = torch.float32) -> torch.Tensor:
    """(nx, ny, 2) metric (x, y) centres of the BEV cells."""
    xs = bev.x_min + (torch.arange(bev.nx, dtype=torch.float64) + 0.5) * bev.resolution
    ys = bev.y_min + (torch.arange(bev.ny, dtype=torch.float64) + 0.5) * bev.resolution
    gx, gy = torch.meshgrid(xs, ys, indexing="ij")
    return torch.stack([gx, gy], dim=-1).to(dtype)


@functools.lru_cache(maxsize=8)
def _ground_grid(cam: CameraConfig, bev: BEVConfig) -> tuple[torch.Tensor, torch.Tensor]:
    cells = bev_cell_centres(bev, torch.float64)
    pts = torch.cat([cells, torch.zeros_like(cells[..., :1])], dim=-1)
    uv, z = project_points(pts, cam)
    inside = (
        (z > 1e-3)
        & (uv[..., 0] >= 0)
        & (uv[..., 0] < cam.width)
        & (uv[..., 1] >= 0)
        & (uv[..., 1] < cam.height)
    )
    rng = torch.linalg.norm(cells - torch.tensor([cam.mount_x, 0.0], dtype=torch.float64), dim=-1)
    coverage = inside & (rng <= bev.max_range)
    # grid_sample's normalised coordinates with align_corners=False: -1 and 1 are the outer
    # edges of the image, matching pixel-centre u = j + 0.5.
    grid = torch.stack([uv[..., 0] / cam.width * 2 - 1, uv[..., 1] / cam.height * 2 - 1], dim=-1)
    grid = torch.where(coverage[..., None], grid, torch.full_like(grid, -2.0))
    return grid.to(torch.float32), coverage


def ground_coverage(cam: CameraConfig, bev: BEVConfig) -> torch.Tensor:
    """(nx, ny) bool: cells whose ground point is inside the frustum and within max range."""
    return _ground_grid(cam, bev)[1].clone()


def rasterize_ground(
    maps: torch.Tensor, cam: CameraConfig, bev: BEVConfig
) -> tuple[torch.Tensor, torch.Tensor]:
    """BEV(.) of Eq. 5: image-space maps (B, H, W) -> (B, nx, ny) by ground-plane projection.

    Bilinear sampling at each covered cell's pixel; uncovered cells are 0. Returns
    `(grid (B, nx, ny), coverage (nx, ny))`.
    """
    check_shape(maps, "maps", 3, (cam.height, cam.width))
    check_finite(maps, "maps")
    grid, coverage = _ground_grid(cam, bev)
    out = F.grid_sample(
        maps[:, None].to(torch.float32),
        grid[None].expand(maps.shape[0], -1, -1, -1),
        mode="bilinear",
        padding_mode="border",
        align_corners=False,
    )[:, 0]
    return out * coverage.to(out.dtype), coverage


def rasterize_depth(
    values: torch.Tensor,
    depth: torch.Tensor,
    cam: CameraConfig,
    bev: BEVConfig,
    *,
    stride: int = 1,
    max_samples: int = 48,
    ground_tolerance: float = 0.05,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Depth-based lifting of image-space values (B, H, W) into the BEV grid.

    Every `stride`-th pixel is lifted with its metric depth (B, H, W) and its value is drawn
    along its ray's ground track over the stretch of ground the pixel accounts for, keeping the
    minimum (most costly) value per cell:

    * a ground pixel covers its footprint, from where the rays through its lower and upper
      edges meet the ground (far rows cover long stretches, so the grid has no gaps between
      rows);
    * a pixel more than `ground_tolerance` above the ground is an obstacle surface: it paints
      from its footprint out to where its ray would have met the ground (or the maximum range),
      so the unseen ground behind it keeps its cost and counts as covered.

    Returns `(grid (B, nx, ny), coverage (B, nx, ny))`; uncovered cells are 0.
    """
    check_shape(values, "values", 3, (cam.height, cam.width))
    check_shape(depth, "depth", 3, (cam.height, cam.width))
    if values.shape[0] != depth.shape[0]:
        raise ValueError(f"values and depth batch sizes differ: {values.shape[0]} vs {depth.shape[0]}")
    check_finite(values, "values")
    pts = lift_depth(depth, cam)[:, ::stride, ::stride]  # (B, h, w, 3)
    b = pts.shape[0]
    xy = pts[..., :2].reshape(b, -1, 2).to(torch.float32)
    val = values[:, ::stride, ::stride].reshape(b, -1).to(torch.float32)
    high = (pts[..., 2] > ground_tolerance).reshape(b, -1)

    uv = pixel_centres(cam, torch.float64)[::stride, ::stride].reshape(-1, 2)
    cam_xy = torch.tensor([cam.mount_x, 0.0], dtype=torch.float32)

    def ground_range(pix: torch.Tensor) -> torch.Tensor:
        rays = pixel_rays(pix, cam)
        down = rays[:, 2] < -1e-9
        t = torch.where(down, -cam.mount_height / torch.where(down, rays[:, 2], -1.0), 1e9)
        return torch.linalg.norm(rays[:, :2] * t[:, None], dim=-1).clamp(max=bev.max_range).to(torch.float32)

    rays = pixel_rays(uv, cam)
    horiz = (rays[:, :2] / torch.linalg.norm(rays[:, :2], dim=-1, keepdim=True).clamp_min(1e-9)).to(
        torch.float32
    )
    upper = uv - torch.tensor([0.0, 0.5 * stride], dtype=torch.float64)
    end_ground, end_shadow = ground_range(upper), ground_range(uv)
    lower = uv + torch.tensor([0.0, 0.5 * stride], dtype=torch.float64)
    foot = torch.linalg.norm(xy - cam_xy, dim=-1)  # (B, P)
    start = torch.where(high, foot, torch.minimum(foot, ground_range(lower)[None]))
    end = torch.where(high, end_shadow[None], end_ground[None])
    length = (end - start).clamp_min(0.0)
    n = (
        int(min(max_samples, max(1, math.ceil(float(length.max()) / bev.resolution))))
        if length.numel()
        else 1
    )
    frac = torch.linspace(0.0, 1.0, n + 1, dtype=torch.float32)
    ranges = start[..., None] + length[..., None] * frac  # (B, P, S)
    all_xy = (cam_xy + horiz[None, :, None, :] * ranges[..., None]).reshape(b, -1, 2)
    all_val = val[..., None].expand(-1, -1, n + 1).reshape(b, -1)

    i = torch.floor((all_xy[..., 0] - bev.x_min) / bev.resolution).long()
    j = torch.floor((all_xy[..., 1] - bev.y_min) / bev.resolution).long()
    rng = torch.linalg.norm(all_xy - cam_xy, dim=-1)
    ok = (i >= 0) & (i < bev.nx) & (j >= 0) & (j < bev.ny) & (rng <= bev.max_range)
    flat = (i * bev.ny + j).clamp(0, bev.nx * bev.ny - 1)
    grid = torch.full((b, bev.nx * bev.ny), float("inf"), dtype=torch.float32)
    grid.scatter_reduce_(1, flat, torch.where(ok, all_val, torch.inf), reduce="amin")
    coverage = torch.isfinite(grid)
    grid = torch.where(coverage, grid, 0.0)
    return grid.view(b, bev.nx, bev.ny), coverage.view(b, bev.nx, bev.ny)


def bev_lookup(
    grid: torch.Tensor, coverage: torch.Tensor, points: torch.Tensor, bev: BEVConfig
) -> tuple[torch.Tensor, torch.Tensor]:
    """Nearest-cell lookup of metric points (B, ..., 2) in grids (B, nx, ny).

    `coverage` is (nx, ny) or (B, nx, ny). Returns `(values (B, ...), trusted (B, ...))`;
    a point outside the grid or on an uncovered cell is untrusted and reads 0.
    """
    check_shape(grid, "grid", 3, (bev.nx, bev.ny))
    check_finite(points, "points")
    b = grid.shape[0]
    cov = coverage if coverage.ndim == 3 else coverage[None].expand(b, -1, -1)
    shape = points.shape[:-1]
    p = points.reshape(b, -1, 2)
    i = torch.floor((p[..., 0] - bev.x_min) / bev.resolution).long()
    j = torch.floor((p[..., 1] - bev.y_min) / bev.resolution).long()
    inside = (i >= 0) & (i < bev.nx) & (j >= 0) & (j < bev.ny)
    flat = torch.where(inside, i * bev.ny + j, 0)
    vals = torch.gather(grid.reshape(b, -1), 1, flat)
    trusted = inside & torch.gather(cov.reshape(b, -1), 1, flat)
    vals = torch.where(trusted, vals, torch.zeros_like(vals))
    return vals.view(shape), trusted.view(shape)
