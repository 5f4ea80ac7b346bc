"""Set-of-marks images for the VLM: numbered boxes, heading zones, and image encoding.

The VLM sees the frame with each detection's box and its number drawn on it and answers by
number (DESIGN.md "Object identity"). Frames are upscaled before drawing so that numbers stay
legible on a 224 px camera image.
"""

from __future__ import annotations

import base64
import logging
import math
from collections.abc import Sequence

import cv2
import numpy as np

from recast_policy.judge.answer import NUM_ZONES
from recast_policy.judge.vocabulary import SAFETY_LABELS, normalize_label
from recast_policy.perception import Detection

__all__ = ["MAX_MARKS", "draw_marks", "draw_zones", "encode_image", "select_marks"]

log = logging.getLogger(__name__)

#: Most numbered boxes drawn on one image: beyond a few dozen, marks hide the scene.
MAX_MARKS = 40
_PALETTE = [(230, 25, 75), (60, 180, 75), (255, 225, 25), (0, 130, 200), (245, 130, 48), (145, 30, 180)]


def _box_ok(box: Sequence[float]) -> bool:
    return len(box) == 4 and all(isinstance(v, int | float) and math.isfinite(v) for v in box)


def select_marks(detections: Sequence[Detection], max_marks: int = MAX_MARKS) -> list[int]:
    """Indices of the detections that get a mark, ascending: at most `max_marks`, safety
    labels (person) first, then the largest boxes; detections with a non-finite box never do.
    A detection without a mark gets no verdict (the converter's default applies)."""
    ok = [k for k, d in enumerate(detections) if _box_ok(d.box)]
    if len(ok) <= max_marks:
        return ok

    def rank(k: int) -> tuple[bool, float]:
        u0, v0, u1, v1 = detections[k].box
        area = max(0.0, u1 - u0) * max(0.0, v1 - v0)
        return (normalize_label(detections[k].label) not in SAFETY_LABELS, -area)

    keep = sorted(sorted(ok, key=rank)[: max(0, max_marks)])
    log.warning("%d detections; marking only %d (people first, then the largest)", len(ok), len(keep))
    return keep


def _upscale(rgb: np.ndarray, size: int) -> tuple[np.ndarray, float]:
    h, w = rgb.shape[:2]
    scale = max(1.0, size / max(h, w, 1))
    if scale > 1.0:
        rgb = cv2.resize(rgb, (round(w * scale), round(h * scale)), interpolation=cv2.INTER_LINEAR)
    return np.ascontiguousarray(rgb, dtype=np.uint8), scale


def draw_marks(
    rgb: np.ndarray, detections: Sequence[Detection], marks: Sequence[int], size: int = 448
) -> np.ndarray:
    """The frame (upscaled so its long side is >= `size`) with numbered boxes for `marks`.

    Returns an (H', W', 3) uint8 RGB image; the input is not modified.
    """
    img, scale = _upscale(np.asarray(rgb), size)
    h, w = img.shape[:2]
    thick = max(1, round(scale))
    for k in marks:
        if not _box_ok(detections[k].box):
            continue
        u0, v0, u1, v1 = (float(np.clip(c * scale, -1, 1e6)) for c in detections[k].box)
        p0 = (int(np.clip(u0, 0, w - 1)), int(np.clip(v0, 0, h - 1)))
        p1 = (int(np.clip(u1, 0, w - 1)), int(np.clip(v1, 0, h - 1)))
        color = _PALETTE[k % len(_PALETTE)]
        cv2.rectangle(img, p0, p1, color, thick)
        text = str(k)
        fs = 0.45 * thick
        (tw, th), base = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, fs, thick)
        x = min(max(p0[0], 0), max(0, w - tw - 4))
        y = min(max(p0[1], th + 4), h - 1)
        cv2.rectangle(img, (x, y - th - 4), (x + tw + 4, y + base - 2), color, -1)
        cv2.putText(
            img, text, (x + 2, y - 2), cv2.FONT_HERSHEY_SIMPLEX, fs, (255, 255, 255), thick, cv2.LINE_AA
        )
    return img


def draw_zones(rgb: np.ndarray, zones: int = NUM_ZONES, size: int = 448) -> np.ndarray:
    """The frame (upscaled) with `zones` equal vertical zones outlined and numbered 0..zones-1
    from the left, for the heading query."""
    img, scale = _upscale(np.asarray(rgb), size)
    h, w = img.shape[:2]
    thick = max(1, round(scale))
    for z in range(1, zones):
        u = round(z * w / zones)
        cv2.line(img, (u, 0), (u, h - 1), (255, 255, 255), thick)
    for z in range(zones):
        u = round((z + 0.5) * w / zones) - 6 * thick
        cv2.putText(
            img,
            str(z),
            (u, 18 * thick),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.5 * thick,
            (255, 255, 0),
            thick,
            cv2.LINE_AA,
        )
    return img


def encode_image(rgb: np.ndarray, fmt: str = "jpeg", quality: int = 90) -> str:
    """An RGB uint8 image as a `data:` URL (base64 JPEG or PNG) for an image_url message part.

    Raises:
        ValueError: unknown format or an image OpenCV cannot encode.
    """
    fmt = fmt.lower()
    if fmt not in ("jpeg", "jpg", "png"):
        raise ValueError(f"image format must be 'jpeg' or 'png', got {fmt!r}")
    arr = np.asarray(rgb)
    if arr.ndim != 3 or arr.shape[2] != 3 or arr.size == 0:
        raise ValueError(f"image must be (H, W, 3), got {arr.shape}")
    bgr = cv2.cvtColor(np.ascontiguousarray(arr, dtype=np.uint8), cv2.COLOR_RGB2BGR)
    ext, params = (".png", []) if fmt == "png" else (".jpg", [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    ok, buf = cv2.imencode(ext, bgr, params)
    if not ok:
        raise ValueError("OpenCV could not encode the image")
    mime = "png" if fmt == "png" else "jpeg"
    return f"data:image/{mime};base64,{base64.b64encode(buf.tobytes()).decode('ascii')}"
