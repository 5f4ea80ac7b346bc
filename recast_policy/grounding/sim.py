"""Simulator grounding backends: class-level answers from the env's segmentation and depth.

They stand in for CLIPSeg, OWLv2 and Depth Anything (DESIGN.md "What cannot run here") and
read only `frame.sim` (`segmentation`: (H, W) instance ids, -1 sky; `instance_labels`:
id -> label text; `terrain_labels`; `camera`) and `frame.depth`. A query reaches the pixels
through its *text*, as an open-vocabulary model's would: it matches every instance whose
label normalises to the same class (`normalize_label`), never a privileged instance id.
Instance ids only separate one chair from the next, as a detector's per-instance boxes do.

Everything is vectorised over the segmentation with lookup tables (no per-pixel Python), so
segment + detect on a 224x224 frame takes about a millisecond on one core.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import torch

from recast_policy.acmap.config import CameraConfig
from recast_policy.acmap.smoothing import gaussian_blur
from recast_policy.grounding.base import check_frame, finalize_detections
from recast_policy.grounding.geometry import box_ground_points, camera_for_frame
from recast_policy.grounding.labels import check_labels, normalize_label
from recast_policy.perception import Detection, Frame

__all__ = ["SimDepthEstimator", "SimDetector", "SimSegmenter"]

logger = logging.getLogger(__name__)


def _sim_data(frame: Frame, h: int, w: int) -> tuple[np.ndarray, list[tuple[int, str]]]:
    sim = frame.sim
    if "segmentation" not in sim or "instance_labels" not in sim:
        raise ValueError(
            "the sim grounding backends need frame.sim['segmentation'] and frame.sim['instance_labels'] "
            "(a simulator frame); on a real robot use the 'clipseg' / 'owlv2' backends"
        )
    seg = np.asarray(sim["segmentation"])
    if seg.shape != (h, w):
        raise ValueError(f"frame.sim['segmentation'] must be {(h, w)} like rgb, got {seg.shape}")
    if not np.issubdtype(seg.dtype, np.integer):
        raise ValueError(f"frame.sim['segmentation'] must hold integer instance ids, got {seg.dtype}")
    inst: Mapping[Any, str] = sim["instance_labels"]
    items = []
    for k, v in inst.items():
        i = int(k)  # JSON round trips turn the keys into strings
        if i >= 0:
            items.append((i, str(v)))
    return seg, items


def _lookup(seg: np.ndarray, ids: list[int], values: np.ndarray, fill: int, max_key: int) -> np.ndarray:
    """Map every pixel's instance id through a table: `values` for `ids`, `fill` elsewhere.

    The table has one spare last entry, so id -1 (sky) indexes it through numpy's negative
    indexing without a shifted copy of the segmentation.
    """
    lo, hi = int(seg.min()), int(seg.max())
    if lo < -1:
        raise ValueError(f"frame.sim['segmentation'] holds id {lo}; ids must be >= -1 (-1: sky)")
    dtype = np.int16 if len(values) < 2**15 - 1 else np.int32
    lut = np.full(max(hi, max_key, 0) + 2, fill, dtype=dtype)
    if ids:
        lut[np.asarray(ids, dtype=np.int64)] = values
    return lut[seg]


def _classes(labels: Sequence[str]) -> tuple[list[str], dict[str, int], np.ndarray]:
    """Distinct classes of the queries: (keys, key -> class index, query -> class index)."""
    keys = [normalize_label(lab) for lab in labels]
    uniq = list(dict.fromkeys(keys))
    index = {k: i for i, k in enumerate(uniq)}
    return uniq, index, np.array([index[k] for k in keys], dtype=np.int64)


class SimSegmenter:
    """P_c = 1 on pixels whose instance's label text matches label c, 0 elsewhere.

    Args:
        edge_sigma_px: optional Gaussian softening of the mask edges, pixels (0: crisp).
            A real CLIPSeg's masks are soft; a sigma of 2-3 px mimics that.
    """

    def __init__(self, edge_sigma_px: float = 0.0):
        if not edge_sigma_px >= 0.0:
            raise ValueError(f"edge_sigma_px must be >= 0, got {edge_sigma_px}")
        self.edge_sigma_px = float(edge_sigma_px)

    def segment(self, frame: Frame, labels: Sequence[str]) -> np.ndarray:
        """(C, H, W) float32 in [0, 1]; a label that names nothing in view gives zeros."""
        h, w = check_frame(frame)
        labels = check_labels(labels)
        if not labels:
            return np.zeros((0, h, w), np.float32)
        seg, items = _sim_data(frame, h, w)
        uniq, index, q2u = _classes(labels)
        ids = [i for i, lab in items if normalize_label(lab) in index]
        cls = np.array([index[normalize_label(lab)] for i, lab in items if normalize_label(lab) in index])
        u = len(uniq)
        cmap = _lookup(seg, ids, cls, u, max((i for i, _ in items), default=0))
        probs = (cmap[None] == np.arange(u, dtype=cmap.dtype)[:, None, None]).astype(np.float32)
        if self.edge_sigma_px > 0:
            probs = np.clip(gaussian_blur(torch.from_numpy(probs), self.edge_sigma_px).numpy(), 0.0, 1.0)
        return probs if u == len(labels) else probs[q2u]


class SimDetector:
    """Per-instance boxes of every instance whose label text matches a query.

    Args:
        min_pixels: an instance is detected only with at least this many mask pixels
            (DESIGN.md "Object identity"; 30 like the env's `visible_objects`).
        max_detections: cap on the detections of one frame (safety classes are kept first).
        detect_surfaces: also box instances whose label is one of the frame's
            `terrain_labels` (the ground, a rug, a wet floor). Off by default: surfaces are the
            segmenter's business, and a box around the whole floor has no useful ground point.
        camera: camera model for the ground points; default: the frame's `sim["camera"]`.
        score: the confidence given to every detection, in [0, 1].
        max_depth: depths beyond this (m) are unusable for ground points (None: no limit).
    """

    def __init__(
        self,
        min_pixels: int = 30,
        max_detections: int = 100,
        detect_surfaces: bool = False,
        camera: CameraConfig | None = None,
        score: float = 1.0,
        max_depth: float | None = None,
    ):
        if min_pixels < 1:
            raise ValueError(f"min_pixels must be >= 1, got {min_pixels}")
        if max_detections < 0:
            raise ValueError(f"max_detections must be >= 0, got {max_detections}")
        if not 0.0 <= score <= 1.0:
            raise ValueError(f"score must lie in [0, 1], got {score}")
        self.min_pixels = int(min_pixels)
        self.max_detections = int(max_detections)
        self.detect_surfaces = bool(detect_surfaces)
        self.camera = camera
        self.score = float(score)
        self.max_depth = max_depth

    def detect(self, frame: Frame, labels: Sequence[str]) -> list[Detection]:
        """Detections labelled with the query text that found them, `index` 0..n-1."""
        h, w = check_frame(frame)
        labels = check_labels(labels)
        if not labels:
            return []
        seg, items = _sim_data(frame, h, w)
        _, index, q2u = _classes(labels)
        query_of_class = {int(c): labels[q] for q, c in reversed(list(enumerate(q2u.tolist())))}
        surfaces = set()
        if not self.detect_surfaces:
            surfaces = {normalize_label(t) for t in frame.sim.get("terrain_labels", ()) or ()}
        ids, cls = [], []
        for i, lab in items:
            key = normalize_label(lab)
            if key in index and key not in surfaces:
                ids.append(i)
                cls.append(index[key])
        if not ids:
            return []
        k = len(ids)
        comp = _lookup(seg, ids, np.arange(k), -1, max(i for i, _ in items))
        flat = comp.reshape(-1)
        sel = np.flatnonzero(flat >= 0)
        if sel.size == 0:
            return []
        ks = flat[sel].astype(np.intp)
        counts = np.bincount(ks, minlength=k)
        good = counts >= self.min_pixels
        if not good.any():
            return []
        # Box extents from row / column occupancy: two scatter writes, no per-instance loop.
        rows, cols = np.divmod(sel, w)
        occ_r = np.zeros((k, h), dtype=bool)
        occ_c = np.zeros((k, w), dtype=bool)
        occ_r[ks, rows] = True
        occ_c[ks, cols] = True
        occ_r, occ_c = occ_r[good], occ_c[good]
        v0 = occ_r.argmax(axis=1)
        v1 = h - occ_r[:, ::-1].argmax(axis=1)
        u0 = occ_c.argmax(axis=1)
        u1 = w - occ_c[:, ::-1].argmax(axis=1)
        boxes = np.stack([u0, v0, u1, v1], axis=1).astype(np.float64)
        cam = camera_for_frame(self.camera, frame.sim, h, w)
        xy, valid = box_ground_points(boxes, frame.depth, cam, max_depth=self.max_depth)
        det_labels = [query_of_class[c] for c, g in zip(cls, good, strict=True) if g]
        scores = np.full(len(det_labels), self.score)
        return finalize_detections(
            det_labels, boxes, scores, xy, valid, self.max_detections, priority=counts[good].astype(float)
        )


class SimDepthEstimator:
    """The simulator's depth buffer as the 'estimated' metric depth.

    Args:
        max_depth: depths at or beyond this (m) become NaN (no return), e.g. the renderer's far
            plane, where the sky is; None keeps them.
    """

    def __init__(self, max_depth: float | None = None):
        if max_depth is not None and not max_depth > 0:
            raise ValueError(f"max_depth must be > 0 or None, got {max_depth}")
        self.max_depth = max_depth

    def depth(self, frame: Frame) -> np.ndarray:
        """(H, W) float32 metres; non-finite or non-positive depths become NaN."""
        check_frame(frame)
        d = np.array(frame.depth, dtype=np.float32, copy=True)
        bad = ~np.isfinite(d) | (d <= 0)
        if self.max_depth is not None:
            bad |= d >= self.max_depth
        d[bad] = np.nan
        return d
