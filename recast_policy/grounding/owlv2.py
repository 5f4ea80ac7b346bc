"""OWLv2 (transformers) as the open-vocabulary detector of M^C and the set-of-marks boxes.

The paper uses YOLO-World; OWLv2 is the transformers-native open-vocabulary detector with the
same interface (label texts in, scored boxes out). YOLO-World stays an optional extra outside
the default install (DESIGN.md "What cannot run here").

OWLv2's processor pads the image to a square at the bottom/right before resizing, so its
normalised boxes are relative to the padded square: they are scaled by max(H, W) and clipped
to the frame. One box per patch comes out, so per-class non-maximum suppression follows the
score threshold.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Sequence

import numpy as np
import torch
from PIL import Image

from recast_policy.acmap.config import CameraConfig
from recast_policy.grounding._hub import load_pretrained, resolve_device
from recast_policy.grounding.base import check_frame, finalize_detections
from recast_policy.grounding.geometry import box_ground_points, camera_for_frame
from recast_policy.grounding.labels import check_labels
from recast_policy.perception import Detection, Frame

__all__ = ["DEFAULT_OWLV2", "Owlv2Detector"]

logger = logging.getLogger(__name__)

#: The public OWLv2 checkpoint used by default.
DEFAULT_OWLV2 = "google/owlv2-base-patch16-ensemble"


class Owlv2Detector:
    """Boxes, scores and ground points from OWLv2.

    Args:
        model: a local folder (model + processor) or a hub id.
        device: "cpu", "cuda", ... (None: CUDA when available).
        dtype: model dtype.
        score_threshold: keep boxes whose sigmoid class score exceeds this, in [0, 1).
        nms_iou: IoU above which a lower-scored box of the same label is suppressed, in (0, 1].
        max_detections: cap per frame (the safety vocabulary is kept first).
        camera: camera for the ground points (default: the frame's `sim["camera"]`, else the
            default camera at the frame's size).
        prompt_template: how a label becomes a text query.
        max_depth: depths beyond this (m) are unusable for ground points.
    """

    def __init__(
        self,
        model: str | os.PathLike = DEFAULT_OWLV2,
        device: str | torch.device | None = None,
        dtype: torch.dtype = torch.float32,
        score_threshold: float = 0.1,
        nms_iou: float = 0.3,
        max_detections: int = 100,
        camera: CameraConfig | None = None,
        prompt_template: str = "a photo of a {}",
        max_depth: float | None = None,
    ):
        from transformers import Owlv2ForObjectDetection, Owlv2Processor

        if not 0.0 <= score_threshold < 1.0:
            raise ValueError(f"score_threshold must lie in [0, 1), got {score_threshold}")
        if not 0.0 < nms_iou <= 1.0:
            raise ValueError(f"nms_iou must lie in (0, 1], got {nms_iou}")
        if max_detections < 0:
            raise ValueError(f"max_detections must be >= 0, got {max_detections}")
        if "{}" not in prompt_template:
            raise ValueError(f"prompt_template must contain '{{}}', got {prompt_template!r}")
        self.device = resolve_device(device)
        self.dtype = dtype
        self.score_threshold = float(score_threshold)
        self.nms_iou = float(nms_iou)
        self.max_detections = int(max_detections)
        self.camera = camera
        self.prompt_template = prompt_template
        self.max_depth = max_depth
        self.processor = load_pretrained(Owlv2Processor.from_pretrained, model, "OWLv2 processor")
        net = load_pretrained(Owlv2ForObjectDetection.from_pretrained, model, "OWLv2 model")
        self.model = net.to(device=self.device, dtype=dtype).eval()
        self.max_text_len = int(self.model.config.text_config.max_position_embeddings)
        logger.info("OWLv2 loaded from %s on %s", model, self.device)

    def detect(self, frame: Frame, labels: Sequence[str]) -> list[Detection]:
        """Detections labelled with the query text, `index` 0..n-1 left to right."""
        from torchvision.ops import batched_nms

        h, w = check_frame(frame)
        labels = check_labels(labels)
        if not labels:
            return []
        pix = self.processor.image_processor(
            images=Image.fromarray(np.asarray(frame.rgb)), return_tensors="pt"
        )
        tok = self.processor.tokenizer(
            [self.prompt_template.format(lab) for lab in labels],
            padding="max_length",
            truncation=True,
            max_length=self.max_text_len,
            return_tensors="pt",
        )
        with torch.inference_mode():
            out = self.model(
                input_ids=tok["input_ids"].to(self.device),
                attention_mask=tok["attention_mask"].to(self.device),
                pixel_values=pix["pixel_values"].to(device=self.device, dtype=self.dtype),
            )
        out.logits = out.logits.float()
        out.pred_boxes = out.pred_boxes.float()
        side = max(h, w)  # boxes are relative to the bottom/right-padded square
        res = self.processor.post_process_grounded_object_detection(
            out, threshold=self.score_threshold, target_sizes=[(side, side)]
        )[0]
        boxes, scores, cls = res["boxes"].float().cpu(), res["scores"].float().cpu(), res["labels"].cpu()
        if boxes.numel() == 0:
            return []
        boxes[:, 0::2] = boxes[:, 0::2].clamp(0.0, float(w))
        boxes[:, 1::2] = boxes[:, 1::2].clamp(0.0, float(h))
        ok = torch.isfinite(boxes).all(1) & torch.isfinite(scores)
        ok &= (boxes[:, 2] - boxes[:, 0] >= 1.0) & (boxes[:, 3] - boxes[:, 1] >= 1.0)
        boxes, scores, cls = boxes[ok], scores[ok], cls[ok]
        keep = batched_nms(boxes, scores, cls, self.nms_iou)
        boxes, scores, cls = boxes[keep].numpy().astype(np.float64), scores[keep].numpy(), cls[keep].tolist()
        cam = camera_for_frame(self.camera, frame.sim, h, w)
        xy, valid = box_ground_points(boxes, frame.depth, cam, max_depth=self.max_depth)
        return finalize_detections([labels[c] for c in cls], boxes, scores, xy, valid, self.max_detections)

    def save_pretrained(self, path: str | os.PathLike) -> None:
        """Write model and processor to a folder that `Owlv2Detector(path)` loads offline."""
        self.model.save_pretrained(path)
        self.processor.save_pretrained(path)
