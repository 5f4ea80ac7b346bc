"""Parsing what real VLMs return into a valid `JudgeAnswer`.

Replies come with prose around the JSON, in code fences, with trailing commas, numbers as
strings, scores out of range, unknown object indices, missing fields or duplicated labels.
The rules, in one place:

* Extraction: the reply is cut to `MAX_TEXT_CHARS`; the first JSON object (or array) found in
  a code fence, the whole text, or at one of the first `MAX_JSON_STARTS` braces is used.
  Trailing commas and Python's True/False/None are repaired. No JSON at all, or JSON with
  none of the query's fields -> `JudgeParseError`, the only error raised.
* Values: numbers may be strings ("0.8", "80%"); non-finite or non-numeric values count as
  missing. Scores are clamped to [0, 1], zone scores to [0, 10], radii to [0, MAX_RADIUS] m.
* Identity: object indices must be integers in [0, n_objects) (also "#3", "3", 3.0); others
  are dropped, as are self-pairs and repeated pairs. A repeated surface label or object
  index keeps the lowest score (the conservative reading), the widest radius and any
  obstacle flag.
* Defaults for a missing or unusable part (listed in `JudgeAnswer.defaulted`): surfaces ->
  none (M^T takes the config's `unlabelled_terrain_score`, 0: unsafe); objects -> none (the
  converter fills every detection from its label class, conservatively); an object without
  an obstacle flag -> obstacle; heading -> every zone `NEUTRAL_ZONE_SCORE`; gaps -> none (M^P
  only boosts, so no gap is the safe reading). A zone list of the wrong length counts as
  missing; a non-numeric zone takes the mean of the valid ones.
* Instruction-level keep-away classes ("keep_away": [{"label", "distance"}], `JudgeAnswer.
  keep_away`) are optional and never raise: an entry without a class or a positive distance
  is dropped, distances are capped at MAX_RADIUS, a repeated class keeps its largest one.
* Instruction-level pass-between classes ("pair_classes": ["<kind of object>"], `JudgeAnswer.
  pair_classes`) are optional and never raise: entries that are no label are dropped, a
  repeated class is kept once.
* The instruction's yield distance ("yield_distance": <metres>, `JudgeAnswer.yield_distance`)
  is optional and never raises: anything but a positive number (or a {"distance"} entry)
  reads as no yield, and a distance is capped at MAX_RADIUS.
* Sizes: at most `MAX_ITEMS` entries per list are read, `MAX_SURFACES` surfaces and
  `MAX_GAPS` gaps kept, labels cut to 64 characters.
"""

from __future__ import annotations

import json
import logging
import math
import numbers
import re
from collections.abc import Callable, Iterable, Mapping
from typing import Any

import numpy as np

from recast_policy.judge.answer import (
    MAX_RADIUS,
    MAX_ZONE_SCORE,
    NEUTRAL_ZONE_SCORE,
    NUM_ZONES,
    JudgeAnswer,
    ObjectVerdict,
    SurfaceVerdict,
)
from recast_policy.judge.base import JudgeParseError
from recast_policy.judge.vocabulary import normalize_label

__all__ = [
    "MAX_GAPS",
    "MAX_ITEMS",
    "MAX_NAMED",
    "MAX_SURFACES",
    "MAX_TEXT_CHARS",
    "answer_from_dict",
    "extract_json",
    "parse_answer",
    "parse_gaps",
    "parse_heading",
    "parse_keep_away",
    "parse_named",
    "parse_pair_classes",
    "parse_through",
    "parse_traversability",
    "parse_yield_distance",
]

log = logging.getLogger(__name__)

MAX_TEXT_CHARS = 100_000
MAX_JSON_STARTS = 64
MAX_ITEMS = 1000
MAX_SURFACES = 32
MAX_GAPS = 64

_SURFACE_KEYS = ("surfaces", "surface", "terrain", "terrains", "ground")
_OBJECT_KEYS = ("objects", "obstacles", "object", "marks", "boxes")
_ZONE_KEYS = ("zones", "zone_scores", "heading", "headings", "zone", "scores")
_GAP_KEYS = ("gaps", "passable_gaps", "gap", "pairs", "passable_pairs", "passable")
_THROUGH_KEYS = ("through", "pass_between", "instructed_pair", "instructed_gap")
_NAMED_KEYS = ("named", "instructed", "instructed_objects", "named_objects")
MAX_NAMED = 8
_KEEP_AWAY_KEYS = ("keep_away", "keep_away_from", "keep_distance_from", "stay_away_from")
_KEEP_LABEL_KEYS = ("label", "object", "class", "name", "type")
_YIELD_KEYS = ("yield_distance", "yield_distance_m", "yield_to_people", "yield_radius")
_KEEP_DISTANCE_KEYS = ("distance", "distance_m", "metres", "meters", "m", "radius")
MAX_KEEP_AWAY = 8
_PAIR_CLASS_KEYS = ("pair_classes", "pass_between_classes", "pair_class", "pass_between_class")
_LABEL_KEYS = ("label", "name", "surface", "terrain", "class", "type")
_SCORE_KEYS = ("score", "traversability", "value", "s", "cost_score")
_INDEX_KEYS = ("index", "id", "idx", "mark", "object", "number", "i")
_RADIUS_KEYS = ("radius", "radius_m", "keep_distance", "distance", "clearance")
_OBSTACLE_KEYS = ("obstacle", "is_obstacle")

_FENCE = re.compile(r"```(?:[A-Za-z0-9_-]*)[ \t]*\n?(.*?)```", re.DOTALL)
_TRAILING_COMMA = re.compile(r",\s*([}\]])")
_PY_LITERALS = re.compile(r"(?<![\"\w])(True|False|None)(?![\"\w])")
_INDEX_TEXT = re.compile(
    r"^\s*(?:#|no\.?\s*|object\s*|obj\s*|mark\s*|box\s*)?[\[(]?\s*(\d{1,9})\s*[\])]?\s*$", re.IGNORECASE
)
_TRUE = frozenset({"true", "yes", "y", "1", "obstacle"})
_FALSE = frozenset({"false", "no", "n", "0", "none"})


# -- extraction -----------------------------------------------------------------------------
def _loads(s: str) -> Any:
    try:
        return json.loads(s)
    except (ValueError, RecursionError):
        pass
    fixed = _PY_LITERALS.sub(lambda m: {"True": "true", "False": "false", "None": "null"}[m.group(1)], s)
    fixed = _TRAILING_COMMA.sub(r"\1", fixed)
    try:
        return json.loads(fixed)
    except (ValueError, RecursionError):
        return None


def _raw_decode_from(text: str, start: int, repair: bool = True) -> Any:
    dec = json.JSONDecoder()
    try:
        obj, _ = dec.raw_decode(text, start)
        return obj
    except (ValueError, RecursionError):
        if not repair:
            return None
    # Repair once, on the rest of the text from this brace.
    rest = _TRAILING_COMMA.sub(r"\1", text[start:])
    rest = _PY_LITERALS.sub(lambda m: {"True": "true", "False": "false", "None": "null"}[m.group(1)], rest)
    try:
        obj, _ = dec.raw_decode(rest, 0)
        return obj
    except (ValueError, RecursionError):
        return None


def extract_json(text: object) -> Any:
    """The first JSON value (dict or list) in a VLM reply.

    Accepts a str, bytes, or an already parsed dict/list (returned as is).

    Raises:
        JudgeParseError: no JSON object or array is found.
    """
    if isinstance(text, Mapping | list):
        return text
    if isinstance(text, bytes | bytearray):
        text = bytes(text[: 4 * MAX_TEXT_CHARS]).decode("utf-8", errors="replace")
    if not isinstance(text, str):
        raise JudgeParseError(f"a reply must be text, got {type(text).__name__}")
    if len(text) > MAX_TEXT_CHARS:
        log.warning("judge reply of %d characters cut to %d", len(text), MAX_TEXT_CHARS)
        text = text[:MAX_TEXT_CHARS]
    candidates = [m.group(1) for m in _FENCE.finditer(text)][:8]
    candidates.append(text)
    for c in candidates:
        obj = _loads(c.strip())
        if isinstance(obj, str):  # JSON encoded twice
            obj = _loads(obj[:MAX_TEXT_CHARS])
        if isinstance(obj, dict | list):
            return obj
    starts = [m.start() for m in re.finditer(r"[{\[]", text)]
    # Objects first: a reply's prose may hold brackets ("[see zone 3]").
    starts = sorted(starts, key=lambda k: (text[k] != "{", k))[:MAX_JSON_STARTS]
    for n, k in enumerate(starts):
        obj = _raw_decode_from(text, k, repair=n < 8)
        if isinstance(obj, dict) or (isinstance(obj, list) and obj):
            return obj
    raise JudgeParseError(f"no JSON found in the judge's reply ({len(text)} characters)")


def _find(obj: Any, keys: Iterable[str], depth: int = 2) -> tuple[bool, Any]:
    """Look `keys` up in a dict, descending at most `depth` levels through wrapper dicts
    ({"answer": {...}}). Keys match case-insensitively."""
    if not isinstance(obj, Mapping):
        return False, None
    lowered = {str(k).strip().lower(): v for k, v in list(obj.items())[:MAX_ITEMS]}
    for k in keys:
        if k in lowered:
            return True, lowered[k]
    if depth > 0:
        for v in lowered.values():
            if isinstance(v, Mapping):
                found, val = _find(v, keys, depth - 1)
                if found:
                    return True, val
    return False, None


# -- values ---------------------------------------------------------------------------------
def _number(x: Any) -> float | None:
    """A finite float from a number or numeric string ("0.8", " 80% "); else None."""
    if isinstance(x, bool | np.bool_):
        return None
    if isinstance(x, numbers.Real):  # int, float and numpy scalars
        v = float(x) if abs(x) < 1e300 else math.inf
    elif isinstance(x, str) and len(x) <= 32:
        s = x.strip()
        pct = s.endswith("%")
        try:
            v = float(s.rstrip("%").strip())
        except ValueError:
            return None
        if pct:
            v /= 100.0
    elif isinstance(x, Mapping):
        found, val = _find(x, _SCORE_KEYS, depth=0)
        return _number(val) if found and not isinstance(val, Mapping) else None
    else:
        return None
    return v if math.isfinite(v) else None


def _clamp(v: float, lo: float, hi: float) -> float:
    return min(max(v, lo), hi)


def _index(x: Any, n_objects: int) -> int | None:
    if isinstance(x, bool | np.bool_):
        return None
    if isinstance(x, numbers.Integral):
        i = int(x)
    elif isinstance(x, numbers.Real):
        x = float(x)
        if not (math.isfinite(x) and x == int(x)):
            return None
        i = int(x)
    elif isinstance(x, str) and len(x) <= 32:
        m = _INDEX_TEXT.match(x)
        if m is None:
            return None
        i = int(m.group(1))
    else:
        return None
    return i if 0 <= i < n_objects else None


def _flag(x: Any) -> bool | None:
    if isinstance(x, bool | np.bool_):
        return bool(x)
    if isinstance(x, numbers.Integral):
        return x != 0
    if isinstance(x, numbers.Real) and math.isfinite(float(x)):
        return x != 0
    if isinstance(x, str):
        s = x.strip().lower()
        if s in _TRUE:
            return True
        if s in _FALSE:
            return False
    return None


def _label(x: Any) -> str | None:
    if isinstance(x, str):
        s = normalize_label(x[:256])
        return s or None
    return None


def _entries(value: Any, entry_keys: tuple[str, ...]) -> list[tuple[Any, Any]]:
    """(key, payload) pairs of a list of entries or a {key: payload} mapping; a mapping that
    is itself one entry (it has one of `entry_keys`) counts as a list of one."""
    if isinstance(value, Mapping) and _find(value, entry_keys, depth=0)[0]:
        value = [value]
    if isinstance(value, Mapping):
        return [(k, v) for k, v in list(value.items())[:MAX_ITEMS]]
    if isinstance(value, list):
        out = []
        for e in value[:MAX_ITEMS]:
            if isinstance(e, list | tuple) and len(e) >= 2 and not isinstance(e[0], list | dict):
                out.append((e[0], e[1] if len(e) == 2 else list(e[1:])))
            else:
                out.append((None, e))
        return out
    return []


# -- parts ----------------------------------------------------------------------------------
def _surfaces(value: Any) -> tuple[SurfaceVerdict, ...] | None:
    if not isinstance(value, Mapping | list):
        return None
    best: dict[str, float] = {}
    for key, payload in _entries(value, _LABEL_KEYS):
        label = _label(key)
        score = _number(payload)
        if isinstance(payload, Mapping):
            found, lab = _find(payload, _LABEL_KEYS, depth=0)
            label = _label(lab) if found and label is None else label
        elif label is None:
            label = _label(payload)  # a bare label with no score
        if label is None:
            continue
        # A named surface whose score is missing or not a number is scored 0 (conservative).
        s = 0.0 if score is None else _clamp(score, 0.0, 1.0)
        best[label] = min(s, best.get(label, 1.0))
    if len(best) > MAX_SURFACES:
        log.warning("judge named %d surfaces; keeping the first %d", len(best), MAX_SURFACES)
    return tuple(SurfaceVerdict(k, v) for k, v in list(best.items())[:MAX_SURFACES])


def _objects(value: Any, n_objects: int) -> tuple[ObjectVerdict, ...] | None:
    if not isinstance(value, Mapping | list):
        return None
    merged: dict[int, ObjectVerdict] = {}
    entries = _entries(value, _INDEX_KEYS)
    dropped = 0
    for key, payload in entries:
        idx = _index(key, n_objects) if key is not None else None
        score = radius = None
        obstacle = True
        label = ""
        if isinstance(payload, Mapping):
            if idx is None:
                found, raw_idx = _find(payload, _INDEX_KEYS, depth=0)
                idx = _index(raw_idx, n_objects) if found else None
            score = _number(payload)
            found, r = _find(payload, _RADIUS_KEYS, depth=0)
            radius = _number(r) if found else None
            found, fl = _find(payload, _OBSTACLE_KEYS, depth=0)
            flag = _flag(fl) if found else None
            obstacle = True if flag is None else flag
            found, lab = _find(payload, ("label", "name", "class"), depth=0)
            label = (_label(lab) or "") if found else ""
        elif isinstance(payload, list) and payload:  # [index, score, obstacle?]
            score = _number(payload[0])
            flag = _flag(payload[1]) if len(payload) > 1 else None
            obstacle = True if flag is None else flag
        else:
            score = _number(payload)
        if idx is None or score is None:
            dropped += 1
            continue  # unknown index, or no usable score: the converter's default applies
        rad = 0.0 if radius is None else _clamp(radius, 0.0, MAX_RADIUS)
        v = ObjectVerdict(idx, _clamp(score, 0.0, 1.0), obstacle, rad, label)
        if idx in merged:
            old = merged[idx]
            v = ObjectVerdict(
                idx,
                min(old.score, v.score),
                old.obstacle or v.obstacle,
                max(old.radius, v.radius),
                old.label or v.label,
            )
        merged[idx] = v
    if dropped:
        log.debug(
            "judge objects: dropped %d of %d entries (index outside [0, %d) or no usable score)",
            dropped,
            len(entries),
            n_objects,
        )
    return tuple(merged[k] for k in sorted(merged))


def _zones(value: Any) -> tuple[float, ...] | None:
    if isinstance(value, Mapping):
        # {"0": 3, ..., "6": 9} or {"zone_0": 3, ...}: order by the number in the key.
        keyed = []
        for k, v in list(value.items())[:MAX_ITEMS]:
            m = re.search(r"\d+", str(k)[:32])
            if m is not None:
                keyed.append((int(m.group()), v))
        keyed.sort(key=lambda kv: kv[0])
        if [k for k, _ in keyed] not in (list(range(NUM_ZONES)), list(range(1, NUM_ZONES + 1))):
            return None
        value = [v for _, v in keyed]
    if not isinstance(value, list) or len(value) != NUM_ZONES:
        return None
    nums = [_number(v) for v in value]
    nums = [None if v is None else _clamp(v, 0.0, MAX_ZONE_SCORE) for v in nums]
    valid = [v for v in nums if v is not None]
    if not valid:
        return None
    fill = _clamp(sum(valid) / len(valid), 0.0, MAX_ZONE_SCORE)
    return tuple(fill if v is None else v for v in nums)


def _pair(e: Any, n_objects: int) -> tuple[int, int] | None:
    if isinstance(e, Mapping):
        vals = list(e.values())[:4]
        if len(vals) == 1 and isinstance(vals[0], list | tuple):
            return _pair(vals[0], n_objects)
        found, p = _find(e, ("pair", "objects", "indices"), depth=0)
        if found:
            return _pair(p, n_objects)
        e = vals[:2]
    elif isinstance(e, str):
        nums = re.findall(r"\d+", e[:64])
        e = [int(x) for x in nums] if len(nums) == 2 else None
    if not isinstance(e, list | tuple) or len(e) != 2:
        return None
    i, j = _index(e[0], n_objects), _index(e[1], n_objects)
    if i is None or j is None or i == j:
        return None
    return (min(i, j), max(i, j))


def _gaps(value: Any, n_objects: int) -> tuple[tuple[int, int], ...] | None:
    if not isinstance(value, list):
        return None
    out: dict[tuple[int, int], None] = {}
    for e in value[:MAX_ITEMS]:
        p = _pair(e, n_objects)
        if p is not None:
            out[p] = None
    if len(out) > MAX_GAPS:
        log.warning("judge named %d gaps; keeping the first %d", len(out), MAX_GAPS)
    return tuple(list(out)[:MAX_GAPS])


def _n(n_objects: int) -> int:
    if isinstance(n_objects, bool) or not isinstance(n_objects, int) or n_objects < 0:
        raise ValueError(f"n_objects must be an int >= 0, got {n_objects!r}")
    return n_objects


# -- queries --------------------------------------------------------------------------------
def parse_traversability(
    text: object, n_objects: int
) -> tuple[tuple[SurfaceVerdict, ...], tuple[ObjectVerdict, ...], frozenset[str]]:
    """The traversability query's reply -> (surfaces, objects, defaulted parts).

    Raises:
        JudgeParseError: no JSON, or neither surfaces nor objects in it.
    """
    n = _n(n_objects)
    obj = extract_json(text)
    fs, sv = _find(obj, _SURFACE_KEYS)
    fo, ov = _find(obj, _OBJECT_KEYS)
    surfaces = _surfaces(sv) if fs else None
    objects = _objects(ov, n) if fo else None
    if surfaces is None and objects is None:
        raise JudgeParseError("the traversability reply names neither surfaces nor objects")
    defaulted = set()
    if surfaces is None:
        defaulted.add("surfaces")
    if objects is None:
        defaulted.add("objects")
    return surfaces or (), objects or (), frozenset(defaulted)


def parse_heading(text: object) -> tuple[float, ...]:
    """The heading query's reply -> 7 zone scores on 0..10 (left to right).

    Raises:
        JudgeParseError: no JSON, or no usable list of 7 zone scores in it.
    """
    obj = extract_json(text)
    found, value = _find(obj, _ZONE_KEYS)
    zones = _zones(value if found else obj)
    if zones is None:
        raise JudgeParseError(f"the heading reply holds no list of {NUM_ZONES} zone scores")
    return zones


def parse_gaps(text: object, n_objects: int) -> tuple[tuple[int, int], ...]:
    """The passable-gap query's reply -> pairs (i, j), i < j, both in [0, n_objects).

    Raises:
        JudgeParseError: no JSON, or no list of gaps in it ({"gaps": []} is a valid answer).
    """
    n = _n(n_objects)
    obj = extract_json(text)
    found, value = _find(obj, _GAP_KEYS)
    gaps = _gaps(value if found else obj, n)
    if gaps is None:
        raise JudgeParseError("the gap reply holds no list of object pairs")
    return gaps


def _named(value: Any, n_objects: int) -> tuple[int, ...]:
    if isinstance(value, str):
        value = [int(x) for x in re.findall(r"\d+", value[:64])]
    elif not isinstance(value, list | tuple):
        value = [value]
    out: list[int] = []
    for e in list(value)[:MAX_ITEMS]:
        if isinstance(e, Mapping):
            _, e = _find(e, _INDEX_KEYS, depth=0)
        i = _index(e, n_objects)
        if i is not None and i not in out:
            out.append(i)
            if len(out) == MAX_NAMED:
                break
    return tuple(sorted(out))


def _part[T](obj: Any, keys: tuple[str, ...], read: Callable[[Any], T], empty: T) -> T:
    """An optional part of a parsed reply: `read` of the value under one of `keys`, or `empty`
    when the part is missing or null."""
    found, value = _find(obj, keys)
    return read(value) if found and value is not None else empty


def _optional[T](text: object, keys: tuple[str, ...], read: Callable[[Any], T], empty: T) -> T:
    """`_part` of a reply's text; `empty` when the reply is garbage (never raises)."""
    try:
        obj = extract_json(text)
    except JudgeParseError:
        return empty
    return _part(obj, keys, read, empty)


def parse_named(text: object, n_objects: int) -> tuple[int, ...]:
    """The gap reply's optional "named" list (the visible members of the instruction's
    pass-between pair, `JudgeAnswer.named`); never raises (missing or malformed entries are
    dropped, an index outside the marks included)."""
    n = _n(n_objects)
    return _optional(text, _NAMED_KEYS, lambda v: _named(v, n), ())


def _keep_away(value: Any) -> tuple[tuple[str, float], ...]:
    """(class, metres) entries of a "keep_away" value: a list of {"label", "distance"} entries
    or [label, distance] pairs, or a {label: distance} mapping. An entry without a class or a
    positive number is dropped; a distance above `MAX_RADIUS` is capped there; a class named
    twice keeps its largest distance."""
    best: dict[str, float] = {}
    entries = _entries(value, _KEEP_LABEL_KEYS)
    dropped = 0
    for k, (key, payload) in enumerate(entries):
        label, dist = _label(key), None
        if isinstance(payload, Mapping):
            found, lab = _find(payload, _KEEP_LABEL_KEYS, depth=0)
            label = _label(lab) if found and label is None else label
            found, val = _find(payload, _KEEP_DISTANCE_KEYS, depth=0)
            dist = _number(val) if found and not isinstance(val, Mapping) else None
        else:
            dist = _number(payload)
        if label is None or dist is None or dist <= 0.0:
            dropped += 1
            continue
        best[label] = max(best.get(label, 0.0), min(dist, MAX_RADIUS))
        if len(best) == MAX_KEEP_AWAY:
            if k + 1 < len(entries):
                log.warning(
                    "judge named %d keep-away classes; ignoring the %d entries after them",
                    MAX_KEEP_AWAY,
                    len(entries) - k - 1,
                )
            break
    if dropped:
        log.debug("judge keep_away: dropped %d entries without a class or a positive distance", dropped)
    return tuple(best.items())


def parse_keep_away(text: object) -> tuple[tuple[str, float], ...]:
    """The traversability reply's optional "keep_away" list (object classes the instruction
    keeps the robot away from, with the distance, `JudgeAnswer.keep_away`); never raises
    (missing or malformed entries are dropped)."""
    return _optional(text, _KEEP_AWAY_KEYS, _keep_away, ())


def _pair_classes(value: Any) -> tuple[str, ...]:
    """Labels of a "pair_classes" value: a string, a list of strings or of {"label"} entries;
    anything that is no label is dropped, a repeated class kept once."""
    if isinstance(value, str | Mapping):
        value = [value]
    elif not isinstance(value, list | tuple):
        return ()
    out: list[str] = []
    for e in list(value)[:MAX_ITEMS]:
        if isinstance(e, Mapping):
            _, e = _find(e, _KEEP_LABEL_KEYS, depth=0)
        label = _label(e)
        if label is not None and label not in out:
            out.append(label)
            if len(out) == MAX_NAMED:
                break
    return tuple(out)


def parse_pair_classes(text: object) -> tuple[str, ...]:
    """The gap reply's optional "pair_classes" list (the object classes the instruction asks
    the robot to pass between, `JudgeAnswer.pair_classes`); never raises."""
    return _optional(text, _PAIR_CLASS_KEYS, _pair_classes, ())


def _yield_distance(value: Any) -> float:
    """Metres of a "yield_distance" value: a number, a numeric string or a {"distance"} entry;
    anything else, or a number that is not positive, is no yield (0); capped at `MAX_RADIUS`."""
    raw = value
    if isinstance(value, Mapping):
        found, value = _find(value, _KEEP_DISTANCE_KEYS, depth=0)
        if not found or isinstance(value, Mapping):
            log.debug("judge yield_distance %.80r has no usable distance; reading it as no yield", raw)
            return 0.0
    dist = _number(value)
    if dist is not None and dist > 0.0:
        return min(dist, MAX_RADIUS)
    if dist != 0.0:  # an explicit 0 is a plain "no yield"
        log.debug("judge yield_distance %.80r is not a positive number; reading it as no yield", raw)
    return 0.0


def parse_yield_distance(text: object) -> float:
    """The traversability reply's optional "yield_distance" (how far from people the
    instruction asks the robot to give way, `JudgeAnswer.yield_distance`; 0 for none); never
    raises."""
    return _optional(text, _YIELD_KEYS, _yield_distance, 0.0)


def parse_through(text: object, n_objects: int) -> tuple[int, int] | None:
    """The gap reply's optional "through" pair (the instruction's pass-between pair) or None;
    never raises (a missing, null or malformed pair is simply no pair)."""
    n = _n(n_objects)
    return _optional(text, _THROUGH_KEYS, lambda v: _pair(v, n), None)


def answer_from_dict(obj: object, n_objects: int) -> JudgeAnswer:
    """A combined reply (all three queries in one JSON, or a recorded `JudgeAnswer.to_dict`)
    -> `JudgeAnswer`; parts that are missing or unusable take their defaults.

    Raises:
        JudgeParseError: none of the four parts is present.
    """
    n = _n(n_objects)
    obj = extract_json(obj)
    parts = {
        "surfaces": _find(obj, _SURFACE_KEYS),
        "objects": _find(obj, _OBJECT_KEYS),
        "heading": _find(obj, _ZONE_KEYS),
        "gaps": _find(obj, _GAP_KEYS),
    }
    if not any(found for found, _ in parts.values()):
        raise JudgeParseError("the reply names none of surfaces, objects, zones or gaps")
    surfaces = _surfaces(parts["surfaces"][1]) if parts["surfaces"][0] else None
    objects = _objects(parts["objects"][1], n) if parts["objects"][0] else None
    zones = _zones(parts["heading"][1]) if parts["heading"][0] else None
    gaps = _gaps(parts["gaps"][1], n) if parts["gaps"][0] else None
    defaulted = {
        name
        for name, val in (("surfaces", surfaces), ("objects", objects), ("heading", zones), ("gaps", gaps))
        if val is None
    }
    # A recorded answer carries its own defaulted list: keep what was defaulted at the source.
    found, rec = _find(obj, ("defaulted",), depth=0)
    if found and isinstance(rec, list):
        defaulted |= {p for p in rec[:8] if p in ("surfaces", "objects", "heading", "gaps")}
    return JudgeAnswer(
        surfaces=surfaces or (),
        objects=objects or (),
        zone_scores=zones or (NEUTRAL_ZONE_SCORE,) * NUM_ZONES,
        gaps=gaps or (),
        defaulted=frozenset(defaulted),
        through=_part(obj, _THROUGH_KEYS, lambda v: _pair(v, n), None),
        named=_part(obj, _NAMED_KEYS, lambda v: _named(v, n), ()),
        keep_away=_part(obj, _KEEP_AWAY_KEYS, _keep_away, ()),
        pair_classes=_part(obj, _PAIR_CLASS_KEYS, _pair_classes, ()),
        yield_distance=_part(obj, _YIELD_KEYS, _yield_distance, 0.0),
    )


def parse_answer(
    traversability: object,
    heading: object | None,
    gaps: object | None,
    n_objects: int,
) -> JudgeAnswer:
    """The three replies of one frame -> `JudgeAnswer`.

    The traversability reply is required (it feeds M^T and M^C); a heading or gap reply
    that is None or garbage falls back to its default, logged and named in `defaulted`.

    Raises:
        JudgeParseError: the traversability reply is garbage.
    """
    surfaces, objects, defaulted = parse_traversability(traversability, n_objects)
    keep_away = parse_keep_away(traversability)
    yield_distance = parse_yield_distance(traversability)
    dflt = set(defaulted)
    zones: tuple[float, ...] = (NEUTRAL_ZONE_SCORE,) * NUM_ZONES
    pairs: tuple[tuple[int, int], ...] = ()
    try:
        if heading is None:
            raise JudgeParseError("no heading reply")
        zones = parse_heading(heading)
    except JudgeParseError as err:
        log.warning("heading query: %s; using neutral zones", err)
        dflt.add("heading")
    through, named, classes = None, (), ()
    try:
        if gaps is None:
            raise JudgeParseError("no gap reply")
        gap_obj = extract_json(gaps)
        pairs = parse_gaps(gap_obj, n_objects)
        n = _n(n_objects)
        through = _part(gap_obj, _THROUGH_KEYS, lambda v: _pair(v, n), None)
        named = _part(gap_obj, _NAMED_KEYS, lambda v: _named(v, n), ())
        classes = _part(gap_obj, _PAIR_CLASS_KEYS, _pair_classes, ())
    except JudgeParseError as err:
        log.warning("gap query: %s; using no gaps", err)
        dflt.add("gaps")
    return JudgeAnswer(
        surfaces,
        objects,
        zones,
        pairs,
        frozenset(dflt),
        through=through,
        named=named,
        keep_away=keep_away,
        pair_classes=classes,
        yield_distance=yield_distance,
    )
