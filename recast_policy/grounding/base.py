"""The three grounding interfaces and what every backend shares.

* `Segmenter.segment(frame, labels) -> (C, H, W)` float32 per-label probabilities P_c in [0, 1]
  (Eq. 1 takes their argmax), one map per requested label, in order.
* `Detector.detect(frame, labels) -> list[Detection]`: boxes in frame pixels with scores in
  [0, 1], ground points from the box bottom and the frame's depth, `index` 0..n-1 in the
  set-of-marks order (left to right by box centre).
* `DepthEstimator.depth(frame) -> (H, W)` float32 metric depth, metres (NaN: unknown).

Backends: `sim` (reads `frame.sim`, class level from the label text) and the transformers
models (CLIPSeg, OWLv2, Depth Anything V2); `make_segmenter` and friends pick one by name.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import numpy as np

from recast_policy.grounding.labels import SAFETY_VOCABULARY, normalize_label
from recast_policy.perception import Detection, Frame

__all__ = ["DepthEstimator", "Detector", "Segmenter", "check_frame", "finalize_detections", "with_depth"]

logger = logging.getLogger(__name__)


@runtime_checkable
class Segmenter(Protocol):
    """Text-conditioned segmentation: surfaces and objects named by the judge -> P_c."""

    def segment(self, frame: Frame, labels: Sequence[str]) -> np.ndarray:
        """(C, H, W) float32 in [0, 1], C = len(labels); (0, H, W) for no labels."""
        ...


@runtime_checkable
class Detector(Protocol):
    """Open-vocabulary detection: label texts -> boxes, scores and ground points."""

    def detect(self, frame: Frame, labels: Sequence[str]) -> list[Detection]:
        """Detections with `index` 0..n-1; [] for no labels or nothing found."""
        ...


@runtime_checkable
class DepthEstimator(Protocol):
    """Monocular (or sensor) metric depth."""

    def depth(self, frame: Frame) -> np.ndarray:
        """(H, W) float32 depth along the optical axis in metres; NaN where unknown."""
        ...


def check_frame(frame: Frame) -> tuple[int, int]:
    """Validate the image fields every backend reads; return (H, W).

    Raises:
        TypeError: `frame` is not a `Frame`.
        ValueError: rgb is not (H, W, 3) uint8, or depth is not (H, W).
    """
    if not isinstance(frame, Frame):
        raise TypeError(f"frame must be a recast_policy.perception.Frame, got {type(frame).__name__}")
    rgb = np.asarray(frame.rgb)
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise ValueError(f"frame.rgb must be (H, W, 3) uint8, got {rgb.shape} {rgb.dtype}")
    h, w = rgb.shape[:2]
    if h < 1 or w < 1:
        raise ValueError(f"frame.rgb must be non-empty, got {rgb.shape}")
    if np.shape(frame.depth) != (h, w):
        raise ValueError(f"frame.depth must be {(h, w)} like rgb, got {np.shape(frame.depth)}")
    return h, w


def with_depth(frame: Frame, estimator: DepthEstimator) -> Frame:
    """A copy of `frame` whose depth is `estimator`'s (for a robot without a depth sensor:
    the detector's ground points then come from the estimated metric depth)."""
    h, w = check_frame(frame)
    d = np.asarray(estimator.depth(frame), dtype=np.float32)
    if d.shape != (h, w):
        raise ValueError(f"the depth estimator returned {d.shape}, expected {(h, w)}")
    return dataclasses.replace(frame, depth=d)


def finalize_detections(
    labels: Sequence[str],
    boxes: np.ndarray,
    scores: np.ndarray,
    ground_xy: np.ndarray,
    valid: np.ndarray,
    max_detections: int,
    *,
    priority: np.ndarray | None = None,
    safety: Sequence[str] = SAFETY_VOCABULARY,
) -> list[Detection]:
    """Cap, order and number raw detections.

    When more than `max_detections` are found, the safety vocabulary's are kept first (a
    person is never dropped for a chair), then the highest `priority` (default: score). The
    kept ones are numbered left to right by box centre (then top to bottom): a stable,
    readable set-of-marks order for the VLM.

    Args:
        labels: (N,) label text per detection (the query text that found it).
        boxes: (N, 4) pixel boxes; scores: (N,) in [0, 1]; ground_xy: (N, 2); valid: (N,).
        max_detections: cap (>= 0).
        priority: (N,) tie-break for the cap, larger first.
    """
    n = len(labels)
    if max_detections < 0:
        raise ValueError(f"max_detections must be >= 0, got {max_detections}")
    if n == 0:
        return []
    keep = np.arange(n)
    if n > max_detections:
        safe = {normalize_label(s) for s in safety}
        is_safe = np.array([normalize_label(lab) in safe for lab in labels])
        pr = np.asarray(scores if priority is None else priority, dtype=np.float64)
        order = np.lexsort((pr * -1.0, ~is_safe))
        keep = np.sort(order[:max_detections])
        logger.warning("found %d detections, keeping %d (max_detections)", n, max_detections)
    uc = 0.5 * (boxes[keep, 0] + boxes[keep, 2])
    vc = 0.5 * (boxes[keep, 1] + boxes[keep, 3])
    keep = keep[np.lexsort((vc, uc))]
    out = []
    for i, k in enumerate(keep.tolist()):
        g = (float(ground_xy[k, 0]), float(ground_xy[k, 1])) if valid[k] else None
        b = boxes[k]
        out.append(
            Detection(
                label=labels[k],
                box=(float(b[0]), float(b[1]), float(b[2]), float(b[3])),
                score=float(np.clip(scores[k], 0.0, 1.0)),
                ground_xy=g,
                index=i,
            )
        )
    return out
