"""Planar geometry shared by the map core, selection and runtime."""

from recast_policy.geometry.se2 import (
    se2_apply,
    se2_compose,
    se2_from_poses,
    se2_inverse,
    se2_relative,
    wrap_angle,
)

__all__ = ["se2_apply", "se2_compose", "se2_from_poses", "se2_inverse", "se2_relative", "wrap_angle"]
