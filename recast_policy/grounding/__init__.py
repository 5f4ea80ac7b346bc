"""Grounding: where the judge's labels hold in a frame (Section III-A).

A segmenter turns surface labels into per-label probability maps P_c (M^T, Eq. 1), a detector
turns object labels into scored boxes with metric ground points (M^C, M^P, set-of-marks), a
depth estimator supplies metric depth where no sensor does. Each has a simulator backend
(`sim`, from the env's plain data, class level from label text) and a transformers one
(CLIPSeg, OWLv2, Depth Anything V2); `tracking` keeps object identity from pivot to current.
The transformers backends import transformers lazily, so `import recast_policy.grounding` is
cheap.
"""

from recast_policy.grounding.base import (
    DepthEstimator,
    Detector,
    Segmenter,
    check_frame,
    finalize_detections,
    with_depth,
)
from recast_policy.grounding.factory import (
    DEPTH_BACKENDS,
    DETECTOR_BACKENDS,
    SEGMENTER_BACKENDS,
    make_depth_estimator,
    make_detector,
    make_segmenter,
)
from recast_policy.grounding.geometry import box_ground_points, camera_for_frame, camera_from_info
from recast_policy.grounding.labels import (
    CONSERVATIVE_SCORES,
    DEFAULT_CONSERVATIVE_SCORE,
    SAFETY_VOCABULARY,
    check_labels,
    conservative_score,
    normalize_label,
    redetection_labels,
)
from recast_policy.grounding.sim import SimDepthEstimator, SimDetector, SimSegmenter
from recast_policy.grounding.tracking import (
    CarriedVerdicts,
    Redetection,
    carry_points,
    carry_verdicts,
    match_detections,
    redetect,
    to_object_set,
)

__all__ = [
    "CONSERVATIVE_SCORES",
    "DEFAULT_CONSERVATIVE_SCORE",
    "DEPTH_BACKENDS",
    "DETECTOR_BACKENDS",
    "SAFETY_VOCABULARY",
    "SEGMENTER_BACKENDS",
    "CarriedVerdicts",
    "DepthEstimator",
    "Detector",
    "Redetection",
    "Segmenter",
    "SimDepthEstimator",
    "SimDetector",
    "SimSegmenter",
    "box_ground_points",
    "camera_for_frame",
    "camera_from_info",
    "carry_points",
    "carry_verdicts",
    "check_frame",
    "check_labels",
    "conservative_score",
    "finalize_detections",
    "make_depth_estimator",
    "make_detector",
    "make_segmenter",
    "match_detections",
    "normalize_label",
    "redetect",
    "redetection_labels",
    "to_object_set",
    "with_depth",
]
