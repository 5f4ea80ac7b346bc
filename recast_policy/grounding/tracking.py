"""Current-frame re-detection and object identity across the pivot-current gap.

DESIGN.md "Object identity": a current frame is re-detected with the pivot's labels plus the
safety vocabulary; each current detection is matched to a pivot object of the same class whose
ground point, carried into the current body frame by odometry, is nearest and within a gate.
A matched object inherits the pivot's verdict (score, obstacle flag, radius); an unmatched one
(a person who walked in, a chair that came into view) gets its class's conservative score.

Nothing here depends on the judge package: verdicts enter as plain arrays.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch
from scipy.optimize import linear_sum_assignment

from recast_policy.acmap.objects import ObjectSet
from recast_policy.geometry.se2 import se2_apply, se2_relative
from recast_policy.grounding.base import Detector
from recast_policy.grounding.labels import (
    CONSERVATIVE_SCORES,
    DEFAULT_CONSERVATIVE_SCORE,
    SAFETY_VOCABULARY,
    conservative_score,
    normalize_label,
    redetection_labels,
)
from recast_policy.perception import Detection, Frame

__all__ = [
    "CarriedVerdicts",
    "Redetection",
    "carry_points",
    "carry_verdicts",
    "match_detections",
    "redetect",
    "to_object_set",
]

logger = logging.getLogger(__name__)


def carry_points(
    points_pv: np.ndarray, pivot_pose: Sequence[float], current_pose: Sequence[float]
) -> np.ndarray:
    """Carry body-frame points (N, 2) of the pivot frame into the current body frame.

    Poses are odometry poses (x, y, yaw) in metres and radians; p_cur = T_cur_pv p_pv with
    T_cur_pv = T_w_cur^-1 o T_w_pv (`recast_policy.geometry.se2`).
    """
    pts = np.asarray(points_pv, dtype=np.float64).reshape(-1, 2)
    pv = torch.as_tensor(np.asarray(pivot_pose, dtype=np.float64).reshape(3))
    cur = torch.as_tensor(np.asarray(current_pose, dtype=np.float64).reshape(3))
    if not (torch.isfinite(pv).all() and torch.isfinite(cur).all()):
        raise ValueError(f"poses must be finite, got pivot {pv.tolist()} and current {cur.tolist()}")
    if len(pts) == 0:
        return pts
    t_cur_pv = se2_relative(cur, pv)
    return se2_apply(t_cur_pv, torch.from_numpy(pts)).numpy()


def match_detections(
    pivot: Sequence[Detection],
    current: Sequence[Detection],
    pivot_pose: Sequence[float],
    current_pose: Sequence[float],
    gate: float = 1.0,
) -> list[int | None]:
    """For each current detection, the list position of its pivot object, or None.

    Pairs need the same class (`normalize_label`) and both ground points; within each class the
    assignment minimises the summed distance between the current ground points and the pivot's
    carried ones (Hungarian), and pairs farther apart than `gate` metres are dropped. Each pivot
    object is matched at most once.

    Args:
        pivot: the pivot frame's detections, ground points in the pivot body frame.
        current: the current frame's detections, ground points in the current body frame.
        pivot_pose, current_pose: odometry poses (x, y, yaw) of the two frames.
        gate: maximum carried distance of a match, metres (> 0).
    """
    if not gate > 0:
        raise ValueError(f"gate must be > 0 metres, got {gate}")
    out: list[int | None] = [None] * len(current)
    if not pivot or not current:
        return out
    pv_idx = [i for i, d in enumerate(pivot) if d.ground_xy is not None]
    carried = carry_points(
        np.array([pivot[i].ground_xy for i in pv_idx]).reshape(-1, 2), pivot_pose, current_pose
    )
    by_class: dict[str, tuple[list[int], list[int]]] = {}
    for row, i in enumerate(pv_idx):
        by_class.setdefault(normalize_label(pivot[i].label), ([], []))[0].append(row)
    for j, d in enumerate(current):
        key = normalize_label(d.label)
        if d.ground_xy is not None and key in by_class:
            by_class[key][1].append(j)
    for rows, cols in by_class.values():
        if not cols:
            continue
        a = carried[rows]
        b = np.array([current[j].ground_xy for j in cols], dtype=np.float64)
        dist = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=-1)
        # Out-of-gate pairs cost more than any in-gate assignment can save, then are dropped.
        cost = np.where(dist <= gate, dist, gate * (len(rows) + len(cols) + 1))
        r, c = linear_sum_assignment(cost)
        for ri, ci in zip(r.tolist(), c.tolist(), strict=True):
            if dist[ri, ci] <= gate:
                out[cols[ci]] = pv_idx[rows[ri]]
    return out


@dataclass(frozen=True)
class CarriedVerdicts:
    """Per-current-detection verdicts: (N,) arrays in the current detections' order.

    Attributes:
        scores: traversability s_i in [0, 1].
        obstacle: obstacle flag.
        radius: per-object hole radius, metres (0: the config's R).
        matched: True where the verdict came from a pivot object.
    """

    scores: np.ndarray
    obstacle: np.ndarray
    radius: np.ndarray
    matched: np.ndarray


def carry_verdicts(
    matches: Sequence[int | None],
    current_labels: Sequence[str],
    pivot_labels: Sequence[str],
    pivot_scores: Sequence[float] | np.ndarray,
    pivot_obstacle: Sequence[bool] | np.ndarray | None = None,
    pivot_radius: Sequence[float] | np.ndarray | None = None,
    *,
    table: dict[str, float] | None = None,
    default_score: float = DEFAULT_CONSERVATIVE_SCORE,
) -> CarriedVerdicts:
    """Verdicts of the current detections: inherited when matched, conservative otherwise.

    An unmatched object of class L gets the lowest of: `table`'s entry for L (default
    `CONSERVATIVE_SCORES`, person: 0) and every score the pivot gave an object of class L; a
    class neither in the table nor among the pivot's objects gets `default_score` (0). It is
    an obstacle if the class is in the table or any pivot object of the class was one (or the
    class is unknown), and takes the largest pivot radius of its class (else 0).

    Args:
        matches: from `match_detections`, one per current detection.
        current_labels: (N,) label text of the current detections.
        pivot_labels: (M,) label text of the pivot objects.
        pivot_scores: (M,) judge scores s_i in [0, 1].
        pivot_obstacle: (M,) obstacle flags (default all True).
        pivot_radius: (M,) radii in metres (default 0).
        table: class -> conservative score.
        default_score: score in [0, 1] of an unknown unmatched class.
    """
    m = len(pivot_labels)
    ps = np.asarray(pivot_scores, dtype=np.float64).reshape(-1)
    po = np.ones(m, bool) if pivot_obstacle is None else np.asarray(pivot_obstacle, dtype=bool).reshape(-1)
    pr = np.zeros(m) if pivot_radius is None else np.asarray(pivot_radius, dtype=np.float64).reshape(-1)
    for name, arr in (("pivot_scores", ps), ("pivot_obstacle", po), ("pivot_radius", pr)):
        if len(arr) != m:
            raise ValueError(f"{name} has {len(arr)} entries but pivot_labels has {m}")
    if len(matches) != len(current_labels):
        raise ValueError(f"matches has {len(matches)} entries but current_labels has {len(current_labels)}")
    if m and (not np.isfinite(ps).all() or (ps < 0).any() or (ps > 1).any()):
        raise ValueError("pivot_scores must lie in [0, 1]")
    if m and (not np.isfinite(pr).all() or (pr < 0).any()):
        raise ValueError("pivot_radius must be finite and >= 0")
    if not 0.0 <= default_score <= 1.0:
        raise ValueError(f"default_score must lie in [0, 1], got {default_score}")
    table = CONSERVATIVE_SCORES if table is None else table
    table_keys = {normalize_label(k) for k in table}
    pv_keys = [normalize_label(lab) for lab in pivot_labels]
    n = len(current_labels)
    scores, obstacle, radius = np.zeros(n), np.ones(n, bool), np.zeros(n)
    matched = np.zeros(n, bool)
    for j, (mi, lab) in enumerate(zip(matches, current_labels, strict=True)):
        if mi is not None:
            if not 0 <= mi < m:
                raise ValueError(f"matches[{j}] = {mi} is outside the pivot's {m} objects")
            scores[j], obstacle[j], radius[j], matched[j] = ps[mi], po[mi], pr[mi], True
            continue
        key = normalize_label(lab)
        same = [i for i, k in enumerate(pv_keys) if k == key]
        cands = [ps[i] for i in same]
        if key in table_keys:
            cands.append(conservative_score(lab, table, default_score))
        scores[j] = min(cands) if cands else default_score
        obstacle[j] = key in table_keys or not same or bool(po[same].any())
        radius[j] = float(pr[same].max()) if same else 0.0
    return CarriedVerdicts(scores, obstacle, radius, matched)


@dataclass(frozen=True)
class Redetection:
    """A current frame's re-detection: detections, their pivot matches and verdicts."""

    detections: list[Detection]
    matches: list[int | None]
    verdicts: CarriedVerdicts


def redetect(
    detector: Detector,
    frame: Frame,
    pivot_detections: Sequence[Detection],
    pivot_pose: Sequence[float],
    pivot_scores: Sequence[float] | np.ndarray,
    pivot_obstacle: Sequence[bool] | np.ndarray | None = None,
    pivot_radius: Sequence[float] | np.ndarray | None = None,
    *,
    safety: Sequence[str] = SAFETY_VOCABULARY,
    gate: float = 1.0,
    table: dict[str, float] | None = None,
) -> Redetection:
    """Re-detect the pivot's classes plus the safety vocabulary on `frame`, match them to the
    pivot objects (`match_detections`, odometry from the two frames' poses) and carry the
    verdicts (`carry_verdicts`)."""
    labels = redetection_labels((d.label for d in pivot_detections), safety)
    dets = detector.detect(frame, labels)
    matches = match_detections(pivot_detections, dets, pivot_pose, frame.pose, gate=gate)
    verdicts = carry_verdicts(
        matches,
        [d.label for d in dets],
        [d.label for d in pivot_detections],
        pivot_scores,
        pivot_obstacle,
        pivot_radius,
        table=table,
    )
    n_new = int((~verdicts.matched).sum())
    if n_new:
        logger.debug("%d of %d re-detected objects are new (conservative scores)", n_new, len(dets))
    return Redetection(dets, matches, verdicts)


def to_object_set(
    detections: Sequence[Detection],
    scores: Sequence[float] | np.ndarray,
    obstacle: Sequence[bool] | np.ndarray | None = None,
    radius: Sequence[float] | np.ndarray | None = None,
) -> ObjectSet:
    """A batch-of-one `ObjectSet` (the AC map core's input) from detections and verdicts.

    Detections without a ground point are kept as masked-out padding (their position is
    unknown, so they cannot punch a metric hole).
    """
    n = len(detections)
    sc = np.asarray(scores, dtype=np.float32).reshape(-1)
    ob = np.ones(n, bool) if obstacle is None else np.asarray(obstacle, dtype=bool).reshape(-1)
    rad = np.zeros(n, np.float32) if radius is None else np.asarray(radius, dtype=np.float32).reshape(-1)
    for name, arr in (("scores", sc), ("obstacle", ob), ("radius", rad)):
        if len(arr) != n:
            raise ValueError(f"{name} has {len(arr)} entries but there are {n} detections")
    boxes = np.array([d.box for d in detections], dtype=np.float32).reshape(n, 4)
    mask = np.array([d.ground_xy is not None for d in detections], dtype=bool)
    xy = np.array([d.ground_xy if d.ground_xy is not None else (0.0, 0.0) for d in detections], np.float32)
    return ObjectSet(
        boxes=torch.from_numpy(boxes)[None],
        ground_xy=torch.from_numpy(xy.reshape(n, 2))[None],
        scores=torch.from_numpy(np.where(mask, sc, 0.0).astype(np.float32))[None],
        obstacle=torch.from_numpy(ob & mask)[None],
        radius=torch.from_numpy(rad)[None],
        mask=torch.from_numpy(mask)[None],
    )
