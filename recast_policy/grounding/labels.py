"""Label text: normalisation, matching, the safety vocabulary and conservative scores.

The simulator backends answer a text query the way an open-vocabulary model would, at class
level: a query matches an instance when both texts normalise to the same class name. The
normalisation is deliberately simple and predictable (case, spacing, articles, plurals and a
small synonym table), so a judge that names "People" or "a chair" is understood, while "bed"
never matches "flower bed".
"""

from __future__ import annotations

import functools
import re
from collections.abc import Iterable, Sequence

__all__ = [
    "CONSERVATIVE_SCORES",
    "DEFAULT_CONSERVATIVE_SCORE",
    "SAFETY_VOCABULARY",
    "check_labels",
    "conservative_score",
    "normalize_label",
    "redetection_labels",
]

#: Classes the detector always looks for, on the pivot and on every current frame
#: (DESIGN.md "Object identity": person, always).
SAFETY_VOCABULARY: tuple[str, ...] = ("person",)

#: Score s_i in [0, 1] given to a re-detected object that matches no pivot object, by label
#: class. A person who walked into view must never be driven through: 0.
CONSERVATIVE_SCORES: dict[str, float] = {"person": 0.0}

#: Score of an unmatched object whose class is neither in `CONSERVATIVE_SCORES` nor among the
#: pivot's objects: unknown counts as an obstacle that must not be touched.
DEFAULT_CONSERVATIVE_SCORE: float = 0.0

# Whole-phrase synonyms, applied after plural folding; values are canonical class names.
_SYNONYMS: dict[str, str] = {
    "pedestrian": "person",
    "human": "person",
    "people": "person",
    "man": "person",
    "woman": "person",
    "child": "person",
    "kid": "person",
    "trash can": "bin",
    "garbage can": "bin",
    "trash bin": "bin",
    "waste bin": "bin",
    "dustbin": "bin",
    "cone": "traffic cone",
    "pylon": "traffic cone",
    "plant pot": "plant",
    "potted plant": "plant",
}
_IRREGULAR: dict[str, str] = {
    "people": "person",
    "persons": "person",
    "men": "man",
    "women": "woman",
    "children": "child",
    "feet": "foot",
    "shelves": "shelf",
    "leaves": "leaf",
}
# Words ending in "s" that are not plurals (or whose plural folding would break them).
_KEEP_S = frozenset({"glass", "grass", "moss", "gas", "bus", "canvas", "lens", "chaos", "series"})
_ARTICLES = re.compile(r"^(a|an|the|some)\s+")
_SPACES = re.compile(r"[\s_\-]+")


def _singular(word: str) -> str:
    if word in _IRREGULAR:
        return _IRREGULAR[word]
    if len(word) <= 3 or word in _KEEP_S or word.endswith(("ss", "us", "is")):
        return word
    if word.endswith("ies"):
        return word[:-3] + "y"
    if word.endswith(("ches", "shes", "xes", "sses", "zes")):
        return word[:-2]
    if word.endswith("s"):
        return word[:-1]
    return word


@functools.lru_cache(maxsize=4096)
def normalize_label(text: str) -> str:
    """Canonical class name of a label text.

    Lower-cases, trims, folds `_`/`-`/runs of spaces to one space, drops a leading article,
    singularises the last word ("benches" -> "bench", "people" -> "person") and maps a few
    synonyms ("pedestrian" -> "person", "trash can" -> "bin"). Deterministic; "" for a text
    with no words.
    """
    t = _SPACES.sub(" ", str(text).strip().lower()).strip()
    t = _ARTICLES.sub("", t)
    if not t:
        return ""
    words = t.split(" ")
    words[-1] = _singular(words[-1])
    t = " ".join(words)
    return _SYNONYMS.get(t, t)


def check_labels(labels: Sequence[str], name: str = "labels") -> list[str]:
    """Validate a list of label texts and return it as a list.

    Raises:
        TypeError: `labels` is a bare string (a common slip: it would iterate characters) or
            holds a non-string.
        ValueError: a label is empty or blank.
    """
    if isinstance(labels, str):
        raise TypeError(f"{name} must be a sequence of strings, not a single string {labels!r}")
    out = list(labels)
    for i, lab in enumerate(out):
        if not isinstance(lab, str):
            raise TypeError(f"{name}[{i}] must be a string, got {type(lab).__name__}")
        if not normalize_label(lab):
            raise ValueError(f"{name}[{i}] is empty or blank: {lab!r}")
    return out


def redetection_labels(pivot_labels: Iterable[str], safety: Sequence[str] = SAFETY_VOCABULARY) -> list[str]:
    """The query vocabulary of a current frame: the pivot's labels plus the safety vocabulary,
    first occurrence of each class kept, in order (DESIGN.md "Object identity")."""
    out: list[str] = []
    seen: set[str] = set()
    for lab in [*pivot_labels, *safety]:
        key = normalize_label(lab)
        if key and key not in seen:
            seen.add(key)
            out.append(lab)
    return out


def conservative_score(
    label: str, table: dict[str, float] | None = None, default: float = DEFAULT_CONSERVATIVE_SCORE
) -> float:
    """Conservative traversability in [0, 1] of an unmatched object of class `label`.

    Looks the normalised label up in `table` (default `CONSERVATIVE_SCORES`, whose keys are
    normalised too); `default` otherwise.
    """
    table = CONSERVATIVE_SCORES if table is None else table
    key = normalize_label(label)
    for k, v in table.items():
        if normalize_label(k) == key:
            return float(v)
    return float(default)
