"""The oracle judge: the three queries answered from the simulator's plain data of one frame.

It reads only `frame.sim` (segmentation, instance_labels, visible_objects, constraint,
terrain_labels, camera) and the frame's depth and goal (DESIGN.md "What cannot run here"):

* surfaces: the terrain labels with at least `min_pixels` pixels in the segmentation, scored
  by `TERRAIN_CLASS_SCORES`, then the instruction's constraint: a forbidden surface scores 0;
  with a preferred surface, it scores 1 and every other is scaled by `preferred_others_scale`.
* objects: each detection is matched to a visible object (>= `min_pixels` mask pixels) by
  label and box IoU, never through an id inside the detection; a match is scored by
  `OBJECT_CLASS_SCORES`; a keep-away object scores 0 with radius = the constraint distance,
  and under a yield instruction people get that radius. An unmatched detection gets no verdict.
  The instruction's keep-away classes, pass-between classes and yield distance are stated
  whatever is in view, as a VLM reads them from the instruction.
* heading: per zone the free distance read from the depth image alone (the range of the
  nearest pixel standing above the ground, per column, then a percentile over the zone's
  columns), times a Gaussian preference around the goal bearing; never the scene map.
* gaps: pairs of obstacle detections whose ground points are `gap_range` apart, side by side
  in the image, with free depth in the columns between them; plus the instruction's
  pass-between pair when both are matched.

`OracleNoise` makes it a fallible VLM, deterministically from a seed; `latency_delta` is how
long it takes, in Δ, for the simulated clock.
"""

from __future__ import annotations

import functools
import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from recast_policy.acmap.config import CameraConfig
from recast_policy.judge.answer import (
    MAX_RADIUS,
    MAX_ZONE_SCORE,
    NUM_ZONES,
    JudgeAnswer,
    ObjectVerdict,
    SurfaceVerdict,
)
from recast_policy.judge.base import JudgeError, JudgeRequest
from recast_policy.judge.camera import frame_camera
from recast_policy.judge.parse import MAX_GAPS
from recast_policy.judge.vocabulary import (
    DEFAULT_GUIDE,
    SAFETY_LABELS,
    GuideVocabulary,
    normalize_label,
    object_class_score,
    terrain_class_score,
)
from recast_policy.perception import Detection, Frame

__all__ = [
    "OracleConfig",
    "OracleJudge",
    "OracleNoise",
    "column_free_distance",
    "grouped_percentile",
    "zone_scores_from_depth",
]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class OracleNoise:
    """How wrong the oracle is, per answer (all rates are probabilities in [0, 1]).

    Attributes:
        drop_rate: each matched object is left out of the answer, and each class of the
            instruction's keep-away list (0.1).
        hallucination_rate: each matched object is judged as a random guide class instead of
            its own; and, once per answer, a surface from the guide that is not in view is named
            with a random score (0.05).
        score_sigma: Gaussian noise on every surface and object score, then clamped to [0, 1]
            (0.1).
        heading_sigma: Gaussian noise on every zone score, zone points on 0..10 (1.0).
        wrong_gap_rate: each passable gap is left out, and once per answer a wrong pair is
            added (0.1).
        failure_rate: the query fails (`JudgeError`), like a VLM timeout (0.0).
    """

    drop_rate: float = 0.1
    hallucination_rate: float = 0.05
    score_sigma: float = 0.1
    heading_sigma: float = 1.0
    wrong_gap_rate: float = 0.1
    failure_rate: float = 0.0

    def __post_init__(self) -> None:
        for name in ("drop_rate", "hallucination_rate", "wrong_gap_rate", "failure_rate"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {v}")
        for name in ("score_sigma", "heading_sigma"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be >= 0, got {v}")

    @classmethod
    def off(cls) -> OracleNoise:
        """No noise at all: the oracle's answers are its clean judgments."""
        return cls(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class OracleConfig:
    """The oracle judge's settings (defaults are the benchmark's)."""

    noise: OracleNoise = field(default_factory=OracleNoise)
    latency_delta: tuple[int, int] = (2, 6)
    """Latency in Δ (0.5 s), uniform over this inclusive range (the paper's 1-3 s)."""
    min_pixels: int = 30
    """A surface or object counts as visible with at least this many mask pixels."""
    match_iou: float = 0.3
    """Smallest box IoU for a detection to match a visible object of its label."""
    preferred_others_scale: float = 0.3
    """Under "stay on X", every other surface's score is multiplied by this."""
    free_horizon: float = 4.0
    """Free distance (m) at which a zone counts as fully free (the r_cur window's far end)."""
    max_range: float = 10.0
    """Obstacle pixels beyond this range (m) are ignored by the heading judgment."""
    obstacle_height: float = 0.15
    """A depth pixel this high (m) above the ground plane stands on it: an obstacle."""
    zone_percentile: float = 50.0
    """Percentile of the columns' free distances that is the zone's free distance."""
    goal_sigma_deg: float = 30.0
    """Width of the heading preference around the goal bearing."""
    off_goal_floor: float = 0.2
    """Share of a free zone's score kept however far it points from the goal."""
    depth_stride: int = 2
    """Pixel stride of the heading judgment's depth sampling."""
    gap_range: tuple[float, float] = (0.9, 3.0)
    """Distance (m) between two ground points for their gap to count as passable."""
    gap_max_objects: int = 24
    """Only the nearest this many obstacle detections are paired for gaps."""

    def __post_init__(self) -> None:
        lo, hi = self.latency_delta
        if not 1 <= lo <= hi:
            raise ValueError(f"latency_delta must satisfy 1 <= lo <= hi, got {self.latency_delta}")
        if self.min_pixels < 1 or self.depth_stride < 1:
            raise ValueError("min_pixels and depth_stride must be >= 1")


# -- heading from depth ---------------------------------------------------------------------
@functools.lru_cache(maxsize=8)
def _rays(cam: CameraConfig, stride: int) -> tuple[np.ndarray, np.ndarray]:
    """Body-frame rays (h', w', 3) with unit optical depth through every `stride`-th pixel
    centre, and the sampled columns' pixel-centre u."""
    v = np.arange(0, cam.height, stride) + 0.5 * stride
    u = np.arange(0, cam.width, stride) + 0.5 * stride
    vv, uu = np.meshgrid(v, u, indexing="ij")
    xc = (uu - cam.cx) / cam.fx
    yc = (vv - cam.cy) / cam.fy
    p = math.radians(cam.pitch_deg)
    c, s = math.cos(p), math.sin(p)
    # camera x (right) = -y_body; camera y (down) = (-s, 0, -c); optical axis = (c, 0, -s)
    rays = np.stack([-s * yc + c, -xc, -c * yc - s], -1).astype(np.float32)
    rays.setflags(write=False)
    return rays, u


def column_free_distance(
    depth: np.ndarray,
    cam: CameraConfig,
    *,
    stride: int = 2,
    max_range: float = 10.0,
    obstacle_height: float = 0.15,
) -> tuple[np.ndarray, np.ndarray]:
    """Free distance (m) per sampled image column, from metric depth alone.

    A pixel is an obstacle when its 3D point stands more than `obstacle_height` (or 3% of its
    range) above the ground plane within `max_range`; a column's free distance is the ground
    range of its nearest obstacle pixel, `max_range` when it has none, and 0 when it has no
    valid (finite, positive) depth at all (unknown counts as blocked).

    Returns:
        (free (w',) in [0, max_range], u (w',) pixel-centre columns), w' = ceil(W / stride).
    """
    d = np.asarray(depth, dtype=np.float32)[::stride, ::stride]
    rays, u = _rays(cam, stride)
    if d.shape != rays.shape[:2]:
        raise ValueError(f"depth {np.shape(depth)} does not match the camera's {cam.height}x{cam.width}")
    valid = np.isfinite(d) & (d > 0)
    dd = np.where(valid, d, 0.0)
    x = cam.mount_x + dd * rays[..., 0]
    y = dd * rays[..., 1]
    z = cam.mount_height + dd * rays[..., 2]
    rng = np.hypot(x, y)
    obstacle = valid & (rng < max_range) & (z > np.maximum(obstacle_height, 0.03 * rng))
    free = np.where(obstacle, rng, max_range).min(axis=0)
    free = np.where(valid.any(axis=0), free, 0.0)
    return np.clip(free, 0.0, max_range), u


def zone_scores_from_depth(
    depth: np.ndarray, goal_bearing: float, cam: CameraConfig, cfg: OracleConfig | None = None
) -> np.ndarray:
    """The heading judgment: 7 zone scores on 0..10 from the frame's depth and the goal bearing.

    score_z = 10 * f_z * (floor + (1 - floor) * a_z): f_z in [0, 1] is the zone's free distance
    (a percentile of its columns' `column_free_distance`) over `free_horizon`, and
    a_z = exp(-Δθ² / 2σ²) the preference for the zone centre's bearing versus the goal's (a
    goal that is not finite gives a_z = 1). `floor` is `off_goal_floor`.
    """
    cfg = cfg or OracleConfig()
    free, u = column_free_distance(
        depth, cam, stride=cfg.depth_stride, max_range=cfg.max_range, obstacle_height=cfg.obstacle_height
    )
    return _zones_from_free(free, u, goal_bearing, cam, cfg)


def grouped_percentile(values: np.ndarray, group: np.ndarray, q: float, num_groups: int) -> np.ndarray:
    """`np.percentile(values[group == g], q)` (its default "linear" method) for every group g.

    One sort for all groups instead of one `np.percentile` call each (seven per judge answer,
    40 % of the oracle's time). The arithmetic is numpy's own, in its order and dtypes
    (float32 stays float32), so each entry equals its per-group call bit for bit
    (`tests/judge/test_oracle.py`). An empty group gives 0.0.

    Args:
        values: (n,) finite floats; group: (n,) ints in [0, num_groups); q: percentile in
            [0, 100].

    Returns:
        (num_groups,) in the values' float dtype (float64 for integer values).
    """
    values, group = np.asarray(values), np.asarray(group, dtype=np.int64)
    if values.shape != group.shape or values.ndim != 1:
        raise ValueError(f"values {values.shape} and group {group.shape} must be equal 1-D shapes")
    if not 0.0 <= q <= 100.0:
        raise ValueError(f"percentile q={q} outside [0, 100]")
    if not np.isfinite(values).all():
        raise ValueError("values must be finite")
    if values.size and (group.min() < 0 or group.max() >= num_groups):
        raise ValueError(f"group ids must lie in [0, {num_groups})")
    dtype = values.dtype if values.dtype.kind == "f" else np.dtype(np.float64)
    ordered = values[np.lexsort((values, group))].astype(dtype, copy=False)
    counts = np.bincount(group, minlength=num_groups)
    starts = np.cumsum(counts) - counts
    present = counts > 0
    n = counts[present]
    fraction = np.true_divide(q, dtype.type(100))  # numpy: q / 100 in the values' dtype
    virtual = (n - 1).astype(dtype) * fraction  # the "linear" method's virtual index
    below = np.floor(virtual)
    above = virtual >= n - 1
    lo = np.where(above, n - 1, below).astype(np.intp)
    hi = np.where(above, n - 1, below + 1).astype(np.intp)
    # numpy takes gamma against index -1 past the end, where both neighbours are equal.
    gamma = (virtual - np.where(above, -1, lo)).astype(dtype)
    a, b = ordered[starts[present] + lo], ordered[starts[present] + hi]
    diff = b - a
    lerp = np.where(gamma >= 0.5, b - diff * (1 - gamma), a + diff * gamma)
    out = np.zeros(num_groups, dtype=dtype)
    out[present] = lerp
    return out


def _zones_from_free(
    free: np.ndarray, u: np.ndarray, goal_bearing: float, cam: CameraConfig, cfg: OracleConfig
) -> np.ndarray:
    zone_of = np.minimum((u / cam.width * NUM_ZONES).astype(np.int64), NUM_ZONES - 1)
    zone_free = grouped_percentile(free, zone_of, cfg.zone_percentile, NUM_ZONES)
    f = np.clip(zone_free / cfg.free_horizon, 0.0, 1.0)
    centres = (np.arange(NUM_ZONES) + 0.5) / NUM_ZONES * cam.width
    theta = np.arctan2(cam.cx - centres, cam.fx)  # left positive, like the goal bearing
    if math.isfinite(goal_bearing):
        diff = np.angle(np.exp(1j * (theta - goal_bearing)))
        a = np.exp(-0.5 * (diff / math.radians(cfg.goal_sigma_deg)) ** 2)
    else:
        a = np.ones(NUM_ZONES)
    floor = cfg.off_goal_floor
    return np.clip(MAX_ZONE_SCORE * f * (floor + (1 - floor) * a), 0.0, MAX_ZONE_SCORE)


# -- matching -------------------------------------------------------------------------------
def _iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """IoU matrix (A, B) of boxes (A, 4) and (B, 4) as (u0, v0, u1, v1)."""
    iw = np.clip(np.minimum(a[:, None, 2], b[None, :, 2]) - np.maximum(a[:, None, 0], b[None, :, 0]), 0, None)
    ih = np.clip(np.minimum(a[:, None, 3], b[None, :, 3]) - np.maximum(a[:, None, 1], b[None, :, 1]), 0, None)
    inter = iw * ih
    area_a = np.clip(a[:, 2] - a[:, 0], 0, None) * np.clip(a[:, 3] - a[:, 1], 0, None)
    area_b = np.clip(b[:, 2] - b[:, 0], 0, None) * np.clip(b[:, 3] - b[:, 1], 0, None)
    union = area_a[:, None] + area_b[None, :] - inter
    return np.where(union > 0, inter / np.maximum(union, 1e-9), 0.0)


def _match(
    detections: Sequence[Detection], visible: list[Mapping[str, Any]], min_iou: float
) -> dict[int, int]:
    """Greedy one-to-one matching detection -> visible object, by label and box IoU."""
    if not detections or not visible:
        return {}
    db = np.array([d.box for d in detections], dtype=np.float64).reshape(-1, 4)
    vb = np.array([o["box"] for o in visible], dtype=np.float64).reshape(-1, 4)
    db = np.where(np.isfinite(db), db, 0.0)
    dl = [normalize_label(d.label) for d in detections]
    vl = [normalize_label(o.get("label", "")) for o in visible]
    codes = {lab: k for k, lab in enumerate(dict.fromkeys(dl + vl))}
    same = np.array([codes[a] for a in dl])[:, None] == np.array([codes[b] for b in vl])[None, :]
    iou = np.where(same, _iou(db, vb), 0.0)
    cand = np.argwhere(iou >= min_iou)
    order = np.argsort(-iou[cand[:, 0], cand[:, 1]], kind="stable")
    out: dict[int, int] = {}
    used: set[int] = set()
    for di, vi in cand[order]:
        if int(di) in out or int(vi) in used:
            continue
        out[int(di)] = int(vi)
        used.add(int(vi))
    return out


def _ground_points(detections: Sequence[Detection], cam: CameraConfig) -> np.ndarray:
    """(D, 2) body-frame ground points: the detection's own, else its box bottom centre on the
    flat ground; NaN where neither exists (box bottom at or above the horizon)."""
    out = np.full((len(detections), 2), np.nan)
    p = math.radians(cam.pitch_deg)
    c, s = math.cos(p), math.sin(p)
    for k, det in enumerate(detections):
        if det.ground_xy is not None and all(math.isfinite(v) for v in det.ground_xy):
            out[k] = det.ground_xy
            continue
        u0, _, u1, v1 = det.box
        if not all(math.isfinite(v) for v in (u0, u1, v1)):
            continue
        xc, yc = (0.5 * (u0 + u1) - cam.cx) / cam.fx, (v1 - cam.cy) / cam.fy
        ray = np.array([-s * yc + c, -xc, -c * yc - s])
        if ray[2] < -1e-6:
            t = cam.mount_height / -ray[2]
            out[k] = (cam.mount_x + t * ray[0], t * ray[1])
    return out


def _id_counts(seg: np.ndarray) -> list[tuple[int, int]]:
    """(instance id, pixel count) of every id present in a segmentation image.

    Ids fall in two dense clusters in the simulator (bodies from -1, terrain patches from
    100 000), so each side of 2^16 is counted with its own short `bincount`.
    """
    flat = seg.reshape(-1)
    if not np.issubdtype(flat.dtype, np.integer):
        flat = flat.astype(np.int64)
    high = flat >= 1 << 16
    out: list[tuple[int, int]] = []
    for part in (flat[~high], flat[high]) if high.any() else (flat,):
        if part.size == 0:
            continue
        lo, hi = int(part.min()), int(part.max())
        if hi - lo > 1 << 20:
            ids, counts = np.unique(part, return_counts=True)
            out += [(int(i), int(c)) for i, c in zip(ids, counts, strict=True)]
            continue
        counts = np.bincount((part - lo).astype(np.intp, copy=False))
        out += [(int(k) + lo, int(counts[k])) for k in np.flatnonzero(counts)]
    return out


def _constraint_distance(constraint: Mapping[str, Any] | None) -> float:
    """The instruction's distance in metres, in [0, MAX_RADIUS]; 0 when it has none or garbage."""
    try:
        dist = float((constraint or {}).get("distance") or 0.0)
    except (TypeError, ValueError):
        return 0.0
    return min(max(dist, 0.0), MAX_RADIUS) if math.isfinite(dist) else 0.0


def _int_keys(labels: Mapping[Any, Any]) -> dict[int, str]:
    out = {}
    for k, v in labels.items():
        try:
            out[int(k)] = str(v)
        except (TypeError, ValueError):
            continue
    return out


# -- the judge ------------------------------------------------------------------------------
class OracleJudge:
    """The simulator's stand-in for a VLM (see the module docstring).

    Args:
        config: settings and noise levels.
        seed: the episode seed; every answer's noise is drawn from (seed, frame step), so a
            frame always gets the same answer whatever the order of queries.
    """

    def __init__(self, config: OracleConfig | None = None, seed: int = 0):
        self.config = config or OracleConfig()
        self.seed = int(seed)

    def sample_latency(self, rng: np.random.Generator) -> int:
        """Latency of one query in Δ, uniform over `config.latency_delta` (inclusive)."""
        lo, hi = self.config.latency_delta
        return int(rng.integers(lo, hi + 1))

    def judge(self, request: JudgeRequest) -> JudgeAnswer:
        """Answer the three queries on `request.frame` (see `answer`).

        Raises:
            JudgeError: only through the noise model's `failure_rate`.
        """
        step = max(0, int(request.frame.step))
        rng = np.random.default_rng([self.seed % 2**63, step, 0x0AC1E])
        return self.answer(request.frame, request.detections, rng, request.guide)

    def answer(
        self,
        frame: Frame,
        detections: Sequence[Detection],
        rng: np.random.Generator,
        guide: GuideVocabulary = DEFAULT_GUIDE,
    ) -> JudgeAnswer:
        """The oracle's answer for one frame, its noise drawn from `rng`."""
        cfg, noise = self.config, self.config.noise
        if noise.failure_rate > 0 and rng.random() < noise.failure_rate:
            raise JudgeError("oracle judge: simulated query failure")
        sim = frame.sim
        constraint = sim.get("constraint") if isinstance(sim.get("constraint"), Mapping) else None
        cam = frame_camera(frame)
        surfaces = self._surfaces(sim, constraint, guide, rng)
        objects, matched = self._objects(sim, detections, constraint, guide, rng)
        depth = np.asarray(frame.depth)
        if depth.shape == (cam.height, cam.width):
            free, u = column_free_distance(
                depth,
                cam,
                stride=cfg.depth_stride,
                max_range=cfg.max_range,
                obstacle_height=cfg.obstacle_height,
            )
        else:  # no usable depth: nothing is known to be free
            log.warning(
                "depth %s does not match the image %s; all zones blocked", depth.shape, frame.rgb.shape
            )
            free, u = np.zeros(0), np.zeros(0)
        zones = _zones_from_free(free, u, frame.goal_bearing, cam, cfg)
        if noise.heading_sigma > 0:
            zones = np.clip(zones + rng.normal(0.0, noise.heading_sigma, NUM_ZONES), 0.0, MAX_ZONE_SCORE)
        gaps = self._gaps(detections, matched, free, u, constraint, cam, rng)
        through, named = None, ()
        if (constraint or {}).get("kind") == "pass_between":
            names = [str(n) for n in ((constraint or {}).get("objects") or [])]
            ks = sorted(k for k, o in matched.items() if str(o.get("name", "")) in names)
            if len(ks) == 2 and rng.random() >= noise.wrong_gap_rate:  # a VLM may miss it too
                through = (ks[0], ks[1])
            # Each member seen, with or without its partner, each missed independently at the
            # pair's rate (drawn last, so no other part of the answer changes); a pair whose
            # "through" was missed still makes the runtime's gate from its two named members
            # unless one of them is missed too. The oracle knows a member by its simulator
            # name; a VLM shown one of several boxes must tell from the instruction which is
            # meant, which this does not model.
            named = tuple(k for k in ks if rng.random() >= noise.wrong_gap_rate)
        keep_away = self._keep_away(constraint, rng)
        pair_classes = self._pair_classes(constraint, rng)
        yield_distance = self._yield_distance(constraint, rng)
        return JudgeAnswer(
            surfaces=surfaces,
            objects=objects,
            zone_scores=tuple(float(z) for z in zones),
            gaps=gaps,
            through=through,
            named=named,
            keep_away=keep_away,
            pair_classes=pair_classes,
            yield_distance=yield_distance,
        )

    # -- parts ------------------------------------------------------------------------------
    def _keep_away(
        self, constraint: Mapping[str, Any] | None, rng: np.random.Generator
    ) -> tuple[tuple[str, float], ...]:
        """The keep-away instruction's object classes with its distance, as a VLM reads them
        from the instruction whatever is in view; each class is left out at `drop_rate`
        (drawn last, so no other part of the answer changes)."""
        if (constraint or {}).get("kind") != "keep_away":
            return ()
        dist = _constraint_distance(constraint)
        if dist <= 0.0:
            return ()
        labels = [normalize_label(str(lab)) for lab in ((constraint or {}).get("labels") or [])]
        out = []
        for lab in dict.fromkeys(x for x in labels if x):
            if rng.random() >= self.config.noise.drop_rate:
                out.append((lab, dist))
        return tuple(out)

    def _pair_classes(
        self, constraint: Mapping[str, Any] | None, rng: np.random.Generator
    ) -> tuple[str, ...]:
        """The pass-between instruction's object classes, as a VLM reads them from the
        instruction whatever is in view; each class is left out at `drop_rate` (drawn last, and
        only under a pass-between instruction, so no other answer changes)."""
        if (constraint or {}).get("kind") != "pass_between":
            return ()
        labels = [normalize_label(str(lab)) for lab in ((constraint or {}).get("labels") or [])]
        drop = self.config.noise.drop_rate
        return tuple(lab for lab in dict.fromkeys(x for x in labels if x) if rng.random() >= drop)

    def _yield_distance(self, constraint: Mapping[str, Any] | None, rng: np.random.Generator) -> float:
        """The yield instruction's distance, as a VLM reads it from the instruction whatever is
        in view; missed at `drop_rate` (drawn last, and only under a yield instruction, so no
        other answer changes); 0 under any other instruction."""
        if (constraint or {}).get("kind") != "yield":
            return 0.0
        dist = _constraint_distance(constraint)
        return 0.0 if dist <= 0.0 or rng.random() < self.config.noise.drop_rate else dist

    def _surfaces(
        self,
        sim: Mapping[str, Any],
        constraint: Mapping[str, Any] | None,
        guide: GuideVocabulary,
        rng: np.random.Generator,
    ) -> tuple[SurfaceVerdict, ...]:
        cfg, noise = self.config, self.config.noise
        seg = sim.get("segmentation")
        labels = _int_keys(sim.get("instance_labels") or {})
        terrain = {normalize_label(t) for t in (sim.get("terrain_labels") or [])}
        pixels: dict[str, int] = {}
        if seg is not None and labels and terrain and np.size(seg):
            for uid, n in _id_counts(np.asarray(seg)):
                lab = labels.get(uid)
                if lab is not None and normalize_label(lab) in terrain:
                    key = normalize_label(lab)
                    pixels[key] = pixels.get(key, 0) + n
        visible = [lab for lab, n in sorted(pixels.items(), key=lambda kv: -kv[1]) if n >= cfg.min_pixels]
        scores = {lab: terrain_class_score(lab) for lab in visible}
        kind = (constraint or {}).get("kind")
        target = normalize_label((constraint or {}).get("terrain") or "")
        if kind in ("forbidden", "forbidden_terrain") and target in scores:
            scores[target] = 0.0
        elif kind in ("preferred", "preferred_terrain") and target:
            scores = {
                lab: (1.0 if lab == target else s * cfg.preferred_others_scale) for lab, s in scores.items()
            }
        if noise.hallucination_rate > 0 and rng.random() < noise.hallucination_rate:
            unseen = [t for t in (normalize_label(t) for t in guide.terrain) if t not in scores]
            if unseen:
                scores[unseen[int(rng.integers(len(unseen)))]] = float(rng.random())
        if noise.score_sigma > 0 and scores:
            eps = rng.normal(0.0, noise.score_sigma, len(scores))
            scores = {
                lab: float(np.clip(s + e, 0.0, 1.0)) for (lab, s), e in zip(scores.items(), eps, strict=True)
            }
        return tuple(SurfaceVerdict(lab, float(s)) for lab, s in scores.items())

    def _objects(
        self,
        sim: Mapping[str, Any],
        detections: Sequence[Detection],
        constraint: Mapping[str, Any] | None,
        guide: GuideVocabulary,
        rng: np.random.Generator,
    ) -> tuple[tuple[ObjectVerdict, ...], dict[int, Mapping[str, Any]]]:
        cfg, noise = self.config, self.config.noise
        visible = [
            o
            for o in (sim.get("visible_objects") or [])
            if isinstance(o, Mapping)
            and int(o.get("pixels", 0)) >= cfg.min_pixels
            and len(o.get("box", ())) == 4
        ]
        match = _match(detections, visible, cfg.match_iou)
        kind = (constraint or {}).get("kind")
        named = {str(n) for n in ((constraint or {}).get("objects") or [])}
        dist = _constraint_distance(constraint)
        guide_labels = list(guide.detector_labels())
        out: list[ObjectVerdict] = []
        matched: dict[int, Mapping[str, Any]] = {}
        for di in sorted(match):
            obj = visible[match[di]]
            matched[di] = obj
            label = normalize_label(obj.get("label", ""))
            if noise.drop_rate > 0 and rng.random() < noise.drop_rate:
                continue
            if noise.hallucination_rate > 0 and rng.random() < noise.hallucination_rate and guide_labels:
                label = normalize_label(guide_labels[int(rng.integers(len(guide_labels)))])
            score = object_class_score(label)
            obstacle = score < 1.0
            radius = 0.0
            if kind == "keep_away" and str(obj.get("name", "")) in named:
                score, obstacle, radius = 0.0, True, dist
            elif kind == "yield" and label == "person":
                radius = dist
            if noise.score_sigma > 0:
                score = float(np.clip(score + rng.normal(0.0, noise.score_sigma), 0.0, 1.0))
            out.append(ObjectVerdict(di, float(score), bool(obstacle), float(radius), label))
        return tuple(out), matched

    def _gaps(
        self,
        detections: Sequence[Detection],
        matched: dict[int, Mapping[str, Any]],
        free: np.ndarray,
        u: np.ndarray,
        constraint: Mapping[str, Any] | None,
        cam: CameraConfig,
        rng: np.random.Generator,
    ) -> tuple[tuple[int, int], ...]:
        cfg, noise = self.config, self.config.noise
        # Obstacles by the matched object's own class (a dropped verdict still stands there);
        # people walk, so a gap next to one is no passage to plan on.
        obst = [
            k
            for k, o in matched.items()
            if object_class_score(str(o.get("label", ""))) < 1.0
            and normalize_label(o.get("label", "")) not in SAFETY_LABELS
        ]
        gaps: dict[tuple[int, int], None] = {}
        if len(obst) >= 2:
            g = _ground_points([detections[k] for k in obst], cam)
            ok = np.isfinite(g).all(axis=1)
            rng_m = np.hypot(g[:, 0], g[:, 1])
            idx = [obst[n] for n in np.argsort(np.where(ok, rng_m, np.inf)) if ok[n]][: cfg.gap_max_objects]
            gp = {obst[n]: g[n] for n in range(len(obst)) if ok[n]}
            lo, hi = cfg.gap_range
            for a_i, a in enumerate(idx):
                for b in idx[a_i + 1 :]:
                    sep = float(np.linalg.norm(gp[a] - gp[b]))
                    if not lo <= sep <= hi:
                        continue
                    ba, bb = detections[a].box, detections[b].box
                    left, right = (ba, bb) if ba[0] + ba[2] <= bb[0] + bb[2] else (bb, ba)
                    cols = (u > left[2]) & (u < right[0])
                    if not cols.any():
                        continue  # overlapping in the image: nothing visible between them
                    reach = 0.8 * min(float(np.hypot(*gp[a])), float(np.hypot(*gp[b])))
                    if float(np.percentile(free[cols], 20)) >= reach:
                        gaps[(min(a, b), max(a, b))] = None
        if (constraint or {}).get("kind") == "pass_between":
            names = [str(n) for n in ((constraint or {}).get("objects") or [])]
            ks = [k for k, o in matched.items() if str(o.get("name", "")) in names]
            if len(ks) == 2:
                gaps[(min(ks), max(ks))] = None
        out = list(gaps)
        if noise.wrong_gap_rate > 0:
            out = [p for p in out if rng.random() >= noise.wrong_gap_rate]
            cand = sorted(matched)
            if len(cand) >= 2 and rng.random() < noise.wrong_gap_rate:
                i, j = rng.choice(len(cand), size=2, replace=False)
                wrong = (min(cand[i], cand[j]), max(cand[i], cand[j]))
                if wrong not in out:
                    out.append(wrong)
        return tuple(out[:MAX_GAPS])
