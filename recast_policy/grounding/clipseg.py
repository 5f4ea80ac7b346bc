"""CLIPSeg (transformers) as the text-conditioned segmenter of M^T (Section III-A, Eq. 1).

One forward pass per label (CLIPSeg conditions the whole decoder on one text), batched;
the image is preprocessed once per frame. Logits are resized bilinearly to the frame and
passed through a sigmoid, so P_c in [0, 1] is per-label independent, as the paper's argmax
over c in Eq. 1 expects.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Sequence

import numpy as np
import torch
import torch.nn.functional as F
from PIL import Image

from recast_policy.grounding._hub import load_pretrained, resolve_device
from recast_policy.grounding.base import check_frame
from recast_policy.grounding.labels import check_labels
from recast_policy.perception import Frame

__all__ = ["DEFAULT_CLIPSEG", "ClipSegSegmenter"]

logger = logging.getLogger(__name__)

#: The public CLIPSeg checkpoint the paper's segmenter corresponds to.
DEFAULT_CLIPSEG = "CIDAS/clipseg-rd64-refined"


class ClipSegSegmenter:
    """Per-label probability maps from CLIPSeg.

    Args:
        model: a local folder (model + processor, as `save_pretrained` writes) or a hub id.
        device: "cpu", "cuda", ... (None: CUDA when available).
        dtype: model dtype (float16 halves GPU memory; outputs are float32 either way).
        batch_size: labels per forward pass.
        prompt_template: how a label becomes the text prompt, e.g. "a photo of {}".

    Raises:
        FileNotFoundError / OSError: the model cannot be loaded (see `load_pretrained`).
    """

    def __init__(
        self,
        model: str | os.PathLike = DEFAULT_CLIPSEG,
        device: str | torch.device | None = None,
        dtype: torch.dtype = torch.float32,
        batch_size: int = 8,
        prompt_template: str = "{}",
    ):
        from transformers import CLIPSegForImageSegmentation, CLIPSegProcessor

        if batch_size < 1:
            raise ValueError(f"batch_size must be >= 1, got {batch_size}")
        if "{}" not in prompt_template:
            raise ValueError(f"prompt_template must contain '{{}}', got {prompt_template!r}")
        self.device = resolve_device(device)
        self.dtype = dtype
        self.batch_size = int(batch_size)
        self.prompt_template = prompt_template
        self.processor = load_pretrained(CLIPSegProcessor.from_pretrained, model, "CLIPSeg processor")
        net = load_pretrained(CLIPSegForImageSegmentation.from_pretrained, model, "CLIPSeg model")
        self.model = net.to(device=self.device, dtype=dtype).eval()
        self.max_text_len = int(self.model.config.text_config.max_position_embeddings)
        logger.info("CLIPSeg loaded from %s on %s", model, self.device)

    def segment(self, frame: Frame, labels: Sequence[str]) -> np.ndarray:
        """(C, H, W) float32 in [0, 1], one sigmoid map per label, at the frame's size."""
        h, w = check_frame(frame)
        labels = check_labels(labels)
        if not labels:
            return np.zeros((0, h, w), np.float32)
        pix = self.processor.image_processor(
            images=Image.fromarray(np.asarray(frame.rgb)), return_tensors="pt"
        )
        pix = pix["pixel_values"].to(device=self.device, dtype=self.dtype)
        maps = []
        for s in range(0, len(labels), self.batch_size):
            chunk = [self.prompt_template.format(lab) for lab in labels[s : s + self.batch_size]]
            tok = self.processor.tokenizer(
                chunk, padding=True, truncation=True, max_length=self.max_text_len, return_tensors="pt"
            )
            with torch.inference_mode():
                logits = self.model(
                    input_ids=tok["input_ids"].to(self.device),
                    attention_mask=tok["attention_mask"].to(self.device),
                    pixel_values=pix.expand(len(chunk), -1, -1, -1),
                ).logits
            logits = logits.reshape(len(chunk), 1, *logits.shape[-2:]).float()
            up = F.interpolate(logits, size=(h, w), mode="bilinear", align_corners=False)[:, 0]
            maps.append(torch.sigmoid(up).cpu())
        probs = torch.cat(maps).numpy()
        return np.clip(np.nan_to_num(probs, nan=0.0), 0.0, 1.0).astype(np.float32, copy=False)

    def save_pretrained(self, path: str | os.PathLike) -> None:
        """Write model and processor to a folder that `ClipSegSegmenter(path)` loads offline."""
        self.model.save_pretrained(path)
        self.processor.save_pretrained(path)
