"""Collision risk cost map M^C: graded holes at obstacles' ground points (Section III-A).

Each flagged obstacle i punches a hole of depth 1 - s_i: a flat core out to the metric
radius R_i = max(R, r_i) + robot half-width, then a Gaussian skirt of `skirt_sigma` metres.
Overlapping holes keep the deepest value. s_i = 0 gives a core of exactly 1, so the object
is cut out of the composite entirely (DESIGN.md "M^C shape").
"""

from __future__ import annotations

import numpy as np
import torch

from recast_policy.acmap.camera import project_points
from recast_policy.acmap.config import BEVConfig, CameraConfig
from recast_policy.acmap.objects import ObjectSet

__all__ = ["collision_map_bev", "collision_map_image", "object_radii"]

_SKIRT_CUTOFF = 3.0  # skirts end at 3 sigma so a hole has compact support


def object_radii(objects: ObjectSet, radius: float, half_width: float) -> torch.Tensor:
    """(B, O) inflated metric radius of each object's core."""
    return torch.maximum(objects.radius.to(torch.float32), torch.tensor(radius)) + half_width


def _depths(objects: ObjectSet) -> torch.Tensor:
    active = objects.mask & objects.obstacle.bool()
    return torch.where(active, 1.0 - objects.scores.to(torch.float32), 0.0)  # (B, O)


def _stamp_holes(
    out: np.ndarray,
    rows: np.ndarray,
    cols: np.ndarray,
    centre_rc: np.ndarray,
    core: np.ndarray,
    sigma: np.ndarray,
    depth: np.ndarray,
) -> None:
    """Max-stamp holes into `out` (R, C) in place.

    `rows` (R,) and `cols` (C,) are the coordinates of the grid lines; each hole n has its
    centre `centre_rc[n]` in those coordinates, core radius, skirt sigma and depth. Only the
    window each hole can reach is touched, so the cost per object is small.
    """
    step_r = rows[1] - rows[0] if rows.size > 1 else 1.0
    step_c = cols[1] - cols[0] if cols.size > 1 else 1.0
    for n in range(depth.shape[0]):
        if not depth[n] > 0:
            continue
        reach = core[n] + _SKIRT_CUTOFF * sigma[n]
        r0 = max(0, int(np.floor((centre_rc[n, 0] - reach - rows[0]) / step_r)))
        r1 = min(rows.size, int(np.ceil((centre_rc[n, 0] + reach - rows[0]) / step_r)) + 1)
        c0 = max(0, int(np.floor((centre_rc[n, 1] - reach - cols[0]) / step_c)))
        c1 = min(cols.size, int(np.ceil((centre_rc[n, 1] + reach - cols[0]) / step_c)) + 1)
        if r0 >= r1 or c0 >= c1:
            continue  # entirely outside the grid
        dr = (rows[r0:r1] - centre_rc[n, 0])[:, None]
        dc = (cols[c0:c1] - centre_rc[n, 1])[None, :]
        excess = np.maximum(np.sqrt(dr * dr + dc * dc) - core[n], 0.0)
        hole = depth[n] * np.exp(-0.5 * (excess / max(sigma[n], 1e-6)) ** 2)
        hole[excess > _SKIRT_CUTOFF * sigma[n]] = 0.0
        np.maximum(out[r0:r1, c0:c1], hole, out=out[r0:r1, c0:c1])


def collision_map_image(
    objects: ObjectSet,
    cam: CameraConfig,
    *,
    radius: float,
    half_width: float,
    skirt_sigma: float,
) -> torch.Tensor:
    """Image-space M^C (B, H, W) in [0, 1].

    A hole is centred at the projection of the object's metric ground point, with pixel
    radii fx * R_i / z and fx * sigma / z at that point's depth z. Objects behind the camera
    and boxes wholly outside the image leave the image untouched; their metric holes still
    enter the BEV map.
    """
    b, o = objects.scores.shape
    out = np.zeros((b, cam.height, cam.width), dtype=np.float32)
    if o == 0:
        return torch.from_numpy(out)
    depth = _depths(objects)
    ground = torch.cat([objects.ground_xy.to(torch.float32), torch.zeros(b, o, 1)], dim=-1)
    uv, z = project_points(ground, cam)  # (B, O, 2), (B, O)
    depth = torch.where(z > 0.05, depth, 0.0).numpy()
    zc = z.clamp_min(0.05)
    core = (cam.fx * object_radii(objects, radius, half_width) / zc).numpy()
    sigma = (cam.fx * skirt_sigma / zc).numpy()
    rows = np.arange(cam.height, dtype=np.float32) + 0.5
    cols = np.arange(cam.width, dtype=np.float32) + 0.5
    centre = uv.flip(-1).numpy()  # (v, u) = (row, col)
    for bi in range(b):
        _stamp_holes(out[bi], rows, cols, centre[bi], core[bi], sigma[bi], depth[bi])
    return torch.from_numpy(out)


def collision_map_bev(
    objects: ObjectSet,
    bev: BEVConfig,
    *,
    radius: float,
    half_width: float,
    skirt_sigma: float,
) -> torch.Tensor:
    """Metric M^C on the BEV grid (B, nx, ny): discs at the ground points (Eq. 5's BEV(M^C))."""
    b, o = objects.scores.shape
    out = np.zeros((b, bev.nx, bev.ny), dtype=np.float32)
    if o == 0:
        return torch.from_numpy(out)
    depth = _depths(objects).numpy()
    core = object_radii(objects, radius, half_width).numpy()
    sigma = np.full_like(core, skirt_sigma)
    rows = (bev.x_min + (np.arange(bev.nx) + 0.5) * bev.resolution).astype(np.float32)
    cols = (bev.y_min + (np.arange(bev.ny) + 0.5) * bev.resolution).astype(np.float32)
    centre = objects.ground_xy.to(torch.float32).numpy()
    for bi in range(b):
        _stamp_holes(out[bi], rows, cols, centre[bi], core[bi], sigma[bi], depth[bi])
    return torch.from_numpy(out)
