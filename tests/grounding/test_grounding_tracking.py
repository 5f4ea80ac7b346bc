import math

import numpy as np
import pytest
import torch
from grounding_helpers import make_frame

from recast_policy.acmap import ACMapConfig, build_frame_maps
from recast_policy.grounding import (
    SimDetector,
    carry_points,
    carry_verdicts,
    match_detections,
    redetect,
    to_object_set,
)
from recast_policy.perception import Detection


def det(label, xy, i=0):
    return Detection(label, (0.0, 0.0, 1.0, 1.0), 1.0, xy, i)


def test_carry_points_inverts_the_robots_motion():
    pts = np.array([[3.0, 0.0], [2.0, 1.0]])
    # Robot moved 1 m forward: everything is 1 m nearer.
    np.testing.assert_allclose(carry_points(pts, [0, 0, 0], [1, 0, 0]), [[2.0, 0.0], [1.0, 1.0]], atol=1e-12)
    # Robot turned left by 90 degrees in place: a point ahead is now on the right.
    np.testing.assert_allclose(
        carry_points(pts[:1], [5, 5, 0], [5, 5, math.pi / 2]), [[0.0, -3.0]], atol=1e-12
    )
    # Same pose in a rotated odometry frame: nothing moves.
    np.testing.assert_allclose(carry_points(pts, [1, 2, 0.7], [1, 2, 0.7]), pts, atol=1e-12)
    assert carry_points(np.zeros((0, 2)), [0, 0, 0], [1, 0, 0]).shape == (0, 2)
    with pytest.raises(ValueError, match="finite"):
        carry_points(pts, [0, 0, np.nan], [0, 0, 0])


def test_matching_by_label_and_carried_ground_point():
    pivot = [
        det("chair", (3.0, 0.0)),
        det("chair", (3.0, 2.0)),
        det("person", (5.0, -1.0)),
        det("desk", None),
    ]
    cur = [
        det("Chairs", (2.1, 2.0)),  # the second chair, 1 m nearer after 1 m forward
        det("chair", (2.0, 0.1)),
        det("person", (1.0, -3.0)),  # far from where the pivot's person would be: new
        det("desk", (4.0, 0.0)),  # the pivot's desk had no ground point
        det("bench", (2.0, 0.0)),  # not a pivot class
    ]
    assert match_detections(pivot, cur, [0, 0, 0], [1, 0, 0]) == [1, 0, None, None, None]
    assert match_detections(pivot, cur, [0, 0, 0], [1, 0, 0], gate=0.05) == [None] * 5
    assert match_detections([], cur, [0, 0, 0], [0, 0, 0]) == [None] * 5
    assert match_detections(pivot, [], [0, 0, 0], [0, 0, 0]) == []
    with pytest.raises(ValueError, match="gate"):
        match_detections(pivot, cur, [0, 0, 0], [0, 0, 0], gate=0)


def test_assignment_is_global_not_greedy():
    # Greedy nearest-first would pair B with the first current box (0.4 m) and leave the second
    # one unmatched (1.5 m from A); the optimal assignment keeps both pairs within the gate.
    pivot = [det("box", (2.0, 0.0)), det("box", (2.0, 0.9))]
    cur = [det("box", (2.0, 0.5)), det("box", (2.0, 1.5))]
    assert match_detections(pivot, cur, [0, 0, 0], [0, 0, 0], gate=0.7) == [0, 1]


def test_verdicts_inherit_when_matched_and_are_conservative_otherwise():
    pv_labels = ["chair", "chair", "fence", "person"]
    v = carry_verdicts(
        [1, None, None, None, 2],
        ["chair", "chair", "person", "bench", "fence"],
        pv_labels,
        pivot_scores=[0.8, 0.6, 0.3, 0.0],
        pivot_obstacle=[False, True, True, True],
        pivot_radius=[0.0, 0.1, 1.0, 0.0],
    )
    np.testing.assert_allclose(v.scores, [0.6, 0.6, 0.0, 0.0, 0.3])
    assert v.obstacle.tolist() == [True, True, True, True, True]
    np.testing.assert_allclose(v.radius, [0.1, 0.1, 0.0, 0.0, 1.0])
    assert v.matched.tolist() == [True, False, False, False, True]
    # A new chair when every pivot chair was passable keeps that class's verdict.
    v2 = carry_verdicts([None], ["chair"], ["chair"], [0.9], [False])
    assert v2.scores.tolist() == [0.9] and v2.obstacle.tolist() == [False]
    # A custom table and default.
    v3 = carry_verdicts(
        [None, None], ["cone", "bench"], [], [], table={"traffic cone": 0.2}, default_score=0.5
    )
    np.testing.assert_allclose(v3.scores, [0.2, 0.5])


def test_verdict_inputs_are_checked_by_name():
    with pytest.raises(ValueError, match="pivot_scores has 1"):
        carry_verdicts([None], ["a"], ["a", "b"], [0.5])
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        carry_verdicts([0], ["a"], ["a"], [1.5])
    with pytest.raises(ValueError, match="outside"):
        carry_verdicts([3], ["a"], ["a"], [0.5])
    with pytest.raises(ValueError, match="matches has"):
        carry_verdicts([None, None], ["a"], ["a"], [0.5])
    with pytest.raises(ValueError, match="pivot_radius"):
        carry_verdicts([0], ["a"], ["a"], [0.5], pivot_radius=[-1.0])


def test_redetect_across_delta_steps_of_a_real_episode(office_frames):
    (pv, _), (cur, _) = office_frames[0], office_frames[1]
    detector = SimDetector()
    pivot = detector.detect(pv, ["desk", "chair", "plant", "wall"])
    assert pivot
    scores = np.linspace(0.2, 0.9, len(pivot))
    r = redetect(detector, cur, pivot, pv.pose, scores)
    assert len(r.matches) == len(r.detections) == len(r.verdicts.scores)
    matched = [m for m in r.matches if m is not None]
    assert len(matched) >= len(pivot) // 2 and len(set(matched)) == len(matched)
    for j, m in enumerate(r.matches):
        d = r.detections[j]
        if m is not None:
            assert d.label == pivot[m].label and r.verdicts.scores[j] == scores[m]
        elif d.label == "person":
            assert r.verdicts.scores[j] == 0.0
    assert "person" in {d.label for d in r.detections}  # the safety vocabulary is always asked


def test_a_person_who_walks_in_gets_score_zero():
    seg = np.zeros((64, 64), np.int32)
    seg[30:50, 10:20] = 3
    depth = np.full((64, 64), 2.0, np.float32)
    pv = make_frame(seg, {0: "floor", 3: "bench", 4: "person"}, depth=depth)
    pivot = SimDetector().detect(pv, ["bench"])
    seg2 = seg.copy()
    seg2[20:60, 40:48] = 4
    cur = make_frame(seg2, {0: "floor", 3: "bench", 4: "person"}, depth=depth)
    r = redetect(SimDetector(), cur, pivot, pv.pose, [0.7])
    by_label = {d.label: j for j, d in enumerate(r.detections)}
    assert set(by_label) == {"bench", "person"}
    assert r.verdicts.scores[by_label["bench"]] == pytest.approx(0.7)
    assert r.verdicts.scores[by_label["person"]] == 0.0 and r.verdicts.obstacle[by_label["person"]]


def test_to_object_set_feeds_the_ac_map_core(office_frames):
    frame, _ = office_frames[0]
    dets = SimDetector().detect(frame, ["desk", "person", "wall"])
    dets.append(Detection("ghost", (0.0, 0.0, 5.0, 5.0), 0.5, None, len(dets)))
    scores = np.full(len(dets), 0.5)
    objs = to_object_set(dets, scores, radius=np.zeros(len(dets)))
    assert objs.boxes.shape == (1, len(dets), 4) and objs.mask[0].tolist() == [True] * (len(dets) - 1) + [
        False
    ]
    cfg = ACMapConfig()
    maps = build_frame_maps(torch.ones(1, 1, 224, 224), torch.ones(1, 1), objs, cfg)
    assert maps.collision.min() >= 0 and maps.collision.max() <= 1 and maps.collision.max() > 0
    assert to_object_set([], []).boxes.shape == (1, 0, 4)
    with pytest.raises(ValueError, match="scores has 1"):
        to_object_set(dets, [0.5])
