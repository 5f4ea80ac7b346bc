"""Synthetic frames with exact simulator data (flat ground, box obstacles, terrain patches),
so the oracle's judgments can be checked against known geometry without PyBullet."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from recast_policy.perception import Detection, Frame

CAMERA = {
    "fx": 112.0,
    "fy": 112.0,
    "cx": 112.0,
    "cy": 112.0,
    "width": 224,
    "height": 224,
    "hfov_deg": 90.0,
    "mount_x": 0.3,
    "mount_y": 0.0,
    "mount_height": 0.55,
    "pitch_deg": 20.0,
    "near": 0.05,
    "far": 30.0,
}
GROUND_ID = 0
TERRAIN_BASE = 100_000


@dataclass(frozen=True)
class Thing:
    """An upright box in the body frame: front face at x, centred at y, width w, height h."""

    label: str
    x: float
    y: float
    w: float = 0.5
    h: float = 1.0
    name: str = ""


@dataclass(frozen=True)
class Patch:
    """A terrain rectangle on the ground in the body frame."""

    label: str
    x0: float
    x1: float
    y0: float
    y1: float


def _rays() -> np.ndarray:
    v, u = np.meshgrid(np.arange(224) + 0.5, np.arange(224) + 0.5, indexing="ij")
    xc, yc = (u - 112.0) / 112.0, (v - 112.0) / 112.0
    p = math.radians(20.0)
    c, s = math.cos(p), math.sin(p)
    return np.stack([-s * yc + c, -xc, -c * yc - s], -1)


RAYS = _rays()


def render(
    things: list[Thing] = (),
    patches: list[Patch] = (),
    *,
    ground_label: str = "carpet",
    goal: tuple[float, float] = (8.0, 0.0),
    instruction: str = "",
    constraint: dict | None = None,
    step: int = 0,
    min_pixels: int = 30,
) -> tuple[Frame, list[Detection]]:
    """A frame of flat ground with `things` standing on it and `patches` of terrain, plus
    exact detections (one per visible thing, boxes from the segmentation)."""
    h_cam, mx = 0.55, 0.3
    rz = RAYS[..., 2]
    depth = np.where(rz < -1e-6, h_cam / np.maximum(-rz, 1e-6), 30.0)
    depth = np.minimum(depth, 30.0)
    seg = np.where(rz < -1e-6, GROUND_ID, -1).astype(np.int32)
    bx, by = mx + depth * RAYS[..., 0], depth * RAYS[..., 1]
    labels = {GROUND_ID: ground_label}
    terrain = [ground_label]
    for k, p in enumerate(patches):
        inside = (seg == GROUND_ID) & (bx >= p.x0) & (bx <= p.x1) & (by >= p.y0) & (by <= p.y1)
        seg[inside] = TERRAIN_BASE + k
        labels[TERRAIN_BASE + k] = p.label
        if p.label not in terrain:
            terrain.append(p.label)
    for k, t in enumerate(things):
        uid = 10 + k
        labels[uid] = t.label
        d = (t.x - mx) / np.where(RAYS[..., 0] > 1e-6, RAYS[..., 0], np.nan)
        y = d * RAYS[..., 1]
        z = h_cam + d * RAYS[..., 2]
        hit = np.isfinite(d) & (d > 0) & (np.abs(y - t.y) <= t.w / 2) & (z >= 0) & (z <= t.h) & (d < depth)
        depth = np.where(hit, d, depth)
        seg = np.where(hit, uid, seg)
    visible, dets = [], []
    for k, t in enumerate(things):
        uid = 10 + k
        mask = seg == uid
        n = int(mask.sum())
        if n == 0:
            continue
        rows, cols = np.nonzero(mask)
        box = [int(cols.min()), int(rows.min()), int(cols.max()) + 1, int(rows.max()) + 1]
        if n >= min_pixels:
            visible.append({"id": uid, "label": t.label, "name": t.name, "box": box, "pixels": n})
            dets.append(
                Detection(t.label, tuple(float(b) for b in box), ground_xy=(t.x, t.y), index=len(dets))
            )
    rgb = np.full((224, 224, 3), 128, np.uint8)
    rgb[seg == -1] = (150, 190, 230)
    frame = Frame(
        rgb=rgb,
        depth=depth.astype(np.float32),
        pose=np.zeros(3),
        goal=np.asarray(goal, dtype=np.float64),
        instruction=instruction,
        step=step,
        sim={
            "segmentation": seg,
            "camera": dict(CAMERA),
            "instance_labels": labels,
            "visible_objects": visible,
            "constraint": constraint,
            "terrain_labels": terrain,
            "step": step,
        },
    )
    return frame, dets
