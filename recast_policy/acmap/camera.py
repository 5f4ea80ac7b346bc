"""Pinhole camera model: body <-> image projection, ground-plane unprojection, depth lifting.

Frames (see `CameraConfig`): body x forward, y left, z up with the origin on the ground;
camera (OpenCV) x right, y down, z forward. Pixel column j covers u in [j, j + 1), so its
centre is u = j + 0.5 (rows likewise).
"""

from __future__ import annotations

import functools
import math

import torch

from recast_policy.acmap._checks import check_finite, check_shape
from recast_policy.acmap.config import CameraConfig

__all__ = [
    "body_to_camera",
    "camera_rotation",
    "lift_depth",
    "pixel_centres",
    "pixel_rays",
    "pixel_to_ground",
    "project_points",
]


@functools.lru_cache(maxsize=16)
def _rotation_translation(cam: CameraConfig) -> tuple[torch.Tensor, torch.Tensor]:
    p = math.radians(cam.pitch_deg)
    c, s = math.cos(p), math.sin(p)
    # Columns: the camera's x (right), y (down), z (optical axis) expressed in the body frame.
    rot = torch.tensor(
        [[0.0, -s, c], [-1.0, 0.0, 0.0], [0.0, -c, -s]],
        dtype=torch.float64,
    )
    trans = torch.tensor([cam.mount_x, 0.0, cam.mount_height], dtype=torch.float64)
    return rot, trans


def camera_rotation(cam: CameraConfig) -> tuple[torch.Tensor, torch.Tensor]:
    """(R_body_cam (3, 3), t_body_cam (3,)) in float64: p_body = R p_cam + t."""
    rot, trans = _rotation_translation(cam)
    return rot.clone(), trans.clone()


def body_to_camera(points: torch.Tensor, cam: CameraConfig) -> torch.Tensor:
    """Body-frame points (..., 3) -> camera-frame points (..., 3)."""
    rot, trans = _rotation_translation(cam)
    rot, trans = rot.to(points.dtype), trans.to(points.dtype)
    return (points - trans) @ rot


def project_points(points: torch.Tensor, cam: CameraConfig) -> tuple[torch.Tensor, torch.Tensor]:
    """Project body-frame points (..., 3) to pixels.

    Returns `(uv (..., 2), z (...))` where z is the depth along the optical axis; points with
    z <= 0 are behind the camera and their uv is meaningless (callers mask on z > 0).
    """
    check_shape(points, "points", points.ndim, (3,))
    pc = body_to_camera(points, cam)
    z = pc[..., 2]
    zs = torch.where(z > 1e-6, z, torch.ones_like(z))
    u = cam.fx * pc[..., 0] / zs + cam.cx
    v = cam.fy * pc[..., 1] / zs + cam.cy
    return torch.stack([u, v], dim=-1), z


def pixel_centres(cam: CameraConfig, dtype: torch.dtype = torch.float32) -> torch.Tensor:
    """(H, W, 2) pixel-centre coordinates (u, v)."""
    v, u = torch.meshgrid(
        torch.arange(cam.height, dtype=dtype) + 0.5,
        torch.arange(cam.width, dtype=dtype) + 0.5,
        indexing="ij",
    )
    return torch.stack([u, v], dim=-1)


def pixel_rays(uv: torch.Tensor, cam: CameraConfig) -> torch.Tensor:
    """Body-frame ray directions (..., 3) of pixels uv (..., 2), scaled so that the camera-frame
    z component is 1: a pixel at optical-axis depth d lies at d * ray + t_body_cam."""
    rot, _ = _rotation_translation(cam)
    d = torch.stack(
        [(uv[..., 0] - cam.cx) / cam.fx, (uv[..., 1] - cam.cy) / cam.fy, torch.ones_like(uv[..., 0])],
        dim=-1,
    )
    return d @ rot.to(uv.dtype).T


def pixel_to_ground(uv: torch.Tensor, cam: CameraConfig) -> tuple[torch.Tensor, torch.Tensor]:
    """Intersect pixel rays (..., 2) with the ground plane z = 0.

    Returns `(xy (..., 2), valid (...))`; `valid` is False for rays at or above the horizon,
    whose xy is set to 0.
    """
    check_shape(uv, "uv", uv.ndim, (2,))
    check_finite(uv, "uv")
    _, trans = _rotation_translation(cam)
    d = pixel_rays(uv, cam)
    valid = d[..., 2] < -1e-9
    lam = torch.where(valid, -cam.mount_height / torch.where(valid, d[..., 2], -1.0), 0.0)
    x = trans[0].to(uv.dtype) + lam * d[..., 0]
    y = lam * d[..., 1]
    xy = torch.stack([x, y], dim=-1)
    return torch.where(valid[..., None], xy, torch.zeros_like(xy)), valid


def lift_depth(depth: torch.Tensor, cam: CameraConfig) -> torch.Tensor:
    """Lift a metric depth image (B, H, W) (z along the optical axis) to body points (B, H, W, 3).

    Non-finite or non-positive depths raise `ValueError`: callers mask invalid depth first
    (e.g. replace it with the far plane) so nothing silently becomes NaN.
    """
    check_shape(depth, "depth", 3, (cam.height, cam.width))
    check_finite(depth, "depth")
    if bool((depth <= 0).any()):
        raise ValueError("depth must be > 0 everywhere")
    rot, trans = _rotation_translation(cam)
    uv = pixel_centres(cam, depth.dtype)
    d = torch.stack(
        [(uv[..., 0] - cam.cx) / cam.fx, (uv[..., 1] - cam.cy) / cam.fy, torch.ones_like(uv[..., 0])],
        dim=-1,
    )  # (H, W, 3), camera frame, z = 1
    pc = depth[..., None] * d
    return pc @ rot.to(depth.dtype).T + trans.to(depth.dtype)
