import dataclasses
import logging

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from judge_scenes import Patch, Thing

from recast_policy.acmap.config import CameraConfig
from recast_policy.judge import (
    JudgeError,
    JudgeRequest,
    LatencyModel,
    OracleConfig,
    OracleJudge,
    OracleNoise,
)
from recast_policy.judge.oracle import column_free_distance, grouped_percentile
from recast_policy.perception import Detection

CLEAN = OracleJudge(OracleConfig(noise=OracleNoise.off()))


def _ask(frame, dets, judge=CLEAN):
    return judge.judge(JudgeRequest(frame, dets))


def _valid(answer, n):
    for s in answer.surfaces:
        assert 0.0 <= s.score <= 1.0
    for o in answer.objects:
        assert 0 <= o.index < n and 0.0 <= o.score <= 1.0 and o.radius >= 0.0
    assert len(answer.zone_scores) == 7 and all(0.0 <= z <= 10.0 for z in answer.zone_scores)
    assert all(0 <= i < j < n for i, j in answer.gaps)


def test_surfaces_follow_the_segmentation_and_the_constraint(scene):
    patches = [Patch("rug", 1.0, 2.5, -1.0, 1.0), Patch("gravel", 30.0, 31.0, 0.0, 1.0)]  # gravel out of view
    frame, dets = scene([], patches)
    got = {s.label: s.score for s in _ask(frame, dets).surfaces}
    assert got == {"carpet": 1.0, "rug": 0.9}
    frame, _ = scene([], patches, constraint={"kind": "forbidden_terrain", "terrain": "rug"})
    assert {s.label: s.score for s in _ask(frame, []).surfaces} == {"carpet": 1.0, "rug": 0.0}
    frame, _ = scene([], patches, constraint={"kind": "preferred_terrain", "terrain": "rug"})
    got = {s.label: s.score for s in _ask(frame, []).surfaces}
    assert got["rug"] == 1.0 and got["carpet"] == pytest.approx(0.3)
    # A patch with fewer than min_pixels pixels is not "visible".
    frame, _ = scene([], [Patch("rug", 9.0, 9.05, 0.0, 0.05)])
    assert [s.label for s in _ask(frame, []).surfaces] == ["carpet"]


def test_objects_are_matched_by_label_and_box_overlap(scene):
    frame, dets = scene(
        [Thing("chair", 3.0, 0.8), Thing("rug", 2.0, -0.8, 0.8, 0.05), Thing("bench", 4.0, -1.5)]
    )
    assert len(dets) == 3
    answer = _ask(frame, dets)
    assert [(o.index, o.label, o.score, o.obstacle) for o in answer.objects] == [
        (0, "chair", 0.0, True),
        (1, "rug", 1.0, False),
        (2, "bench", 0.0, True),
    ]
    # Matching never trusts the detection's own index; a wrong label or a box elsewhere gets
    # no verdict (the converter's conservative default applies).
    u0, v0, u1, v1 = dets[0].box
    probes = [
        dataclasses.replace(dets[0], index=77),
        Detection("bench", dets[0].box),
        Detection("chair", (u0 + 100, v0, u1 + 100, v1)),
        Detection("chair", (float("nan"), v0, u1, v1)),
    ]
    answer = _ask(frame, probes)
    assert [o.index for o in answer.objects] == [0]


def test_keep_away_and_yield_radii(scene):
    things = [Thing("printer", 3.0, 1.0, name="printer_1"), Thing("printer", 3.0, -1.0, name="printer_2")]
    c = {"kind": "keep_away", "objects": ["printer_2"], "distance": 1.4}
    frame, dets = scene(things, constraint=c)
    radii = {o.index: o.radius for o in _ask(frame, dets).objects}
    assert radii == {0: 0.0, 1: 1.4}
    frame, dets = scene([Thing("person", 3.0, 0.0, 0.4, 1.7)], constraint={"kind": "yield", "distance": 1.5})
    assert _ask(frame, dets).objects[0].radius == 1.5


def test_heading_from_depth_and_goal_bearing(scene):
    frame, dets = scene([], goal=(8.0, 0.0))
    z = np.array(_ask(frame, dets).zone_scores)
    assert int(z.argmax()) == 3 and z[3] == pytest.approx(10.0)
    assert np.allclose(z, z[::-1])  # symmetric scene, goal straight ahead
    frame, dets = scene([], goal=(4.0, 4.0))  # goal 45 degrees left
    z = np.array(_ask(frame, dets).zone_scores)
    assert int(z.argmax()) == 0
    frame, dets = scene([], goal=(-5.0, 0.1))  # goal behind: every free zone keeps the floor share
    z = np.array(_ask(frame, dets).zone_scores)
    assert z.max() <= 2.5 and z.min() > 1.0
    # A wall in front of the left half blocks the left zones, the goal still straight ahead.
    frame, dets = scene([Thing("wall", 1.2, 1.5, 3.0, 2.0)], goal=(8.0, 0.0))
    z = np.array(_ask(frame, dets).zone_scores)
    assert z[:2].max() < 4.0 and z[3] == pytest.approx(10.0) and z[5] > z[1]


def test_heading_never_reads_the_scene_data(scene):
    frame, dets = scene([Thing("wall", 1.2, 1.5, 3.0, 2.0)])
    blind = dataclasses.replace(frame, sim={"camera": frame.sim["camera"]})
    assert _ask(frame, dets).zone_scores == _ask(blind, []).zone_scores


def test_column_free_distance_ground_and_obstacle(scene):
    frame, _ = scene([Thing("wall", 2.0, 0.0, 10.0, 3.0)])
    free, u = column_free_distance(frame.depth, CameraConfig())
    assert free.shape == (112,) and u.shape == (112,)
    assert np.allclose(free, free[0], atol=0.6) and 1.8 < float(np.median(free)) < 2.8
    frame, _ = scene([])
    free, _ = column_free_distance(frame.depth, CameraConfig())
    assert np.all(free == 10.0)  # bare ground is free out to max_range
    nan = np.full((224, 224), np.nan, np.float32)
    assert np.all(column_free_distance(nan, CameraConfig())[0] == 0.0)  # unknown is blocked


def test_gaps(scene):
    frame, dets = scene([Thing("bench", 3.0, 0.8), Thing("bench", 3.0, -0.8)])
    assert _ask(frame, dets).gaps == ((0, 1),)
    frame, dets = scene([Thing("bench", 3.0, 0.3, 0.4), Thing("bench", 3.0, -0.3, 0.4)])  # 0.6 m apart
    assert _ask(frame, dets).gaps == ()
    frame, dets = scene([Thing("bench", 3.0, 0.8), Thing("bench", 3.0, -0.8), Thing("box", 1.5, 0.0, 0.3)])
    assert (0, 1) not in _ask(frame, dets).gaps  # something stands in the gap
    frame, dets = scene([Thing("bench", 3.0, 0.8), Thing("person", 3.0, -0.8, 0.4, 1.7)])
    assert _ask(frame, dets).gaps == ()  # no gap plans on a walking person
    # The instruction's pass-between pair counts whatever the geometry check says.
    things = [Thing("stone", 3.0, 2.5, name="s1"), Thing("stone", 3.0, -2.5, name="s2")]
    frame, dets = scene(things, constraint={"kind": "pass_between", "objects": ["s1", "s2"]})
    assert _ask(frame, dets).gaps == ((0, 1),)


def test_noise_is_deterministic_and_bounded(scene):
    things = [Thing("bench", 3.0, 0.8), Thing("bench", 3.0, -0.8), Thing("person", 5.0, 2.0, 0.4, 1.7)]
    frame, dets = scene(things, [Patch("rug", 1.0, 2.0, -1.0, 1.0)])
    noisy = OracleJudge(seed=5)
    a = _ask(frame, dets, noisy)
    assert a == _ask(frame, dets, OracleJudge(seed=5))
    answers = [_ask(dataclasses.replace(frame, step=s), dets, noisy) for s in range(40)]
    assert len({ans.zone_scores for ans in answers}) > 30
    for ans in answers:
        _valid(ans, len(dets))
    clean = _ask(frame, dets)
    assert all(ans.zone_scores != clean.zone_scores for ans in answers)
    # Each kind of noise, at full strength.
    drop = OracleJudge(OracleConfig(noise=dataclasses.replace(OracleNoise.off(), drop_rate=1.0)))
    assert _ask(frame, dets, drop).objects == () and _ask(frame, dets, drop).gaps == clean.gaps
    hall = OracleJudge(OracleConfig(noise=dataclasses.replace(OracleNoise.off(), hallucination_rate=1.0)))
    h = _ask(frame, dets, hall)
    assert len(h.surfaces) == len(clean.surfaces) + 1
    assert {s.label for s in clean.surfaces} < {s.label for s in h.surfaces}
    wrong = OracleJudge(OracleConfig(noise=dataclasses.replace(OracleNoise.off(), wrong_gap_rate=1.0)))
    assert (0, 1) not in _ask(frame, dets, wrong).gaps and len(_ask(frame, dets, wrong).gaps) == 1
    fail = OracleJudge(OracleConfig(noise=dataclasses.replace(OracleNoise.off(), failure_rate=1.0)))
    with pytest.raises(JudgeError):
        _ask(frame, dets, fail)
    with pytest.raises(ValueError):
        OracleNoise(drop_rate=1.5)
    with pytest.raises(ValueError):
        OracleConfig(latency_delta=(0, 3))


def test_default_noise_levels_and_latency():
    n = OracleNoise()
    assert (n.drop_rate, n.hallucination_rate, n.score_sigma, n.heading_sigma, n.wrong_gap_rate) == (
        0.1,
        0.05,
        0.1,
        1.0,
        0.1,
    )
    judge = OracleJudge()
    assert isinstance(judge, LatencyModel)
    draws = [judge.sample_latency(np.random.default_rng(k)) for k in range(200)]
    assert set(draws) == {2, 3, 4, 5, 6}
    assert draws == [judge.sample_latency(np.random.default_rng(k)) for k in range(200)]


def test_bad_inputs(scene, caplog):
    frame, dets = scene([Thing("chair", 3.0, 0.0)], instruction="x" * 10_000)
    black = dataclasses.replace(frame, rgb=np.zeros_like(frame.rgb))
    blank = dataclasses.replace(frame, rgb=np.full_like(frame.rgb, 255))
    nan_depth = dataclasses.replace(frame, depth=np.full_like(frame.depth, np.nan))
    zero_depth = dataclasses.replace(frame, depth=np.zeros_like(frame.depth))
    bad_goal = dataclasses.replace(frame, goal=np.array([np.nan, np.inf]))
    no_sim = dataclasses.replace(frame, sim={})
    many = [Detection("chair", (float(k % 200), 10.0, float(k % 200) + 20, 60.0)) for k in range(300)]
    for f, d in [
        (black, dets),
        (blank, dets),
        (nan_depth, dets),
        (zero_depth, dets),
        (bad_goal, dets),
        (no_sim, dets),
        (frame, []),
        (frame, many),
        (frame, dets),
    ]:
        a = _ask(f, d, OracleJudge(seed=1))
        _valid(a, len(d))
    assert _ask(nan_depth, dets).zone_scores == (0.0,) * 7  # no depth: nothing is known free
    assert _ask(no_sim, dets).surfaces == () and _ask(no_sim, dets).objects == ()
    small = dataclasses.replace(frame, depth=np.ones((10, 10), np.float32))
    with caplog.at_level(logging.WARNING):
        assert _ask(small, dets).zone_scores == (0.0,) * 7
    assert "does not match" in caplog.text


def test_real_env_frames(env_frames):
    # The oracle's speed is a figure `scripts/bench_grounding.py` measures, not this test (a
    # timed assertion here failed CI at 6.0 ms against 5 ms on a loaded machine, session 21).
    for frame, dets in env_frames:
        a = _ask(frame, dets)
        _valid(a, len(dets))
        assert {s.label for s in a.surfaces} <= set(frame.sim["terrain_labels"])
        assert a.surfaces and len(a.objects) == len(dets)  # every simulator object is matched
        assert [o.label for o in a.objects] == [d.label for d in dets]


def test_id_counts_any_layout():
    from recast_policy.judge.oracle import _id_counts

    seg = np.array([[-1, 0, 0, 100_000], [100_003, 7, 7, 7]], np.int32)
    assert sorted(_id_counts(seg)) == [(-1, 1), (0, 2), (7, 3), (100_000, 1), (100_003, 1)]
    spread = np.array([0, 5, 2**30, 2**30, 2**31 - 1], np.int64)  # beyond bincount's range
    assert sorted(_id_counts(spread)) == [(0, 1), (5, 1), (2**30, 2), (2**31 - 1, 1)]


def test_the_instructed_pair_and_each_member_seen_alone(scene):
    pair = {"kind": "pass_between", "objects": ["s1", "s2"]}
    both = [Thing("stone", 3.0, 2.5, name="s1"), Thing("stone", 3.0, -2.5, name="s2")]
    frame, dets = scene(both, constraint=pair)
    a = _ask(frame, dets)
    assert a.through == (0, 1) and a.named == (0, 1)
    # Only one member in view (the other one is not in the frame at all): named, no pair.
    frame, dets = scene([Thing("bench", 3.0, 1.0), Thing("stone", 3.0, -1.0, name="s2")], constraint=pair)
    a = _ask(frame, dets)
    assert a.through is None and a.named == (1,)
    assert _ask(*scene([Thing("stone", 3.0, -1.0, name="s2")])).named == ()  # no such instruction
    miss = OracleJudge(OracleConfig(noise=dataclasses.replace(OracleNoise.off(), wrong_gap_rate=1.0)))
    assert _ask(frame, dets, miss).named == ()  # a VLM that misses the pair misses its members too


def test_a_keep_away_instruction_names_its_class_and_distance_whatever_is_in_view(scene):
    keep = {"kind": "keep_away", "objects": ["p1"], "labels": ["Printer"], "distance": 1.3}
    frame, dets = scene([Thing("bench", 3.0, 1.0)], constraint=keep)  # no printer in view
    a = _ask(frame, dets)
    assert a.keep_away == (("printer", 1.3),)
    assert all(o.radius == 0.0 for o in a.objects)  # the bench gets no distance
    assert _ask(*scene([Thing("bench", 3.0, 1.0)])).keep_away == ()  # no instruction
    pair = {"kind": "pass_between", "objects": ["p1", "p2"], "labels": ["stone", "stone"]}
    assert _ask(*scene([], constraint=pair)).keep_away == ()
    for broken in ({**keep, "distance": None}, {**keep, "distance": 0.0}, {**keep, "labels": None}):
        assert _ask(*scene([], constraint=broken)).keep_away == ()
    deaf = OracleJudge(OracleConfig(noise=dataclasses.replace(OracleNoise.off(), drop_rate=1.0)))
    assert _ask(frame, dets, deaf).keep_away == ()  # a VLM may miss it, like an object
    # drawn last: the rest of a noisy answer is the same with or without the instruction
    noisy = OracleJudge(OracleConfig(noise=OracleNoise()), seed=3)
    with_ins, without = _ask(frame, dets, noisy), _ask(scene([Thing("bench", 3.0, 1.0)])[0], dets, noisy)
    assert dataclasses.replace(with_ins, keep_away=()) == without


def test_a_yield_instruction_states_its_distance_whatever_is_in_view(scene):
    yld = {"kind": "yield", "distance": 1.5}
    frame, dets = scene([Thing("bench", 3.0, 1.0)], constraint=yld)  # no person in view
    assert _ask(frame, dets).yield_distance == 1.5
    assert _ask(*scene([Thing("bench", 3.0, 1.0)])).yield_distance == 0.0  # no instruction
    keep = {"kind": "keep_away", "objects": ["p1"], "labels": ["printer"], "distance": 1.3}
    assert _ask(*scene([], constraint=keep)).yield_distance == 0.0
    for broken in (
        {"kind": "yield"},
        {"kind": "yield", "distance": "far"},
        {"kind": "yield", "distance": -1},
    ):
        assert _ask(*scene([], constraint=broken)).yield_distance == 0.0
    deaf = OracleJudge(OracleConfig(noise=dataclasses.replace(OracleNoise.off(), drop_rate=1.0)))
    assert _ask(frame, dets, deaf).yield_distance == 0.0  # a VLM may miss it
    # drawn last: the rest of a noisy answer is the same with or without the instruction
    noisy = OracleJudge(OracleConfig(noise=OracleNoise()), seed=3)
    with_ins, without = _ask(frame, dets, noisy), _ask(scene([Thing("bench", 3.0, 1.0)])[0], dets, noisy)
    assert dataclasses.replace(with_ins, yield_distance=0.0) == without


@settings(max_examples=200, deadline=None)
@given(
    values=hnp.arrays(
        st.sampled_from([np.float32, np.float64]),
        st.integers(0, 60),
        elements=st.floats(-20.0, 20.0, width=32),
    ),
    q=st.floats(0.0, 100.0),
    data=st.data(),
)
def test_grouped_percentile_equals_numpy_per_group_bit_for_bit(values, q, data):
    groups = np.array(data.draw(st.lists(st.integers(0, 6), min_size=len(values), max_size=len(values))))
    groups = np.sort(groups) if data.draw(st.booleans()) else groups  # zones are contiguous; any order works
    got = grouped_percentile(values, groups.astype(np.int64), q, 7)
    want = [np.percentile(values[groups == g], q) if (groups == g).any() else 0.0 for g in range(7)]
    assert got.dtype == values.dtype
    for g in range(7):
        assert got[g] == want[g] and (not (groups == g).any() or np.asarray(want[g]).dtype == got.dtype), g


def test_grouped_percentile_rejects_bad_input():
    v, g = np.array([1.0, 2.0]), np.array([0, 1])
    with pytest.raises(ValueError, match="outside"):
        grouped_percentile(v, g, 101.0, 7)
    with pytest.raises(ValueError, match="group ids"):
        grouped_percentile(v, np.array([0, 7]), 50.0, 7)
    with pytest.raises(ValueError, match="finite"):
        grouped_percentile(np.array([1.0, np.nan]), g, 50.0, 7)
    with pytest.raises(ValueError, match="1-D"):
        grouped_percentile(v, np.array([0]), 50.0, 7)


def test_a_pass_between_instruction_names_its_class_whatever_is_in_view(scene):
    pair = {"kind": "pass_between", "objects": ["p1", "p2"], "labels": ["Plant", "plant"]}
    frame, dets = scene([Thing("bench", 3.0, 1.0)], constraint=pair)  # no plant in view
    a = _ask(frame, dets)
    assert a.pair_classes == ("plant",) and a.named == () and a.through is None
    assert _ask(*scene([Thing("bench", 3.0, 1.0)])).pair_classes == ()  # no instruction
    keep = {"kind": "keep_away", "objects": ["p1"], "labels": ["printer"], "distance": 1.3}
    assert _ask(*scene([], constraint=keep)).pair_classes == ()
    assert _ask(*scene([], constraint={**pair, "labels": None})).pair_classes == ()
    deaf = OracleJudge(OracleConfig(noise=dataclasses.replace(OracleNoise.off(), drop_rate=1.0)))
    assert _ask(frame, dets, deaf).pair_classes == ()  # a VLM may miss it
