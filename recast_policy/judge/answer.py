"""The judge's typed answer: the three queries' verdicts on one frame (four judgments).

Every `JudgeAnswer` holds only valid values (checked on construction): surface and object
scores in [0, 1], radii >= 0 m, zone scores on 0..10, gap pairs of two different indices.
Parsers clamp and drop before they build one (`recast_policy.judge.parse`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

__all__ = [
    "MAX_RADIUS",
    "MAX_ZONE_SCORE",
    "NEUTRAL_ZONE_SCORE",
    "NUM_ZONES",
    "PARTS",
    "JudgeAnswer",
    "ObjectVerdict",
    "SurfaceVerdict",
]

#: The heading query's vertical zones (Section III-A) and their score scale.
NUM_ZONES = 7
MAX_ZONE_SCORE = 10.0
#: Zone score of a heading that the judge did not give: every zone at the top of the scale,
#: so M^H = 1 and terrain and collision alone decide (a preference that was never stated
#: must not attenuate anything; the goal still enters through selection's alignment term).
NEUTRAL_ZONE_SCORE = MAX_ZONE_SCORE
#: Largest per-object radius an answer may carry, metres (a keep-away distance).
MAX_RADIUS = 5.0
#: Names of the answer's parts, as used in `JudgeAnswer.defaulted`.
PARTS: tuple[str, ...] = ("surfaces", "objects", "heading", "gaps")


@dataclass(frozen=True)
class SurfaceVerdict:
    """A surface label the traversability query named, with its traversability s_c in [0, 1]."""

    label: str
    score: float


@dataclass(frozen=True)
class ObjectVerdict:
    """The traversability query's verdict on the numbered object `index`.

    Attributes:
        index: set-of-marks number (position in the frame's detection list), >= 0.
        score: traversability s_i in [0, 1]; 0 means must not be touched.
        obstacle: the obstacle flag: only flagged objects punch a hole in M^C.
        radius: wider hole radius in metres (>= 0; 0 = the config's R), e.g. for "stay 1.5 m
            away from the fence".
        label: what the judge called the object (informational).
    """

    index: int
    score: float
    obstacle: bool = True
    radius: float = 0.0
    label: str = ""


def _neutral_zones() -> tuple[float, ...]:
    return (NEUTRAL_ZONE_SCORE,) * NUM_ZONES


@dataclass(frozen=True)
class JudgeAnswer:
    """One frame's verdicts from the three queries.

    Attributes:
        surfaces: surface labels with traversability (feeds M^T), no duplicate labels.
        objects: verdicts on numbered objects (feeds M^C), no duplicate indices. A detection
            without a verdict is filled by `recast_policy.judge.convert` (conservatively by
            default).
        zone_scores: the heading query's 7 zone scores on 0..10, left to right (feeds M^H).
        gaps: passable pairs (i, j), i < j (feeds M^P).
        through: the instructed pair to pass between, or None (see the field).
        named: members of the instructed pair seen in the frame (see the field).
        keep_away: object classes the instruction keeps the robot away from (see the field).
        pair_classes: object classes of the instructed pass-between pair (see the field).
        yield_distance: how far from people the instruction asks to yield, 0 for none (see the
            field).
        defaulted: parts that fell back to their default because the judge gave none or
            garbage (names from `PARTS`).
        raw: the judge's raw text per query, when a real model answered (for recording).
    """

    surfaces: tuple[SurfaceVerdict, ...] = ()
    objects: tuple[ObjectVerdict, ...] = ()
    zone_scores: tuple[float, ...] = field(default_factory=_neutral_zones)
    gaps: tuple[tuple[int, int], ...] = ()
    defaulted: frozenset[str] = frozenset()
    raw: Mapping[str, str] | None = field(default=None, compare=False)
    through: tuple[int, int] | None = None
    """The pair the instruction asks the robot to pass between (i, j), i < j, when the gap
    query names one (an extension of the paper's gap query: M^P boosts every passable gap
    alike, so "pass between the two plants" needs to say which)."""
    named: tuple[int, ...] = ()
    """The objects the instruction names as its pass-between pair, each one that is seen,
    whether or not its partner is (an extension like `through`: an instructed pair that lies
    off the robot's way is rarely in one frame, so the runtime remembers the members it is
    shown one at a time and goes to look; `recast_policy.runtime.navigator`)."""
    keep_away: tuple[tuple[str, float], ...] = ()
    """(object class, metres) for every kind of object the instruction asks to keep a distance
    from, stated from the instruction whether or not such an object is in view (an extension
    like `through`: the paper's radius rides on a verdict on a *seen* object, so an object
    that first comes into view between two answers got its distance only one judge lag
    later, when the robot had already come too close; the runtime applies it to every
    detection of the class at once)."""
    pair_classes: tuple[str, ...] = ()
    """The object classes the instruction asks the robot to pass between ("the two plants":
    ("plant",)), stated from the instruction whether or not one is in view (an extension like
    `keep_away`: the pair stands off the robot's shortest way, so the first frames rarely show
    a member, and the runtime must know there is one to look for before it sees it;
    `NavigatorConfig.survey_pair`)."""
    yield_distance: float = 0.0
    """Metres from people within which the instruction asks the robot to give way ("yield to
    people crossing your path"), stated from the instruction whether or not a person is in
    view; 0 when the instruction asks no yield (an extension like `keep_away`: the paper's
    radius rides on a verdict on a *seen* person, so an answer on a frame without people left
    the robot unaware of the yield until a later answer saw one, one judge lag after the
    person came into view; `NavigatorConfig.instruction_yield`)."""

    def __post_init__(self) -> None:
        labels = [s.label for s in self.surfaces]
        if len(set(labels)) != len(labels):
            raise ValueError(f"surfaces repeat a label: {labels}")
        for s in self.surfaces:
            _check_unit(s.score, f"surface {s.label!r} score")
        idx = [o.index for o in self.objects]
        if len(set(idx)) != len(idx):
            raise ValueError(f"objects repeat an index: {idx}")
        for o in self.objects:
            if o.index < 0:
                raise ValueError(f"object index must be >= 0, got {o.index}")
            _check_unit(o.score, f"object {o.index} score")
            if not (math.isfinite(o.radius) and 0.0 <= o.radius <= MAX_RADIUS):
                raise ValueError(f"object {o.index} radius must be in [0, {MAX_RADIUS}], got {o.radius}")
        if len(self.zone_scores) != NUM_ZONES:
            raise ValueError(f"zone_scores must have {NUM_ZONES} entries, got {len(self.zone_scores)}")
        for z in self.zone_scores:
            if not (math.isfinite(z) and 0.0 <= z <= MAX_ZONE_SCORE):
                raise ValueError(f"zone scores must lie in [0, {MAX_ZONE_SCORE}], got {z}")
        for i, j in self.gaps:
            if not (0 <= i < j):
                raise ValueError(f"gap pairs must be (i, j) with 0 <= i < j, got {(i, j)}")
        if len(set(self.gaps)) != len(self.gaps):
            raise ValueError("gaps repeat a pair")
        if self.through is not None and not (
            len(self.through) == 2 and 0 <= self.through[0] < self.through[1]
        ):
            raise ValueError(f"through must be (i, j) with 0 <= i < j, got {self.through}")
        if any(k < 0 for k in self.named) or len(set(self.named)) != len(self.named):
            raise ValueError(f"named must hold distinct object indices >= 0, got {self.named}")
        labels_k = [lab for lab, _ in self.keep_away]
        if len(set(labels_k)) != len(labels_k):
            raise ValueError(f"keep_away repeats a class: {labels_k}")
        for lab, dist in self.keep_away:
            if not (isinstance(lab, str) and lab.strip()):
                raise ValueError(f"keep_away classes must be non-empty strings, got {lab!r}")
            if not (math.isfinite(dist) and 0.0 < dist <= MAX_RADIUS):
                raise ValueError(f"keep_away distance for {lab!r} must be in (0, {MAX_RADIUS}], got {dist}")
        if len(set(self.pair_classes)) != len(self.pair_classes) or not all(
            isinstance(lab, str) and lab.strip() for lab in self.pair_classes
        ):
            raise ValueError(f"pair_classes must be distinct non-empty strings, got {self.pair_classes!r}")
        if not (math.isfinite(self.yield_distance) and 0.0 <= self.yield_distance <= MAX_RADIUS):
            raise ValueError(f"yield_distance must be in [0, {MAX_RADIUS}] m, got {self.yield_distance}")
        unknown = set(self.defaulted) - set(PARTS)
        if unknown:
            raise ValueError(f"defaulted names unknown parts {sorted(unknown)}; valid: {PARTS}")

    def verdict(self, index: int) -> ObjectVerdict | None:
        """The verdict on object `index`, or None if the judge gave none."""
        for o in self.objects:
            if o.index == index:
                return o
        return None

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able form; `parse.answer_from_dict` reads it back (used by replay)."""
        d: dict[str, Any] = {
            "surfaces": [{"label": s.label, "score": s.score} for s in self.surfaces],
            "objects": [
                {
                    "index": o.index,
                    "score": o.score,
                    "obstacle": o.obstacle,
                    "radius": o.radius,
                    "label": o.label,
                }
                for o in self.objects
            ],
            "zones": list(self.zone_scores),
            "gaps": [list(p) for p in self.gaps],
            "defaulted": sorted(self.defaulted),
        }
        if self.through is not None:
            d["through"] = list(self.through)
        if self.named:
            d["named"] = list(self.named)
        if self.keep_away:
            d["keep_away"] = [{"label": lab, "distance": dist} for lab, dist in self.keep_away]
        if self.pair_classes:
            d["pair_classes"] = list(self.pair_classes)
        if self.yield_distance > 0:
            d["yield_distance"] = self.yield_distance
        if self.raw:
            d["raw"] = dict(self.raw)
        return d


def _check_unit(x: float, name: str) -> None:
    if not (math.isfinite(x) and 0.0 <= x <= 1.0):
        raise ValueError(f"{name} must lie in [0, 1], got {x}")
