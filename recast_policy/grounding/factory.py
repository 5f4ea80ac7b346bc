"""Grounding backends by name: `make_segmenter`, `make_detector`, `make_depth_estimator`.

| name             | segmenter         | detector        | depth                    |
|------------------|-------------------|-----------------|--------------------------|
| `sim`            | `SimSegmenter`    | `SimDetector`   | `SimDepthEstimator`      |
| `clipseg`        | `ClipSegSegmenter`|                 |                          |
| `owlv2`          |                   | `Owlv2Detector` |                          |
| `depth_anything` |                   |                 | `DepthAnythingEstimator` |

Keyword arguments go to the backend's constructor (e.g. `model=` a folder or hub id,
`device=`). `yolo_world` is recognised only to explain why it is not bundled (DESIGN.md).
"""

from __future__ import annotations

from typing import Any

from recast_policy.grounding.base import DepthEstimator, Detector, Segmenter

__all__ = [
    "DEPTH_BACKENDS",
    "DETECTOR_BACKENDS",
    "SEGMENTER_BACKENDS",
    "make_depth_estimator",
    "make_detector",
    "make_segmenter",
]

SEGMENTER_BACKENDS: tuple[str, ...] = ("sim", "clipseg")
DETECTOR_BACKENDS: tuple[str, ...] = ("sim", "owlv2")
DEPTH_BACKENDS: tuple[str, ...] = ("sim", "depth_anything")

_YOLO_WORLD_MESSAGE = (
    "the YOLO-World detector is not part of this release: it can only be an optional extra "
    "(ultralytics) outside the default install and CI, because ultralytics pulls opencv-python, which "
    "breaks opencv-python-headless, and its vocabulary needs CLIP from GitHub. Use "
    "make_detector('owlv2') (transformers) for an open-vocabulary detector."
)


def _key(name: str, kind: str, valid: tuple[str, ...]) -> str:
    if not isinstance(name, str):
        raise TypeError(f"{kind} backend name must be a string, got {type(name).__name__}")
    key = name.strip().lower().replace("-", "_")
    if key in ("yolo_world", "yoloworld", "yolo"):
        raise ImportError(_YOLO_WORLD_MESSAGE)
    if key not in valid:
        raise ValueError(f"unknown {kind} backend {name!r}; valid: {', '.join(valid)}")
    return key


def make_segmenter(name: str = "sim", **cfg: Any) -> Segmenter:
    """A `Segmenter` by name ("sim" | "clipseg"); `cfg` goes to its constructor."""
    key = _key(name, "segmenter", SEGMENTER_BACKENDS)
    if key == "sim":
        from recast_policy.grounding.sim import SimSegmenter

        return SimSegmenter(**cfg)
    from recast_policy.grounding.clipseg import ClipSegSegmenter

    return ClipSegSegmenter(**cfg)


def make_detector(name: str = "sim", **cfg: Any) -> Detector:
    """A `Detector` by name ("sim" | "owlv2"); `cfg` goes to its constructor.

    Raises:
        ImportError: for "yolo_world", which is an optional extra outside this package.
    """
    key = _key(name, "detector", DETECTOR_BACKENDS)
    if key == "sim":
        from recast_policy.grounding.sim import SimDetector

        return SimDetector(**cfg)
    from recast_policy.grounding.owlv2 import Owlv2Detector

    return Owlv2Detector(**cfg)


def make_depth_estimator(name: str = "sim", **cfg: Any) -> DepthEstimator:
    """A `DepthEstimator` by name ("sim" | "depth_anything"); `cfg` goes to its constructor."""
    key = _key(name, "depth", DEPTH_BACKENDS)
    if key == "sim":
        from recast_policy.grounding.sim import SimDepthEstimator

        return SimDepthEstimator(**cfg)
    from recast_policy.grounding.depth_anything import DepthAnythingEstimator

    return DepthAnythingEstimator(**cfg)
