"""Separable Gaussian smoothing G_sigma * (.) of image-space maps (Section III-A)."""

from __future__ import annotations

import functools
import math

import cv2
import numpy as np
import torch
import torch.nn.functional as F

__all__ = ["gaussian_blur"]


@functools.lru_cache(maxsize=32)
def _kernel(sigma: float) -> torch.Tensor:
    # A cached tensor must not be an inference tensor: one built first inside the navigator's
    # `torch.inference_mode()` could not be used where autograd records (training) later.
    with torch.inference_mode(False):
        radius = max(1, math.ceil(3.0 * sigma))
        x = torch.arange(-radius, radius + 1, dtype=torch.float32)
        k = torch.exp(-0.5 * (x / sigma) ** 2)
        return k / k.sum()


def gaussian_blur(maps: torch.Tensor, sigma: float) -> torch.Tensor:
    """Blur maps (B, H, W) with an isotropic Gaussian of `sigma` pixels (reflect padding).

    The kernel is normalised, so values stay inside the input's [min, max]; `sigma < 1e-3`
    (including 0) returns the input unchanged.
    """
    if not math.isfinite(sigma):
        raise ValueError(f"sigma must be finite, got {sigma}")
    if sigma < 1e-3:  # a narrower kernel is a delta in float32
        return maps
    k = _kernel(float(sigma))
    r = (k.numel() - 1) // 2
    h, w = maps.shape[-2:]
    if maps.device.type == "cpu" and not maps.requires_grad and r < min(h, w):
        # Same kernel through OpenCV: ~10x faster than conv2d for one image on one core.
        src = maps.detach().to(torch.float32).contiguous().numpy()
        out = np.empty_like(src)
        for i in range(src.shape[0]):
            out[i] = cv2.sepFilter2D(src[i], -1, k.numpy(), k.numpy(), borderType=cv2.BORDER_REFLECT_101)
        return torch.from_numpy(out).to(maps.dtype)
    k = k.to(maps.dtype).to(maps.device)
    x = maps[:, None]
    # Reflect padding needs pad < size; fall back to replicate on tiny maps.
    mode = "reflect" if r < min(h, w) else "replicate"
    x = F.conv2d(F.pad(x, (r, r, 0, 0), mode=mode), k.view(1, 1, 1, -1))
    x = F.conv2d(F.pad(x, (0, 0, r, r), mode=mode), k.view(1, 1, -1, 1))
    return x[:, 0]
