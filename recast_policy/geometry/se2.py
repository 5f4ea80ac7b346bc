"""SE(2) poses as (..., 3) tensors (x, y, theta): composition, inverse, point transforms.

A pose T_a_b maps points from frame b into frame a: p_a = R(theta) p_b + t.
Odometry carries a current-frame waypoint into the pivot frame with
T_pv_cur = inverse(T_w_pv) o T_w_cur (Section III-C, "Score terms").
"""

from __future__ import annotations

import math

import torch

__all__ = ["se2_apply", "se2_compose", "se2_from_poses", "se2_inverse", "se2_relative", "wrap_angle"]


def wrap_angle(a: torch.Tensor) -> torch.Tensor:
    """Wrap angles to [-pi, pi)."""
    return torch.remainder(a + math.pi, 2.0 * math.pi) - math.pi


def se2_compose(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """T_a o T_b for poses (..., 3); broadcasts over leading dims."""
    c, s = torch.cos(a[..., 2]), torch.sin(a[..., 2])
    x = a[..., 0] + c * b[..., 0] - s * b[..., 1]
    y = a[..., 1] + s * b[..., 0] + c * b[..., 1]
    return torch.stack([x, y, wrap_angle(a[..., 2] + b[..., 2])], dim=-1)


def se2_inverse(a: torch.Tensor) -> torch.Tensor:
    """T^-1 for poses (..., 3)."""
    c, s = torch.cos(a[..., 2]), torch.sin(a[..., 2])
    x = -(c * a[..., 0] + s * a[..., 1])
    y = s * a[..., 0] - c * a[..., 1]
    return torch.stack([x, y, wrap_angle(-a[..., 2])], dim=-1)


def se2_relative(world_a: torch.Tensor, world_b: torch.Tensor) -> torch.Tensor:
    """T_a_b = T_w_a^-1 o T_w_b: frame b's pose expressed in frame a."""
    return se2_compose(se2_inverse(world_a), world_b)


def se2_from_poses(x: torch.Tensor, y: torch.Tensor, theta: torch.Tensor) -> torch.Tensor:
    """Stack components into (..., 3) poses."""
    return torch.stack([x, y, theta], dim=-1)


def se2_apply(pose: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
    """Apply poses (B..., 3) to points (B..., N, 2): returns (B..., N, 2)."""
    c = torch.cos(pose[..., 2])[..., None]
    s = torch.sin(pose[..., 2])[..., None]
    px, py = points[..., 0], points[..., 1]
    x = pose[..., 0, None] + c * px - s * py
    y = pose[..., 1, None] + s * px + c * py
    return torch.stack([x, y], dim=-1)
