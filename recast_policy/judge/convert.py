"""From a `JudgeAnswer` and the frame's detections to the AC map core's inputs.

The answer refers to objects by set-of-marks index; the detections give their boxes and
ground points. Everything comes out as a padded batch of one, ready for
`recast_policy.acmap.build_frame_maps`.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import torch

from recast_policy.acmap.camera import pixel_to_ground
from recast_policy.acmap.config import CameraConfig
from recast_policy.acmap.objects import GapPairs, ObjectSet
from recast_policy.judge.answer import JudgeAnswer
from recast_policy.judge.vocabulary import SAFETY_LABELS, normalize_label, object_class_score
from recast_policy.perception import Detection

__all__ = [
    "ACMapInputs",
    "Unmentioned",
    "gap_pairs",
    "label_scores",
    "object_set",
    "to_acmap_inputs",
    "zone_scores",
]

log = logging.getLogger(__name__)

Unmentioned = Literal["conservative", "ignore"]


@dataclass(frozen=True)
class ACMapInputs:
    """A judged frame in the AC map core's terms (batch of one).

    Attributes:
        labels: surface labels for the segmenter, in the order of `label_scores`.
        label_scores: (1, C) traversability s_c in [0, 1].
        objects: (1, O) objects with their verdicts, O = len(detections).
        gaps: (1, P, 2) passable pairs, valid for `objects`.
        zone_scores: (1, 7) heading scores on 0..10.
    """

    labels: list[str]
    label_scores: torch.Tensor
    objects: ObjectSet
    gaps: GapPairs
    zone_scores: torch.Tensor


def label_scores(answer: JudgeAnswer) -> tuple[list[str], torch.Tensor]:
    """Surface labels and their scores (1, C) in [0, 1] (C = 0 when the judge named none)."""
    labels = [s.label for s in answer.surfaces]
    scores = torch.tensor([[s.score for s in answer.surfaces]], dtype=torch.float32).reshape(1, len(labels))
    return labels, scores


def zone_scores(answer: JudgeAnswer) -> torch.Tensor:
    """The heading query's zone scores, (1, 7) float32 on 0..10."""
    return torch.tensor([answer.zone_scores], dtype=torch.float32)


def _finite(vals: Sequence[float]) -> bool:
    return all(isinstance(v, int | float) and math.isfinite(v) for v in vals)


def object_set(
    answer: JudgeAnswer,
    detections: Sequence[Detection],
    *,
    unmentioned: Unmentioned = "conservative",
    camera: CameraConfig | None = None,
) -> ObjectSet:
    """Detections with the judge's verdicts -> `ObjectSet` (1, O), O = len(detections).

    Args:
        answer: the judge's answer; verdicts refer to positions in `detections`.
        detections: the judged frame's detections (mark k = `detections[k]`).
        unmentioned: what a detection without a verdict gets. "conservative" (default): the
            score of its label class (`object_class_score`: person and unknown labels 0) and
            the obstacle flag unless that score is 1. "ignore": no hole (the paper's literal
            reading: only flagged objects punch holes). Safety labels (person) are always
            conservative.
        camera: when given, a detection without a ground point gets one from its box's
            bottom centre on the flat ground; otherwise it is masked out (padding).

    Returns:
        An `ObjectSet` whose masked-out entries are detections with no usable ground point or
        a non-finite box.
    """
    if unmentioned not in ("conservative", "ignore"):
        raise ValueError(f"unmentioned must be 'conservative' or 'ignore', got {unmentioned!r}")
    o = len(detections)
    boxes = torch.zeros(1, o, 4)
    ground = torch.zeros(1, o, 2)
    scores = torch.ones(1, o)
    obstacle = torch.zeros(1, o, dtype=torch.bool)
    radius = torch.zeros(1, o)
    mask = torch.zeros(1, o, dtype=torch.bool)
    verdicts = {v.index: v for v in answer.objects}
    need_ground: list[int] = []
    for k, det in enumerate(detections):
        v = verdicts.get(k)
        if v is not None:
            s, ob, r = v.score, v.obstacle, v.radius
        elif unmentioned == "conservative" or normalize_label(det.label) in SAFETY_LABELS:
            s = object_class_score(det.label)
            ob, r = s < 1.0, 0.0
        else:
            s, ob, r = 1.0, False, 0.0
        scores[0, k], obstacle[0, k], radius[0, k] = s, ob, r
        if _finite(det.box):
            boxes[0, k] = torch.tensor(det.box, dtype=torch.float32)
        else:
            log.warning("detection %d (%s) has a non-finite box; masked out", k, det.label)
            continue
        if det.ground_xy is not None and _finite(det.ground_xy):
            ground[0, k] = torch.tensor(det.ground_xy, dtype=torch.float32)
            mask[0, k] = True
        else:
            need_ground.append(k)
    if need_ground and camera is not None:
        bx = boxes[0, need_ground]
        uv = torch.stack([0.5 * (bx[:, 0] + bx[:, 2]), bx[:, 3]], dim=-1)
        xy, valid = pixel_to_ground(uv, camera)
        for n, k in enumerate(need_ground):
            if bool(valid[n]):
                ground[0, k] = xy[n]
                mask[0, k] = True
    unplaced = [k for k in need_ground if not bool(mask[0, k])]
    if unplaced:
        log.debug("detections %s have no ground point; masked out", unplaced)
    return ObjectSet(boxes, ground, scores, obstacle, radius, mask)


def gap_pairs(answer: JudgeAnswer, objects: ObjectSet) -> GapPairs:
    """The answer's passable pairs -> `GapPairs` (1, P, 2), keeping only pairs of two valid
    (unmasked, in-range) objects of `objects` (batch of one)."""
    o = objects.boxes.shape[1]
    keep = [
        (i, j)
        for i, j in answer.gaps
        if i < o and j < o and bool(objects.mask[0, i]) and bool(objects.mask[0, j])
    ]
    if len(keep) < len(answer.gaps):
        log.debug("dropped %d gap pairs with an unknown or unplaced object", len(answer.gaps) - len(keep))
    pairs = torch.tensor(keep, dtype=torch.long).reshape(1, len(keep), 2)
    return GapPairs(pairs, torch.ones(1, len(keep), dtype=torch.bool))


def to_acmap_inputs(
    answer: JudgeAnswer,
    detections: Sequence[Detection],
    *,
    unmentioned: Unmentioned = "conservative",
    camera: CameraConfig | None = None,
) -> ACMapInputs:
    """Everything the AC map core needs from one judged frame (see the helpers above)."""
    labels, ls = label_scores(answer)
    objs = object_set(answer, detections, unmentioned=unmentioned, camera=camera)
    return ACMapInputs(labels, ls, objs, gap_pairs(answer, objs), zone_scores(answer))
