"""Depth Anything V2, metric variant (transformers), as the monocular depth estimator.

A robot without a depth sensor gets its ground points (box bottom + depth) from this. Only
metric checkpoints are accepted: the relative ones predict unscaled disparity, which is not
metres and would put every obstacle at the wrong distance.
"""

from __future__ import annotations

import logging
import os

import numpy as np
import torch
import torch.nn.functional as F
from PIL import Image

from recast_policy.grounding._hub import load_pretrained, resolve_device
from recast_policy.grounding.base import check_frame
from recast_policy.perception import Frame

__all__ = ["DEFAULT_DEPTH_ANYTHING", "DepthAnythingEstimator"]

logger = logging.getLogger(__name__)

#: Depth Anything V2 small, metric head trained indoors (max depth 20 m); use the
#: "...-Metric-Outdoor-..." checkpoints (80 m) outdoors.
DEFAULT_DEPTH_ANYTHING = "depth-anything/Depth-Anything-V2-Metric-Indoor-Small-hf"


class DepthAnythingEstimator:
    """Metric depth (m) along the optical axis from Depth Anything V2.

    Args:
        model: a local folder (model + image processor) or a hub id of a metric checkpoint.
        device: "cpu", "cuda", ... (None: CUDA when available).
        dtype: model dtype.
        scale: multiplies the prediction (a per-camera calibration factor; 1: none).

    Raises:
        ValueError: the checkpoint is a relative-depth one.
        FileNotFoundError / OSError: the model cannot be loaded.
    """

    def __init__(
        self,
        model: str | os.PathLike = DEFAULT_DEPTH_ANYTHING,
        device: str | torch.device | None = None,
        dtype: torch.dtype = torch.float32,
        scale: float = 1.0,
    ):
        from transformers import AutoImageProcessor, DepthAnythingForDepthEstimation

        if not (np.isfinite(scale) and scale > 0):
            raise ValueError(f"scale must be finite and > 0, got {scale}")
        self.device = resolve_device(device)
        self.dtype = dtype
        self.scale = float(scale)
        self.processor = load_pretrained(
            AutoImageProcessor.from_pretrained, model, "Depth Anything processor"
        )
        net = load_pretrained(DepthAnythingForDepthEstimation.from_pretrained, model, "Depth Anything model")
        kind = getattr(net.config, "depth_estimation_type", "relative")
        if kind != "metric":
            raise ValueError(
                f"Depth Anything checkpoint {model!s} predicts {kind!r} depth, not metres; "
                "use a metric one (e.g. depth-anything/Depth-Anything-V2-Metric-Indoor-Small-hf)"
            )
        self.model = net.to(device=self.device, dtype=dtype).eval()
        self.max_depth = float(net.config.max_depth)
        logger.info(
            "Depth Anything loaded from %s on %s (max depth %.0f m)", model, self.device, self.max_depth
        )

    def depth(self, frame: Frame) -> np.ndarray:
        """(H, W) float32 metres in [0, max_depth * scale], resized to the frame."""
        h, w = check_frame(frame)
        pix = self.processor(images=Image.fromarray(np.asarray(frame.rgb)), return_tensors="pt")[
            "pixel_values"
        ]
        with torch.inference_mode():
            pred = self.model(pixel_values=pix.to(device=self.device, dtype=self.dtype)).predicted_depth
        pred = pred.reshape(1, 1, *pred.shape[-2:]).float()
        d = F.interpolate(pred, size=(h, w), mode="bilinear", align_corners=False)[0, 0].cpu().numpy()
        d = np.clip(d * self.scale, 0.0, self.max_depth * self.scale).astype(np.float32)
        d[~np.isfinite(d)] = np.nan
        return d

    def save_pretrained(self, path: str | os.PathLike) -> None:
        """Write model and image processor to a folder `DepthAnythingEstimator(path)` loads."""
        self.model.save_pretrained(path)
        self.processor.save_pretrained(path)
