import json
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from recast_policy.judge import (
    NEUTRAL_ZONE_SCORE,
    JudgeAnswer,
    JudgeParseError,
    ObjectVerdict,
    SurfaceVerdict,
    answer_from_dict,
    extract_json,
    parse_answer,
    parse_gaps,
    parse_heading,
    parse_traversability,
)
from recast_policy.judge.answer import MAX_RADIUS
from recast_policy.judge.parse import (
    MAX_GAPS,
    MAX_SURFACES,
    parse_keep_away,
    parse_pair_classes,
    parse_yield_distance,
)

GOOD_TRAV = {
    "surfaces": [{"label": "carpet", "score": 1.0}, {"label": "rug", "score": 0.0}],
    "objects": [
        {"index": 0, "label": "chair", "score": 0.0, "obstacle": True, "radius": 0},
        {"index": 1, "label": "rug", "score": 1.0, "obstacle": False},
    ],
}


def test_good_reply_in_prose_and_fences():
    text = "Sure! Here is my analysis.\n```json\n" + json.dumps(GOOD_TRAV) + "\n```\nLet me know."
    surfaces, objects, defaulted = parse_traversability(text, 2)
    assert surfaces == (SurfaceVerdict("carpet", 1.0), SurfaceVerdict("rug", 0.0))
    assert objects == (ObjectVerdict(0, 0.0, True, 0.0, "chair"), ObjectVerdict(1, 1.0, False, 0.0, "rug"))
    assert defaulted == frozenset()
    # Bare JSON, JSON after prose without a fence, wrapped in {"answer": ...}, encoded twice.
    for variant in (
        json.dumps(GOOD_TRAV),
        "The answer is " + json.dumps(GOOD_TRAV) + " as requested.",
        json.dumps({"answer": GOOD_TRAV}),
        json.dumps(json.dumps(GOOD_TRAV)),
    ):
        assert parse_traversability(variant, 2)[:2] == (surfaces, objects)


def test_repairs_trailing_commas_and_python_literals():
    text = '{\'x\': 1}\n{"surfaces": {"carpet": 1,}, "objects": [[0, 0.2, False],],}'
    surfaces, objects, _ = parse_traversability(text, 1)
    assert surfaces == (SurfaceVerdict("carpet", 1.0),)
    assert objects == (ObjectVerdict(0, 0.2, False, 0.0, ""),)
    assert parse_traversability('{"objects": [{"index": 0, "score": 0.5, "obstacle": True}]}', 1)[1][
        0
    ].obstacle


def test_wrong_types_and_out_of_range_values_are_clamped():
    text = json.dumps(
        {
            "surfaces": {"Carpet ": "80%", "GRAVEL": 7, "ice": -2, "mud": "slippery", "sand": float("inf")},
            "objects": {
                "#0": {"score": "1.5", "radius": 99, "obstacle": "yes"},
                "1": {"score": -0.5, "radius": -3, "obstacle": "no"},
                "2": 0.3,
            },
        }
    )
    surfaces, objects, _ = parse_traversability(text, 3)
    assert dict((s.label, s.score) for s in surfaces) == {
        "carpet": 0.8,
        "gravel": 1.0,
        "ice": 0.0,
        "mud": 0.0,  # a named surface without a usable score is unsafe
        "sand": 0.0,
    }
    assert objects == (
        ObjectVerdict(0, 1.0, True, 5.0, ""),
        ObjectVerdict(1, 0.0, False, 0.0, ""),
        ObjectVerdict(2, 0.3, True, 0.0, ""),
    )


def test_unknown_indices_are_dropped_and_duplicates_merged():
    text = json.dumps(
        {
            "surfaces": [["tile", 0.9], ["Tile", 0.4], ["tile", 0.7]],
            "objects": [
                {"index": -1, "score": 0},
                {"index": 3, "score": 0},
                {"index": "chair", "score": 0},
                {"index": 1.5, "score": 0},
                {"index": True, "score": 0},
                {"index": 1, "score": 0.8, "radius": 0.5, "obstacle": False},
                {"index": "1", "score": 0.6, "radius": 1.0, "obstacle": True},
                {"index": 2},  # no score: no verdict
            ],
        }
    )
    surfaces, objects, _ = parse_traversability(text, 3)
    assert surfaces == (SurfaceVerdict("tile", 0.4),)  # the lowest score of a repeated label
    assert objects == (ObjectVerdict(1, 0.6, True, 1.0, ""),)


def test_missing_parts_take_their_defaults():
    surfaces, objects, defaulted = parse_traversability('{"surfaces": [{"label": "grass", "score": 0.5}]}', 4)
    assert objects == () and defaulted == {"objects"}
    surfaces, objects, defaulted = parse_traversability('{"objects": []}', 4)
    assert surfaces == () and defaulted == {"surfaces"}
    a = parse_answer(json.dumps(GOOD_TRAV), "I cannot tell.", None, 2)
    assert a.zone_scores == (NEUTRAL_ZONE_SCORE,) * 7 and a.gaps == ()
    assert a.defaulted == {"heading", "gaps"}
    a = parse_answer(json.dumps(GOOD_TRAV), '{"zones": [0, 1, 2, 3, 4, 5, 6]}', '{"gaps": [[0, 1]]}', 2)
    assert a.defaulted == frozenset() and a.zone_scores == (0, 1, 2, 3, 4, 5, 6) and a.gaps == ((0, 1),)


@pytest.mark.parametrize(
    "text",
    [
        "",
        "   ",
        "no json here",
        "{",
        '{"surfaces": ',
        "[]",
        '{"foo": 1}',
        "null",
        "42",
        '"text"',
        "}{][",
        None,
        5,
    ],
)
def test_garbage_raises_one_error_type(text):
    with pytest.raises(JudgeParseError):
        parse_traversability(text, 3)
    with pytest.raises(JudgeParseError):
        parse_heading(text)
    if text == "[]":
        assert parse_gaps(text, 3) == ()  # a bare empty list is a valid "no gaps"
    else:
        with pytest.raises(JudgeParseError):
            parse_gaps(text, 3)
    assert issubclass(JudgeParseError, ValueError)


def test_heading_formats_and_clamping():
    assert parse_heading('{"zones": [0, 2, 4, 6, 8, 10, 12]}') == (0, 2, 4, 6, 8, 10, 10)
    assert parse_heading("[1, 1, 1, 9, 1, 1, 1]") == (1, 1, 1, 9, 1, 1, 1)
    assert parse_heading(
        '{"zones": {"zone_6": 6, "zone_0": 0, "zone_1": 1, "zone_2": 2, "zone_3": 3, '
        '"zone_4": 4, "zone_5": 5}}'
    ) == (0, 1, 2, 3, 4, 5, 6)
    z = parse_heading('{"zones": [2, "x", 4, null, 6, -5, "8"]}')  # invalid entries: the valid mean
    assert z == (2, 4.0, 4, 4.0, 6, 0, 8)
    for bad in ('{"zones": [1, 2, 3]}', '{"zones": [1, 2, 3, 4, 5, 6, 7, 8]}', '{"zones": ["a"] }'):
        with pytest.raises(JudgeParseError):
            parse_heading(bad)


def test_gap_pairs_are_validated():
    text = '{"gaps": [[0, 1], [1, 0], [2, 2], [0, 9], "3 and 1", {"a": 0, "b": 3}, {"pair": [2, 3]}, [1]]}'
    assert parse_gaps(text, 4) == ((0, 1), (1, 3), (0, 3), (2, 3))
    assert parse_gaps('{"gaps": []}', 4) == ()
    many = json.dumps({"gaps": [[i, i + 1] for i in range(200)]})
    assert len(parse_gaps(many, 300)) == MAX_GAPS


def test_huge_and_deeply_nested_inputs_are_bounded():
    # Sizes that a parser with super-linear scanning or unbounded recursion would not finish
    # (the suite's own time limit catches that; no wall-clock assertion here).
    huge = json.dumps(GOOD_TRAV) + " " + "blah { [ " * 200_000
    assert parse_traversability(huge, 2)[0][0].label == "carpet"
    with pytest.raises(JudgeParseError):
        parse_traversability("[" * 200_000, 2)
    with pytest.raises(JudgeParseError):
        parse_traversability('{"a":' * 50_000, 2)
    nested = {"surfaces": [{"label": "tile", "score": 1.0}], "objects": {"0": 0.0}}
    for _ in range(300):
        nested = {"x": nested}
    with pytest.raises(JudgeParseError):
        parse_traversability(json.dumps(nested), 1)  # wrapper search is depth-bounded
    many = {"surfaces": {f"s{i}": 0.5 for i in range(1500)}, "objects": [[i, 0] for i in range(1500)]}
    surfaces, objects, _ = parse_traversability(json.dumps(many), 10_000)
    assert len(surfaces) == MAX_SURFACES and len(objects) == 1000


def test_answer_validation_and_round_trip():
    a = JudgeAnswer(
        surfaces=(SurfaceVerdict("tile", 0.5),),
        objects=(ObjectVerdict(2, 0.0, True, 1.5, "fence"),),
        zone_scores=(0, 1, 2, 3, 4, 5, 6),
        gaps=((0, 2),),
        defaulted=frozenset({"heading"}),
    )
    assert answer_from_dict(json.loads(json.dumps(a.to_dict())), 3) == a
    # Fewer detections at replay: verdicts and gaps on unknown objects are dropped.
    b = answer_from_dict(a.to_dict(), 2)
    assert b.objects == () and b.gaps == ()
    with pytest.raises(JudgeParseError):
        answer_from_dict({"nothing": 1}, 3)
    for bad in (
        {"surfaces": (SurfaceVerdict("tile", 1.5),)},
        {"surfaces": (SurfaceVerdict("tile", 0.5), SurfaceVerdict("tile", 0.2))},
        {"objects": (ObjectVerdict(0, 0.5, True, -1.0),)},
        {"objects": (ObjectVerdict(-1, 0.5),)},
        {"zone_scores": (1.0,) * 6},
        {"zone_scores": (11.0,) * 7},
        {"gaps": ((1, 1),)},
        {"gaps": ((2, 1),)},
        {"defaulted": frozenset({"everything"})},
    ):
        with pytest.raises(ValueError):
            JudgeAnswer(**bad)


def test_extract_json_accepts_parsed_objects_and_bytes():
    assert extract_json({"a": 1}) == {"a": 1}
    assert extract_json(b'xx {"a": 2} yy') == {"a": 2}


# -- fuzz -----------------------------------------------------------------------------------
_scalars = (
    st.none()
    | st.booleans()
    | st.integers(-(10**30), 10**30)
    | st.sampled_from([10**400, -(10**400), 2**63, 1e308])
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=12)
)
_keys = st.sampled_from(
    ["surfaces", "objects", "zones", "gaps", "label", "score", "index", "radius", "obstacle", "answer", "x"]
) | st.text(max_size=6)
_json = st.recursive(
    _scalars,
    lambda children: st.lists(children, max_size=8) | st.dictionaries(_keys, children, max_size=6),
    max_leaves=40,
)


def _check_answer_ranges(surfaces, objects, n):
    assert len({s.label for s in surfaces}) == len(surfaces)
    for s in surfaces:
        assert isinstance(s.label, str) and 0.0 <= s.score <= 1.0 and math.isfinite(s.score)
    assert len({o.index for o in objects}) == len(objects)
    for o in objects:
        assert 0 <= o.index < n and 0.0 <= o.score <= 1.0 and 0.0 <= o.radius <= 5.0
        assert isinstance(o.obstacle, bool)


def _run_all(reply, n):
    for fn in (
        lambda: _check_answer_ranges(*parse_traversability(reply, n)[:2], n),
        lambda: [0.0 <= z <= 10.0 for z in parse_heading(reply)],
        lambda: [0 <= i < j < n for i, j in parse_gaps(reply, n)],
        lambda: answer_from_dict(reply, n),  # JudgeAnswer validates its own ranges
    ):
        try:
            out = fn()
        except JudgeParseError:
            continue
        if isinstance(out, list):
            assert all(out)


@given(value=_json, n=st.integers(0, 5), prose=st.sampled_from(["", "Answer: ", "```json\n"]))
@settings(max_examples=100)
def test_fuzz_structures_never_raise_anything_else(value, n, prose):
    try:
        text = json.dumps(value)
    except (ValueError, OverflowError):
        text = repr(value)
    _run_all(prose + text + (" ```" if prose.startswith("```") else ""), n)
    if isinstance(value, dict | list):
        _run_all(value, n)


@given(text=st.text(max_size=300), n=st.integers(0, 4))
@settings(max_examples=150)
def test_fuzz_text_never_raises_anything_else(text, n):
    _run_all(text, n)
    _run_all('{"surfaces": ' + text, n)


@given(
    zones=st.lists(
        st.one_of(st.floats(allow_nan=True), st.text(max_size=4), st.none()), min_size=7, max_size=7
    ),
    gaps=st.lists(st.lists(st.integers(-3, 8), min_size=0, max_size=3), max_size=10),
)
def test_fuzz_near_valid_replies(zones, gaps):
    _run_all(json.dumps({"zones": zones, "gaps": gaps, "surfaces": {}, "objects": []}), 5)


_surface = st.fixed_dictionaries({"label": st.text(max_size=8) | _scalars, "score": _scalars})
_object = st.fixed_dictionaries(
    {
        "index": st.integers(-2, 7) | _scalars,
        "score": st.floats(-5, 5) | _scalars,
        "radius": st.floats(-10, 100) | _scalars,
        "obstacle": _scalars,
    }
)


@given(
    surfaces=st.lists(_surface, max_size=6) | st.dictionaries(st.text(max_size=6), _scalars, max_size=6),
    objects=st.lists(_object, max_size=8),
    n=st.integers(0, 6),
)
def test_fuzz_near_valid_traversability(surfaces, objects, n):
    text = json.dumps({"surfaces": surfaces, "objects": objects})
    got_surfaces, got_objects, _ = parse_traversability(text, n)  # a dict with both keys never raises
    _check_answer_ranges(got_surfaces, got_objects, n)
    # Every entry with a valid index and a finite numeric score gets a verdict.
    expected = {
        o["index"]
        for o in objects
        if type(o["index"]) is int
        and 0 <= o["index"] < n
        and type(o["score"]) in (int, float)
        and abs(o["score"]) < 1e300
        and math.isfinite(o["score"])
    }
    assert expected <= {o.index for o in got_objects}


def test_the_instructed_pair_is_read_from_the_gap_reply():
    trav = '{"surfaces": [], "objects": []}'
    a = parse_answer(trav, None, '{"gaps": [[0, 2]], "through": [2, 0]}', 3)
    assert a.gaps == ((0, 2),) and a.through == (0, 2)
    for bad in (
        '{"gaps": [], "through": [1, 1]}',
        '{"gaps": [], "through": [0, 9]}',
        '{"gaps": [], "through": "x"}',
    ):
        assert parse_answer(trav, None, bad, 3).through is None
    assert parse_answer(trav, None, '{"gaps": []}', 3).through is None
    assert parse_answer(trav, None, "garbage", 3).through is None
    back = answer_from_dict(json.loads(json.dumps(a.to_dict())), 3)
    assert back.through == (0, 2)
    with pytest.raises(ValueError, match="through"):
        JudgeAnswer(through=(2, 1))


def test_the_named_members_of_the_instructed_pair_are_read_from_the_gap_reply():
    trav = '{"surfaces": [], "objects": []}'
    a = parse_answer(trav, None, '{"gaps": [], "through": null, "named": [2, "#0", 2]}', 3)
    assert a.named == (0, 2) and a.through is None
    assert parse_answer(trav, None, '{"gaps": [], "instructed": [{"index": 1}]}', 3).named == (1,)
    assert parse_answer(trav, None, '{"gaps": [], "named": "object 1"}', 3).named == (1,)
    for bad in ('{"gaps": [], "named": [9, -1, "x", true]}', '{"gaps": [], "named": null}', '{"gaps": []}'):
        assert parse_answer(trav, None, bad, 3).named == ()
    assert parse_answer(trav, None, "garbage", 3).named == ()  # the gap reply defaulted
    back = answer_from_dict(json.loads(json.dumps(a.to_dict())), 3)
    assert back.named == (0, 2)
    assert "named" not in JudgeAnswer().to_dict()
    for bad_named in ((1, 1), (-1,)):
        with pytest.raises(ValueError, match="named"):
            JudgeAnswer(named=bad_named)


def test_the_instructions_pass_between_classes_are_read_from_the_gap_reply():
    trav = '{"surfaces": [], "objects": []}'
    a = parse_answer(trav, None, '{"gaps": [], "pair_classes": ["Plant", "plant", " box "]}', 3)
    assert a.pair_classes == ("plant", "box")
    assert parse_answer(trav, None, '{"gaps": [], "pair_classes": "stone"}', 3).pair_classes == ("stone",)
    assert parse_answer(trav, None, '{"gaps": [], "pair_classes": [{"label": "cone"}]}', 3).pair_classes == (
        "cone",
    )
    bads = ('{"gaps": [], "pair_classes": [1, null, ""]}', '{"gaps": [], "pair_classes": 3}', '{"gaps": []}')
    for bad in bads:
        assert parse_answer(trav, None, bad, 3).pair_classes == ()
    assert parse_answer(trav, None, "garbage", 3).pair_classes == ()  # the gap reply defaulted
    assert parse_pair_classes("garbage") == ()  # never raises
    assert parse_pair_classes('{"pass_between_classes": ["plant"]}') == ("plant",)
    back = answer_from_dict(json.loads(json.dumps(a.to_dict())), 3)
    assert back.pair_classes == ("plant", "box")
    assert "pair_classes" not in JudgeAnswer().to_dict()
    for bad_classes in (("plant", "plant"), ("",), (3,)):
        with pytest.raises(ValueError, match="pair_classes"):
            JudgeAnswer(pair_classes=bad_classes)


def test_the_instructions_keep_away_classes_are_read_from_the_traversability_reply():
    base = '{"surfaces": [], "objects": [], "keep_away": %s}'
    a = parse_answer(
        base % '[{"label": "Forklift", "distance": "1.2"}, {"label": "cart", "distance": 0.8}]', None, None, 0
    )
    assert a.keep_away == (("forklift", 1.2), ("cart", 0.8))
    assert parse_answer(base % '{"printer": 1.0, "Printer": 1.5}', None, None, 0).keep_away == (
        ("printer", 1.5),
    )
    assert parse_answer(base % '[["fence", 2.0]]', None, None, 0).keep_away == (("fence", 2.0),)
    assert parse_answer(base % '[{"object": "pole", "metres": 99}]', None, None, 0).keep_away == (
        ("pole", MAX_RADIUS),
    )
    for bad in (
        '[{"label": "cart"}]',
        '[{"distance": 1.0}]',
        '[{"label": "cart", "distance": -1}]',
        "null",
        '"x"',
    ):
        assert parse_answer(base % bad, None, None, 0).keep_away == ()
    assert parse_answer('{"surfaces": [], "objects": []}', None, None, 0).keep_away == ()
    assert parse_keep_away("garbage") == ()  # never raises
    back = answer_from_dict(json.loads(json.dumps(a.to_dict())), 0)
    assert back.keep_away == a.keep_away
    assert "keep_away" not in JudgeAnswer().to_dict()
    for bad_keep in ((("cart", 1.0), ("cart", 2.0)), (("", 1.0),), (("cart", 0.0),), (("cart", math.nan),)):
        with pytest.raises(ValueError, match="keep_away"):
            JudgeAnswer(keep_away=bad_keep)


def test_the_instructions_yield_distance_is_read_from_the_traversability_reply():
    base = '{"surfaces": [], "objects": [], "yield_distance": %s}'
    a = parse_answer(base % "1.5", None, None, 0)
    assert a.yield_distance == 1.5
    assert parse_answer(base % '"2.0"', None, None, 0).yield_distance == 2.0
    assert parse_answer(base % '{"distance": 1.2}', None, None, 0).yield_distance == 1.2
    assert parse_answer(base % "99", None, None, 0).yield_distance == MAX_RADIUS
    # anything but a positive distance is no yield, never an error
    for bad in ("0", "-1", "null", "true", '"soon"', "[1.5]", '{"label": "person"}', '{"distance": {}}'):
        assert parse_answer(base % bad, None, None, 0).yield_distance == 0.0, bad
    assert parse_answer('{"surfaces": [], "objects": []}', None, None, 0).yield_distance == 0.0
    assert parse_yield_distance("garbage") == 0.0
    assert parse_yield_distance('{"answer": {"yield_to_people": 1.0}}') == 1.0  # a wrapped reply
    back = answer_from_dict(json.loads(json.dumps(a.to_dict())), 0)
    assert back.yield_distance == 1.5
    assert "yield_distance" not in JudgeAnswer().to_dict()
    for bad_dist in (-0.5, math.nan, math.inf, MAX_RADIUS + 1):
        with pytest.raises(ValueError, match="yield_distance"):
            JudgeAnswer(yield_distance=bad_dist)
