"""Terrain traversability cost map M^T (Eq. 1)."""

from __future__ import annotations

import torch

from recast_policy.acmap._checks import check_finite, check_shape
from recast_policy.acmap.smoothing import gaussian_blur

__all__ = ["terrain_map"]


def terrain_map(
    probs: torch.Tensor,
    scores: torch.Tensor,
    label_mask: torch.Tensor | None = None,
    *,
    sigma: float = 3.0,
    unlabelled_score: float = 0.0,
    min_prob: float = 0.0,
) -> torch.Tensor:
    """M^T = G_sigma * s_{c*}, c* = argmax_c P_c  (Eq. 1).

    Args:
        probs: (B, C, H, W) per-label segmentation probabilities P_c.
        scores: (B, C) traversability s_c of each label, in [0, 1].
        label_mask: (B, C) bool, False for padding labels (default: all valid).
        sigma: Gaussian smoothing in pixels.
        unlabelled_score: M^T of a sample with no valid label at all (C = 0 or all masked);
            the conservative default 0 makes unknown ground unsafe.
        min_prob: a pixel whose most probable label has P_c below this is claimed by no
            surface (a wall, a shelf, the sky) and gets `unlabelled_score` too. 0 is Eq. 1 to
            the letter (every pixel takes its argmax label, however unlikely); the config's
            default 0.5 keeps the argmax's score from leaking onto what is not ground.

    Returns:
        (B, H, W) in [0, 1]. Lowering any s_c never raises any pixel (argmax is fixed by
        P_c, the blur has non-negative weights).
    """
    check_shape(probs, "probs", 4)
    check_shape(scores, "scores", 2)
    b, c, h, w = probs.shape
    if scores.shape != (b, c):
        raise ValueError(f"scores must have shape {(b, c)} to match probs, got {tuple(scores.shape)}")
    check_finite(probs, "probs")
    check_finite(scores, "scores")
    if bool(((scores < 0) | (scores > 1)).any()):
        raise ValueError("scores must lie in [0, 1]")
    if label_mask is None:
        label_mask = torch.ones(b, c, dtype=torch.bool)
    elif label_mask.shape != (b, c):
        raise ValueError(f"label_mask must have shape {(b, c)}, got {tuple(label_mask.shape)}")
    if not 0.0 <= unlabelled_score <= 1.0:
        raise ValueError(f"unlabelled_score must be in [0, 1], got {unlabelled_score}")

    out = torch.full((b, h, w), float(unlabelled_score), dtype=torch.float32)
    if c > 0:
        # argmax_c P_c over valid labels, carrying s_{c*} along; a loop over the few labels is
        # several times faster on a CPU than argmax over a strided channel axis.
        s = scores.to(torch.float32)
        best = torch.full((b, h, w), float("-inf"), dtype=probs.dtype)
        picked = out.clone()
        for ci in range(c):
            pc = torch.where(label_mask[:, ci, None, None], probs[:, ci], float("-inf"))
            better = pc > best
            best = torch.maximum(best, pc)
            picked = torch.where(better, s[:, ci, None, None], picked)
        out = torch.where(best >= min_prob, picked, out) if min_prob > 0 else picked
    return gaussian_blur(out, sigma).clamp_(0.0, 1.0)
