"""Helpers of the grounding tests: synthetic simulator frames."""

from __future__ import annotations

import numpy as np

from recast_policy.perception import Frame


def make_frame(
    seg: np.ndarray,
    labels: dict,
    depth: np.ndarray | None = None,
    rgb: np.ndarray | None = None,
    **sim,
) -> Frame:
    """A synthetic simulator frame from a segmentation and its id -> label dict."""
    h, w = seg.shape
    return Frame(
        rgb=np.zeros((h, w, 3), np.uint8) if rgb is None else rgb,
        depth=np.full((h, w), 3.0, np.float32) if depth is None else depth,
        pose=np.zeros(3),
        goal=np.array([5.0, 0.0]),
        sim={"segmentation": seg, "instance_labels": labels, **sim},
    )
