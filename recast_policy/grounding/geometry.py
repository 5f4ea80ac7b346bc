"""Ground points of detection boxes, and the camera of a frame.

DESIGN.md "Ground points": an object's ground point comes from its box's bottom centre and the
frame's metric depth, on the simulator path exactly as on the real path. The box's bottom row
is the right place to read depth: there the object's ground contact and the floor beside it
are at the same optical depth (with no camera roll a ground line seen on one image row is
parallel to the camera's x axis, so its depth is constant along the row), so a median across
the row is the contact depth whether a sample hits the object or the floor, and rows higher up
(where the floor behind the object is farther) are used only when the bottom row has no usable
depth. The bottom-centre pixel is lifted with that depth through the pinhole model and its
body-frame (x, y) kept; an object cut off by the image's bottom edge gets the nearest point of
its visible part.
"""

from __future__ import annotations

import dataclasses
import functools
import logging
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from recast_policy.acmap.camera import camera_rotation
from recast_policy.acmap.config import CameraConfig

__all__ = [
    "box_foot_ratio",
    "box_ground_points",
    "box_surface_points",
    "camera_for_frame",
    "camera_from_info",
    "row_nanmedian",
]

logger = logging.getLogger(__name__)


@functools.lru_cache(maxsize=16)
def _rt(cam: CameraConfig) -> tuple[np.ndarray, np.ndarray]:
    rot, trans = camera_rotation(cam)
    return rot.numpy(), trans.numpy()


def row_nanmedian(z: np.ndarray) -> np.ndarray:
    """The median of each row's non-NaN values of a (N, S) float array, every row holding at
    least one: `np.nanmedian(z, axis=1)`, bit for bit (the mean of the two middle values,
    (a + b) / 2, for an even count, as numpy's masked median takes it), without its masked-array
    machinery: 25-50 us against 270-390 us for 3 to 15 boxes of 9 samples (measured on one
    core of an AMD EPYC)."""
    z = np.asarray(z, dtype=np.float64)
    if z.ndim != 2:
        raise ValueError(f"z must be (N, S), got shape {z.shape}")
    zs = np.sort(z, axis=1)  # NaN sorts last
    k = np.count_nonzero(~np.isnan(zs), axis=1)
    if (k == 0).any():
        raise ValueError("every row needs at least one non-NaN value")
    hi = k // 2
    lo = np.where(k % 2 == 1, hi, hi - 1)
    r = np.arange(len(zs))
    return (zs[r, lo] + zs[r, hi]) / 2.0


def box_ground_points(
    boxes: np.ndarray,
    depth: np.ndarray,
    cam: CameraConfig,
    *,
    max_rows: int = 4,
    samples: int = 9,
    max_depth: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Body-frame ground points of pixel boxes from their bottom centre and metric depth.

    The depth is the median of `samples` columns across the central half of the box on its
    bottom row; if none of them is usable, the next row up, up to `max_rows` rows. The centre
    of that row, u = (u0 + u1) / 2, is lifted with that depth through the pinhole model.

    Args:
        boxes: (N, 4) pixel boxes (u0, v0, u1, v1), exclusive right/bottom edges; clipped to
            the image.
        depth: (H, W) metric depth along the optical axis, metres; NaN, inf and values <= 0
            (and > `max_depth` when given) are unusable.
        cam: the camera; its size must equal the depth's.
        max_rows: rows tried from the bottom of the box up (>= 1).
        samples: columns sampled across the central half of the box (>= 1).
        max_depth: depths beyond this (m) count as no return (e.g. a sensor's far plane).

    Returns:
        `(xy (N, 2) float64, valid (N,) bool)`: (x forward, y left) in metres; boxes with no
        usable depth in those rows (or empty after clipping) are NaN with `valid` False.

    Raises:
        ValueError: bad shapes, non-finite boxes, or a depth image whose size is not the camera's.
    """
    boxes, depth = _boxes_and_depth(boxes, depth, cam)
    h, w = depth.shape
    if samples < 1 or max_rows < 1:
        raise ValueError(f"samples and max_rows must be >= 1, got {samples} and {max_rows}")
    n = len(boxes)
    if n == 0:
        return np.zeros((0, 2)), np.zeros(0, dtype=bool)
    u0, u1, v0, v1, nonempty = _clipped(boxes, h, w)
    ci = _central_columns(u0, u1, w, samples)
    bottom = np.ceil(v1) - 1  # the last row the box covers
    rows = bottom[:, None] - np.arange(max_rows)[None]  # (N, R), bottom row first
    row_in_box = rows >= np.floor(v0)[:, None]
    ri = np.clip(rows, 0, h - 1)
    z = depth[ri.astype(np.int64)[:, :, None], ci[:, None, :]].astype(np.float64)
    ok = np.isfinite(z) & (z > 0.0) & row_in_box[:, :, None] & nonempty[:, None, None]
    if max_depth is not None:
        ok &= z <= max_depth
    row_ok = ok.any(axis=2)  # (N, R)
    valid = row_ok.any(axis=1)
    first = row_ok.argmax(axis=1)  # the lowest row with a usable sample
    zr = np.where(ok[np.arange(n), first], z[np.arange(n), first], np.nan)  # (N, S)
    zm = np.full(n, np.nan)
    if valid.any():
        zm[valid] = row_nanmedian(zr[valid])
    uc = 0.5 * (u0 + u1)
    vc = ri[np.arange(n), first] + 0.5
    rot, trans = _rt(cam)
    ray = np.stack([(uc - cam.cx) / cam.fx, (vc - cam.cy) / cam.fy, np.ones(n)], axis=1)
    pts = (zm[:, None] * ray) @ rot.T + trans
    xy = np.where(valid[:, None], pts[:, :2], np.nan)
    return xy, valid


def box_surface_points(
    boxes: np.ndarray,
    depth: np.ndarray,
    cam: CameraConfig,
    *,
    band: tuple[float, float] = (0.25, 0.75),
    samples: int = 9,
    rows: int = 5,
    quantile: float = 0.25,
    max_depth: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Body-frame (x, y) of the nearest surface inside pixel boxes, from a band of rows.

    Where `box_ground_points` reads the depth on the box's bottom row (a walker's feet, or the
    image's edge for someone close), this reads a `rows` x `samples` grid over the central half
    of the box's columns and the `band` of its height (fractions from the top: a person's
    torso), lifts each usable sample with its depth, takes the `quantile` of their horizontal
    ranges from the camera (the surface facing the camera; the background seen past the body's
    edges lies farther) and puts the point at that range on the bearing of the box's centre
    column. Like the ground point, it is the body's near side: `runtime.people.person_centres`
    pushes it on to the centre.

    Args:
        boxes: (N, 4) pixel boxes (u0, v0, u1, v1), exclusive right/bottom edges; clipped to
            the image.
        depth: (H, W) metric depth along the optical axis, metres; NaN, inf and values <= 0
            (and > `max_depth` when given) are unusable.
        cam: the camera; its size must equal the depth's.
        band: (top, bottom) fractions of the box's height, 0 <= top < bottom <= 1.
        samples: columns across the central half (>= 1); rows: rows across the band (>= 1).
        quantile: of the usable samples' ranges, in [0, 1].
        max_depth: depths beyond this (m) count as no return.

    Returns:
        `(xy (N, 2) float64, valid (N,) bool)`; boxes with no usable depth in the grid are NaN
        with `valid` False.

    Raises:
        ValueError: bad shapes, non-finite boxes, a depth image whose size is not the camera's,
            or an out-of-range `band`, `samples`, `rows` or `quantile`.
    """
    boxes, depth = _boxes_and_depth(boxes, depth, cam)
    h, w = depth.shape
    if not (0.0 <= band[0] < band[1] <= 1.0):
        raise ValueError(f"band must be 0 <= top < bottom <= 1, got {band}")
    if samples < 1 or rows < 1:
        raise ValueError(f"samples and rows must be >= 1, got {samples} and {rows}")
    if not 0.0 <= quantile <= 1.0:
        raise ValueError(f"quantile must be in [0, 1], got {quantile}")
    n = len(boxes)
    if n == 0:
        return np.zeros((0, 2)), np.zeros(0, dtype=bool)
    u0, u1, v0, v1, nonempty = _clipped(boxes, h, w)
    ci = _central_columns(u0, u1, w, samples)  # (N, S)
    t = band[0] + (band[1] - band[0]) * (np.arange(rows) + 0.5) / rows
    ri = np.clip(np.floor(v0[:, None] + (v1 - v0)[:, None] * t[None]), 0, h - 1).astype(np.int64)  # (N, R)
    z = depth[ri[:, :, None], ci[:, None, :]].astype(np.float64)  # (N, R, S)
    ok = np.isfinite(z) & (z > 0.0) & nonempty[:, None, None]
    if max_depth is not None:
        ok &= z <= max_depth
    rot, trans = _rt(cam)
    uu = ci[:, None, :] + 0.5
    vv = ri[:, :, None] + 0.5
    ray = np.stack(np.broadcast_arrays((uu - cam.cx) / cam.fx, (vv - cam.cy) / cam.fy, np.ones_like(z)), -1)
    lifted = (np.where(ok, z, 0.0)[..., None] * ray) @ rot.T + trans  # (N, R, S, 3) body frame
    rng = np.hypot(lifted[..., 0] - trans[0], lifted[..., 1] - trans[1]).reshape(n, -1)
    ok = ok.reshape(n, -1)
    valid = ok.any(axis=1)
    rq = np.full(n, np.nan)
    if valid.any():
        rq[valid] = np.nanquantile(np.where(ok, rng, np.nan)[valid], quantile, axis=1)
    # The bearing of the box's centre column at the band's middle row, from the camera.
    uc = 0.5 * (u0 + u1)
    vc = v0 + (v1 - v0) * 0.5 * (band[0] + band[1])
    d = np.stack([(uc - cam.cx) / cam.fx, (vc - cam.cy) / cam.fy, np.ones(n)], axis=1) @ rot.T
    bearing = np.arctan2(d[:, 1], d[:, 0])
    pts = np.stack([trans[0] + rq * np.cos(bearing), trans[1] + rq * np.sin(bearing)], axis=1)
    xy = np.where(valid[:, None], pts, np.nan)
    return xy, valid


def _boxes_and_depth(
    boxes: np.ndarray, depth: np.ndarray, cam: CameraConfig
) -> tuple[np.ndarray, np.ndarray]:
    """Boxes as (N, 4) float64 and the depth as an (H, W) array of the camera's size."""
    boxes = np.asarray(boxes, dtype=np.float64)
    boxes = boxes.reshape(-1, 4) if boxes.size else np.zeros((0, 4))
    depth = np.asarray(depth)
    if depth.ndim != 2:
        raise ValueError(f"depth must be (H, W), got shape {depth.shape}")
    h, w = depth.shape
    if (h, w) != (cam.height, cam.width):
        raise ValueError(f"depth is {h}x{w} but the camera is {cam.height}x{cam.width}")
    return boxes, depth


def _clipped(boxes: np.ndarray, h: int, w: int) -> tuple[np.ndarray, ...]:
    """(u0, u1, v0, v1, nonempty) of finite boxes (N, 4) clipped to an h x w image."""
    if not np.isfinite(boxes).all():
        raise ValueError("boxes contain NaN or inf")
    u0, u1 = np.clip(boxes[:, 0], 0.0, w), np.clip(boxes[:, 2], 0.0, w)
    v0, v1 = np.clip(boxes[:, 1], 0.0, h), np.clip(boxes[:, 3], 0.0, h)
    return u0, u1, v0, v1, (u1 - u0 > 0) & (v1 - v0 > 0)


def _central_columns(u0: np.ndarray, u1: np.ndarray, w: int, samples: int) -> np.ndarray:
    """(N, samples) int64 pixel columns spread across the central half of boxes spanning
    columns [u0, u1) (already clipped to the image's width w)."""
    t = (np.arange(samples) + 0.5) / samples
    return np.clip(np.floor(u0[:, None] + (u1 - u0)[:, None] * (0.25 + 0.5 * t[None])), 0, w - 1).astype(
        np.int64
    )


def box_foot_ratio(boxes: np.ndarray, depth: np.ndarray, *, samples: int = 9) -> np.ndarray:
    """(N,) each box's bottom-row depth over its whole-box depth: the median of `samples`
    columns across the central half of the box on its bottom row (the columns
    `box_ground_points` reads), over the median of the same columns over every row of the box.

    Near 1 when the bottom row shows the object itself (its ground contact, or its lowest
    visible part above a hidden foot, both at the object's range). Well below 1 when a nearer
    surface crosses the box's bottom (a fence or a bench before the object's foot): the ground
    point then carries that surface's depth and lands on it, short of the object. NaN where the
    bottom row or the box has no usable depth (NaN, inf or <= 0), or the box is empty.

    Raises:
        ValueError: bad shapes, non-finite boxes, or `samples` < 1.
    """
    boxes = np.asarray(boxes, dtype=np.float64)
    boxes = boxes.reshape(-1, 4) if boxes.size else np.zeros((0, 4))
    depth = np.asarray(depth, dtype=np.float64)
    if depth.ndim != 2:
        raise ValueError(f"depth must be (H, W), got shape {depth.shape}")
    if samples < 1:
        raise ValueError(f"samples must be >= 1, got {samples}")
    if not np.isfinite(boxes).all():
        raise ValueError("boxes contain NaN or inf")
    h, w = depth.shape
    out = np.full(len(boxes), np.nan)
    good = np.where(np.isfinite(depth) & (depth > 0.0), depth, np.nan)
    u0, u1 = np.clip(boxes[:, 0], 0.0, w), np.clip(boxes[:, 2], 0.0, w)
    cols = _central_columns(u0, u1, w, samples)
    for n, (v0, v1) in enumerate(boxes[:, [1, 3]]):
        r0, r1 = math.floor(min(max(v0, 0.0), h)), math.ceil(min(max(v1, 0.0), h))
        if u1[n] - u0[n] <= 0 or r1 - r0 <= 0:
            continue
        bottom, whole = good[r1 - 1, cols[n]], good[r0:r1, cols[n]]
        if np.isnan(bottom).all() or np.isnan(whole).all():
            continue
        out[n] = float(np.nanmedian(bottom) / np.nanmedian(whole))
    return out


@functools.lru_cache(maxsize=32)
def _camera_cached(items: tuple[tuple[str, Any], ...]) -> CameraConfig:
    d = dict(items)
    if abs(float(d.get("mount_y", 0.0))) > 1e-9:
        raise ValueError(
            f"camera mount_y must be 0 (the camera model has no lateral offset), got {d['mount_y']}"
        )
    cam = CameraConfig(
        width=int(d["width"]),
        height=int(d["height"]),
        hfov_deg=float(d["hfov_deg"]),
        mount_height=float(d["mount_height"]),
        mount_x=float(d["mount_x"]),
        pitch_deg=float(d["pitch_deg"]),
    )
    if "fx" in d and not math.isclose(float(d["fx"]), cam.fx, rel_tol=1e-6):
        logger.warning("camera fx %.4f disagrees with hfov %.2f deg (fx %.4f)", d["fx"], cam.hfov_deg, cam.fx)
    return cam


def camera_from_info(info: Mapping[str, Any]) -> CameraConfig:
    """`CameraConfig` from an env's `info["camera"]` dict (width, height, hfov_deg,
    mount_height, mount_x, pitch_deg; extra keys ignored).

    Raises:
        ValueError: a key is missing or mount_y is not 0.
    """
    need = ("width", "height", "hfov_deg", "mount_height", "mount_x", "pitch_deg")
    missing = [k for k in need if k not in info]
    if missing:
        raise ValueError(f"camera info lacks {missing}; it must carry {list(need)}")
    keys = (*need, "mount_y", "fx")
    return _camera_cached(tuple((k, float(info[k])) for k in keys if k in info))


@functools.lru_cache(maxsize=8)
def _default_camera(height: int, width: int) -> CameraConfig:
    logger.warning(
        "no camera given and the frame carries no sim['camera']: assuming the default camera "
        "(hfov, mount and pitch of CameraConfig) at %dx%d; pass camera= for a real robot",
        height,
        width,
    )
    return dataclasses.replace(CameraConfig(), height=height, width=width)


def camera_for_frame(
    camera: CameraConfig | None, sim: Mapping[str, Any], height: int, width: int
) -> CameraConfig:
    """The camera to use for a frame of size (height, width).

    An explicit `camera` wins; else the frame's `sim["camera"]`; else the default
    `CameraConfig` resized to the frame (same field of view and mount).

    Raises:
        ValueError: the chosen camera's size is not the frame's.
    """
    if camera is None and "camera" in sim:
        camera = camera_from_info(sim["camera"])
    if camera is None:
        camera = _default_camera(height, width)
    if (camera.height, camera.width) != (height, width):
        raise ValueError(f"frame is {height}x{width} but the camera is {camera.height}x{camera.width}")
    return camera
