"""Parameters of the AC map and of mode selection, in one place.

Every number here comes from the paper (Sections III-A, III-C, IV-A) or from DESIGN.md
"Decisions where the paper is silent"; the policy configuration nests `ACMapConfig` and
never re-declares these defaults. Two presets exist: `sim` (DynaNav settings) and `real`
(the paper's Vision60 deployment).
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass, field
from typing import Literal

__all__ = ["ACMapConfig", "BEVConfig", "CameraConfig", "SelectionConfig"]

#: The judge's heading query has this many zones (`recast_policy.judge.answer.NUM_ZONES`; a
#: literal here because the judge imports this module, so importing it back would be a cycle).
_JUDGE_NUM_ZONES = 7


def _finite(owner: str, name: str, value: object) -> None:
    if not (isinstance(value, numbers.Real) and math.isfinite(value)):
        raise ValueError(f"{owner}.{name} must be a finite number, got {value!r}")


@dataclass(frozen=True)
class CameraConfig:
    """Pinhole camera rigidly mounted on the robot, looking forward and pitched down.

    Body frame: x forward, y left, z up, origin on the ground below the robot's base.
    Camera frame (OpenCV): x right, y down, z along the optical axis.
    """

    width: int = 224
    """Image width in pixels (the AC map components share this size)."""
    height: int = 224
    """Image height in pixels."""
    hfov_deg: float = 90.0
    """Horizontal field of view; fx = (width / 2) / tan(hfov / 2). Square pixels."""
    mount_height: float = 0.55
    """Height of the optical centre above the ground, metres."""
    mount_x: float = 0.30
    """Forward offset of the optical centre from the body origin, metres."""
    pitch_deg: float = 20.0
    """Downward pitch of the optical axis, degrees (positive looks at the ground)."""

    def __post_init__(self) -> None:
        for name in ("width", "height"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, numbers.Integral) or v < 1:
                raise ValueError(f"CameraConfig.{name} must be an int >= 1, got {v!r}")
        for name in ("hfov_deg", "mount_height", "mount_x", "pitch_deg"):
            _finite("CameraConfig", name, getattr(self, name))
        if not 0.0 < self.hfov_deg < 180.0:
            raise ValueError(f"CameraConfig.hfov_deg must be in (0, 180), got {self.hfov_deg!r}")
        if not self.mount_height > 0.0:
            raise ValueError(f"CameraConfig.mount_height must be > 0, got {self.mount_height!r}")
        if not -90.0 <= self.pitch_deg <= 90.0:
            raise ValueError(f"CameraConfig.pitch_deg must be in [-90, 90], got {self.pitch_deg!r}")

    @property
    def fx(self) -> float:
        return (self.width / 2.0) / math.tan(math.radians(self.hfov_deg) / 2.0)

    @property
    def fy(self) -> float:
        return self.fx

    @property
    def cx(self) -> float:
        return self.width / 2.0

    @property
    def cy(self) -> float:
        return self.height / 2.0


@dataclass(frozen=True)
class BEVConfig:
    """Metric bird's-eye-view grid in the body frame (DESIGN.md "BEV and coverage").

    Array layout is (nx, ny): row i grows with x (forward), column j grows with y (left).
    """

    x_min: float = -2.0
    x_max: float = 10.0
    y_min: float = -5.0
    y_max: float = 5.0
    resolution: float = 0.05
    """Cell size in metres (paper: 0.05 m)."""
    max_range: float = 10.0
    """Cells farther than this from the camera are not covered (ground-plane error grows)."""

    def __post_init__(self) -> None:
        for name in ("x_min", "x_max", "y_min", "y_max", "resolution", "max_range"):
            _finite("BEVConfig", name, getattr(self, name))
        if not self.resolution > 0.0:
            raise ValueError(f"BEVConfig.resolution must be > 0, got {self.resolution!r}")
        if not self.x_min < self.x_max:
            raise ValueError(f"BEVConfig.x_min must be < x_max, got {(self.x_min, self.x_max)!r}")
        if not self.y_min < self.y_max:
            raise ValueError(f"BEVConfig.y_min must be < y_max, got {(self.y_min, self.y_max)!r}")
        if not self.max_range > 0.0:
            raise ValueError(f"BEVConfig.max_range must be > 0, got {self.max_range!r}")
        if self.nx < 1 or self.ny < 1:
            raise ValueError(
                f"BEVConfig grid must have at least one cell per axis, got (nx, ny) = {(self.nx, self.ny)!r}"
                f" at resolution {self.resolution!r}"
            )

    @property
    def nx(self) -> int:
        return round((self.x_max - self.x_min) / self.resolution)

    @property
    def ny(self) -> int:
        return round((self.y_max - self.y_min) / self.resolution)


@dataclass(frozen=True)
class SelectionConfig:
    """Mode selection and safety veto (Eq. 6-8)."""

    tau: float = 0.35
    """Safety veto threshold on r_cur (Eq. 7); 0.35 in simulation, 0.15 on the real robot."""
    window: tuple[float, float] = (1.0, 4.0)
    """Forward window of r_cur: Euclidean distance from the robot, metres."""
    percentile: float = 10.0
    """q of the q-th percentile pooling of r_cur (Eq. 8); linear interpolation."""
    align_weight: float = 1.0
    """w in r_align = exp(-w |dtheta| / sigma_theta) (Eq. 8)."""
    sigma_theta_deg: float = 45.0
    """sigma_theta of r_align, degrees."""
    densify_spacing: float = 0.1
    """Candidates are resampled to at most this spacing (m) before map lookup, so a thin
    obstacle between two 0.5 m waypoints is still seen."""

    def __post_init__(self) -> None:
        for name in ("tau", "percentile", "align_weight", "sigma_theta_deg", "densify_spacing"):
            _finite("SelectionConfig", name, getattr(self, name))
        if not 0.0 <= self.tau <= 1.0:
            raise ValueError(f"SelectionConfig.tau must be in [0, 1], got {self.tau!r}")
        try:
            lo, hi = self.window
        except (TypeError, ValueError):
            raise ValueError(f"SelectionConfig.window must be a (lo, hi) pair, got {self.window!r}") from None
        _finite("SelectionConfig", "window[0]", lo)
        _finite("SelectionConfig", "window[1]", hi)
        if not 0.0 <= lo < hi:
            raise ValueError(f"SelectionConfig.window must satisfy 0 <= lo < hi, got {self.window!r}")
        if not 0.0 <= self.percentile <= 100.0:
            raise ValueError(f"SelectionConfig.percentile must be in [0, 100], got {self.percentile!r}")
        if not self.align_weight >= 0.0:
            raise ValueError(f"SelectionConfig.align_weight must be >= 0, got {self.align_weight!r}")
        if not self.sigma_theta_deg > 0.0:
            raise ValueError(f"SelectionConfig.sigma_theta_deg must be > 0, got {self.sigma_theta_deg!r}")
        if not self.densify_spacing > 0.0:
            raise ValueError(f"SelectionConfig.densify_spacing must be > 0, got {self.densify_spacing!r}")


@dataclass(frozen=True)
class ACMapConfig:
    """Everything the AC map core needs: component shapes, composition, BEV and selection."""

    gamma: float = 1.3
    """Gap boost gamma: M^P rises from 1 to gamma inside a passable corridor (Eq. 2)."""
    radius: float = 0.25
    """Metric collision radius R of an obstacle hole (0.25 m sim, 0.4 m real)."""
    robot_half_width: float = 0.25
    """R is inflated by the robot's half-width so the hole is in robot-centre space."""
    collision_skirt_sigma: float = 0.15
    """Gaussian skirt (metres) outside the flat core of each hole."""
    sigma_terrain_px: float = 3.0
    """Gaussian smoothing of M^T (Eq. 1), in pixels."""
    sigma_collision_px: float = 0.0
    """Extra smoothing of M^C. 0 by default: the Gaussian skirt is its smoothing, and a blur
    would lift the flat core below 1 - s_i, so a zero-score obstacle would no longer be cut
    out exactly."""
    sigma_heading_px: float = 2.0
    """Gaussian smoothing of M^H."""
    sigma_gap_px: float = 0.0
    """Extra smoothing of M^P (its corridor is already Gaussian across the gap)."""
    heading_zones: int = 7
    """Number of vertical heading zones of the heading query; must equal the judge's
    `NUM_ZONES` (7), the only count implemented."""
    heading_max_score: float = 10.0
    """The VLM scores zones on 0..heading_max_score; normalised to [0, 1]."""
    unlabelled_terrain_score: float = 0.0
    """M^T when the judge returned no surface labels at all: unknown ground counts as unsafe,
    as the paper treats unseen ground."""
    terrain_min_prob: float = 0.5
    """Pixels no surface label claims with P_c >= this (walls, furniture, sky) get
    `unlabelled_terrain_score` in M^T instead of their argmax label's score (Eq. 1 takes the
    argmax however small P_c is, which makes a wall as traversable as the floor's first label;
    0 restores that literal reading)."""
    camera: CameraConfig = field(default_factory=CameraConfig)
    bev: BEVConfig = field(default_factory=BEVConfig)
    selection: SelectionConfig = field(default_factory=SelectionConfig)
    num_modes: int = 10
    """K, the number of candidate trajectories (anchors)."""
    horizon: int = 10
    """H, waypoints per trajectory at Delta = 0.5 s."""

    @property
    def inflated_radius(self) -> float:
        return self.radius + self.robot_half_width

    @classmethod
    def preset(cls, name: Literal["sim", "real"], **overrides: object) -> ACMapConfig:
        """The `sim` (DynaNav) or `real` (Vision60 deployment) preset of DESIGN.md."""
        if name == "sim":
            cfg = cls()
        elif name == "real":
            cfg = cls(radius=0.4, selection=SelectionConfig(tau=0.15, window=(0.0, 3.0)))
        else:
            raise ValueError(f"unknown preset {name!r}; valid presets: 'sim', 'real'")
        return dataclasses.replace(cfg, **overrides) if overrides else cfg

    def __post_init__(self) -> None:
        if not self.gamma >= 1.0:
            raise ValueError(f"gamma must be >= 1, got {self.gamma}")
        if not self.radius > 0.0:
            raise ValueError(f"radius must be > 0, got {self.radius}")
        if self.heading_zones != _JUDGE_NUM_ZONES:
            raise ValueError(
                f"ACMapConfig.heading_zones must be {_JUDGE_NUM_ZONES}, got {self.heading_zones!r}: "
                f"the judge's heading query has {_JUDGE_NUM_ZONES} zones; other counts are not implemented"
            )
        if not 0.0 <= self.terrain_min_prob <= 1.0:
            raise ValueError(f"terrain_min_prob must be in [0, 1], got {self.terrain_min_prob}")
