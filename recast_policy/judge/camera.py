"""The camera model a judge uses for one frame, from the frame's plain data."""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Mapping

from recast_policy.acmap.config import CameraConfig
from recast_policy.perception import Frame

__all__ = ["frame_camera", "goal_zone"]

log = logging.getLogger(__name__)

_FIELDS = ("hfov_deg", "mount_height", "mount_x", "pitch_deg")


def frame_camera(frame: Frame, default: CameraConfig | None = None) -> CameraConfig:
    """The frame's camera: `frame.sim["camera"]` (intrinsics and extrinsics) where present,
    else `default` (else `CameraConfig()`), always resized to the frame's image size."""
    cam = default or CameraConfig()
    h, w = frame.rgb.shape[:2]
    over: dict[str, float | int] = {"width": int(w), "height": int(h)}
    data = frame.sim.get("camera")
    if isinstance(data, Mapping):
        for k in _FIELDS:
            v = data.get(k)
            if isinstance(v, int | float) and math.isfinite(v):
                over[k] = float(v)
    if not 1.0 <= float(over.get("hfov_deg", cam.hfov_deg)) <= 179.0:
        log.warning("camera hfov %.1f deg out of range; using %.1f", over["hfov_deg"], cam.hfov_deg)
        over.pop("hfov_deg")
    return dataclasses.replace(cam, **over)


def goal_zone(bearing: float, cam: CameraConfig, zones: int) -> tuple[float, int | None]:
    """Where the goal bearing (rad, left positive, body frame) falls among `zones` vertical
    zones: (continuous zone coordinate, zone index or None when outside the view).

    The continuous coordinate puts zone i's centre at i; it is clamped to [-1, zones] so a
    goal outside the view (or behind) sits just beyond the edge on its side.
    """
    half = math.radians(cam.hfov_deg) / 2.0
    b = math.atan2(math.sin(bearing), math.cos(bearing))
    if abs(b) < half:
        u = cam.cx - cam.fx * math.tan(b)
        z = u / cam.width * zones - 0.5
        return min(max(z, -0.5), zones - 0.5), min(zones - 1, max(0, int(u / cam.width * zones)))
    return (-1.0 if b > 0 else float(zones)), None
