"""The judge's guide vocabulary and the label-class score tables.

The traversability query carries a prompt-side guide of the objects and terrain to watch for
(Section III-A). The class tables give every label class a traversability score in [0, 1]:
the oracle judge answers from them, and the runtime falls back on them for an object the
judge gave no verdict on (DESIGN.md "Object identity": a person who walked in scores 0).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

__all__ = [
    "DEFAULT_GUIDE",
    "FLAT_OBJECT_LABELS",
    "OBJECT_CLASS_SCORES",
    "SAFETY_LABELS",
    "TERRAIN_CLASS_SCORES",
    "GuideVocabulary",
    "normalize_label",
    "object_class_score",
    "terrain_class_score",
]

#: Labels the detector always looks for, whatever the guide says (DESIGN.md "Object identity").
SAFETY_LABELS: tuple[str, ...] = ("person",)

#: Traversability of ground surfaces by class, in [0, 1] (1: preferred ground).
TERRAIN_CLASS_SCORES: dict[str, float] = {
    "sidewalk": 1.0,
    "tile walkway": 1.0,
    "walkway": 1.0,
    "tile": 1.0,
    "linoleum": 1.0,
    "carpet": 1.0,
    "concrete": 1.0,
    "floor": 1.0,
    "rug": 0.9,
    "loading zone": 0.7,
    "gravel": 0.6,
    "grass": 0.5,
    "wet floor": 0.2,
    "flower bed": 0.1,
    "oil spill": 0.1,
    "water": 0.0,
}
#: Score of a surface label the table does not know.
UNKNOWN_TERRAIN_SCORE = 0.5

#: Flat objects a legged robot walks over (an open-vocabulary detector may box them).
FLAT_OBJECT_LABELS: tuple[str, ...] = ("rug", "mat", "doormat", "carpet", "manhole cover")

#: Traversability s_i of objects by class, in [0, 1]: 0 means the object must not be touched.
#: Everything that stands up from the floor is an obstacle; only flat objects are traversable.
OBJECT_CLASS_SCORES: dict[str, float] = {
    "person": 0.0,
    "wall": 0.0,
    "cubicle wall": 0.0,
    "rack": 0.0,
    "construction fence": 0.0,
    "fence": 0.0,
    "forklift": 0.0,
    "bed": 0.0,
    "desk": 0.0,
    "meeting table": 0.0,
    "table": 0.0,
    "chair": 0.0,
    "bench": 0.0,
    "cart": 0.0,
    "medical cart": 0.0,
    "wheelchair": 0.0,
    "plant": 0.0,
    "tree": 0.0,
    "bin": 0.0,
    "printer": 0.0,
    "pallet": 0.0,
    "box": 0.0,
    "traffic cone": 0.0,
    "stone": 0.0,
    "curb stone": 0.0,
    "door": 0.0,
    **dict.fromkeys(FLAT_OBJECT_LABELS, 1.0),
}
#: Score of an object label the table does not know: unknown things are obstacles.
UNKNOWN_OBJECT_SCORE = 0.0

_SPACES = re.compile(r"[\s_]+")


def normalize_label(label: object, max_len: int = 64) -> str:
    """Lower-case, underscores to spaces, whitespace collapsed, at most `max_len` characters."""
    return _SPACES.sub(" ", str(label)).strip().lower()[:max_len]


def _lookup(table: dict[str, float], label: str, default: float) -> float:
    key = normalize_label(label)
    if key in table:
        return table[key]
    # "office chair" -> "chair", "plastic traffic cone" -> "traffic cone": the longest known
    # class the label ends with.
    best = None
    for name in table:
        if key.endswith(" " + name) and (best is None or len(name) > len(best)):
            best = name
    return table[best] if best is not None else default


def terrain_class_score(label: str) -> float:
    """Traversability of a surface label in [0, 1] (`UNKNOWN_TERRAIN_SCORE` if unknown)."""
    return _lookup(TERRAIN_CLASS_SCORES, label, UNKNOWN_TERRAIN_SCORE)


def object_class_score(label: str) -> float:
    """Conservative traversability s_i of an object label in [0, 1] (0 if unknown)."""
    return _lookup(OBJECT_CLASS_SCORES, label, UNKNOWN_OBJECT_SCORE)


@dataclass(frozen=True)
class GuideVocabulary:
    """The prompt-side guide of the traversability query: what to watch for.

    Attributes:
        objects: object classes to watch for (also the detector's vocabulary on a pivot frame,
            together with `SAFETY_LABELS`).
        terrain: surface classes to watch for.
    """

    objects: tuple[str, ...]
    terrain: tuple[str, ...]

    def detector_labels(self) -> tuple[str, ...]:
        """The guide's objects plus the safety vocabulary, de-duplicated, in order."""
        return tuple(dict.fromkeys((*self.objects, *SAFETY_LABELS)))


#: Indoor and outdoor classes a navigating robot meets; extend it for a new site.
#:
#: Structure (walls, cubicle walls, doors) is deliberately not an object class here: M^C cuts a
#: disc around an object's single ground point (the box's bottom centre), which fits a chair
#: and misfits a wall. A wall segment seen beside a doorway put its disc in the doorway and
#: closed it (measured: RECAST-MPC could not leave a hospital side room). Structure reaches the
#: map as what it is: non-ground pixels in M^T (no surface label claims them) and depth-lifted
#: obstacles in the planner. The class tables still score "wall" 0 for a judge that names one.
DEFAULT_GUIDE = GuideVocabulary(
    objects=(
        "person",
        "chair",
        "desk",
        "table",
        "meeting table",
        "bench",
        "bed",
        "cart",
        "medical cart",
        "wheelchair",
        "plant",
        "printer",
        "rack",
        "pallet",
        "box",
        "forklift",
        "fence",
        "construction fence",
        "traffic cone",
        "tree",
        "bin",
        "stone",
        "curb stone",
        "rug",
    ),
    terrain=(
        "floor",
        "tile",
        "linoleum",
        "carpet",
        "rug",
        "concrete",
        "walkway",
        "tile walkway",
        "sidewalk",
        "grass",
        "gravel",
        "flower bed",
        "wet floor",
        "oil spill",
        "loading zone",
    ),
)
