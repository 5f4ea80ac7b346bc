import numpy as np
import pytest
from grounding_helpers import make_frame

from recast_policy.grounding import SimDepthEstimator, SimDetector, SimSegmenter, normalize_label
from recast_policy.perception import Frame


def ids_with_label(info: dict, label: str) -> list[int]:
    return [
        int(i) for i, lab in info["instance_labels"].items() if normalize_label(lab) == normalize_label(label)
    ]


def test_segmenter_marks_exactly_the_pixels_of_the_named_class(office_frames):
    frame, info = office_frames[0]
    seg = frame.sim["segmentation"]
    labels = [*info["terrain_labels"], "desk", "Person", "unicorn"]
    probs = SimSegmenter().segment(frame, labels)
    assert probs.shape == (len(labels), *seg.shape) and probs.dtype == np.float32
    assert set(np.unique(probs)) <= {0.0, 1.0}
    for c, lab in enumerate(labels):
        expected = np.isin(seg, ids_with_label(info, lab))
        np.testing.assert_array_equal(probs[c] == 1.0, expected)
    assert probs[-1].sum() == 0  # a label that names nothing in view
    assert probs[0].sum() > 1000  # the floor is in view


def test_segmenter_label_bookkeeping(office_frames):
    frame, _ = office_frames[0]
    seg = SimSegmenter()
    a = seg.segment(frame, ["desk", "wall"])
    b = seg.segment(frame, ["wall", "desk"])
    np.testing.assert_array_equal(a, b[::-1])
    dup = seg.segment(frame, ["desk", "Desks", "a desk", "wall"])
    for k in range(3):
        np.testing.assert_array_equal(dup[k], a[0])
    assert seg.segment(frame, []).shape == (0, *frame.depth.shape)


def test_segmenter_edge_softness_stays_in_range_and_near_the_mask(office_frames):
    frame, _ = office_frames[0]
    hard = SimSegmenter().segment(frame, ["wall"])
    soft = SimSegmenter(edge_sigma_px=2.0).segment(frame, ["wall"])
    assert soft.min() >= 0 and soft.max() <= 1
    assert 0 < np.abs(soft - hard).mean() < 0.1
    with pytest.raises(ValueError, match="edge_sigma_px"):
        SimSegmenter(edge_sigma_px=-1)


def test_queries_go_through_label_text_not_instance_ids(office_frames):
    frame, info = office_frames[0]
    renamed = {
        i: ("table" if normalize_label(lab) == "desk" else lab) for i, lab in info["instance_labels"].items()
    }
    f2 = Frame(frame.rgb, frame.depth, frame.pose, frame.goal, sim={**frame.sim, "instance_labels": renamed})
    assert SimSegmenter().segment(f2, ["desk"]).sum() == 0
    np.testing.assert_array_equal(
        SimSegmenter().segment(f2, ["table"]), SimSegmenter().segment(frame, ["desk"])
    )
    assert [d.box for d in SimDetector().detect(f2, ["table"])] == [
        d.box for d in SimDetector().detect(frame, ["desk"])
    ]
    assert SimDetector().detect(f2, ["desk"]) == []


def test_detector_agrees_with_the_envs_visible_objects(office_frames):
    for frame, info in office_frames:
        labels = sorted({o["label"] for o in info["visible_objects"]} | {"person"})
        dets = SimDetector().detect(frame, labels)
        assert [d.index for d in dets] == list(range(len(dets)))
        got = sorted((d.label, d.box) for d in dets)
        want = sorted((o["label"], tuple(float(x) for x in o["box"])) for o in info["visible_objects"])
        assert got == want
        centres = [(d.box[0] + d.box[2]) / 2 for d in dets]
        assert centres == sorted(centres)  # set-of-marks numbering, left to right
        for d in dets:
            assert d.score == 1.0 and d.ground_xy is not None and d.ground_xy[0] > 0


def test_detector_finds_a_person_at_its_true_range(office_frames):
    frame, info = office_frames[0]
    dets = SimDetector().detect(frame, ["people"])
    assert dets, "the fixture's first frame shows a person"
    assert all(d.label == "people" for d in dets)
    pose = frame.pose
    c, s = np.cos(pose[2]), np.sin(pose[2])
    truth = [
        np.array([c * (p[0] - pose[0]) + s * (p[1] - pose[1]), -s * (p[0] - pose[0]) + c * (p[1] - pose[1])])
        for p in info["people"]
    ]
    for d in dets:
        # The ground point is on the person's near face: within a body's depth of the centre.
        assert min(np.linalg.norm(np.array(d.ground_xy) - t) for t in truth) < 0.45


def test_surfaces_are_not_boxed_unless_asked(office_frames):
    frame, info = office_frames[0]
    floor = info["terrain_labels"][0]
    assert SimDetector().detect(frame, [floor]) == []
    assert SimDetector(detect_surfaces=True).detect(frame, [floor])


def test_min_pixels_threshold():
    seg = np.full((40, 40), -1, np.int32)
    seg[10:15, 10:16] = 1  # 30 px
    seg[30:35, 30:35] = 2  # 25 px
    frame = make_frame(seg, {1: "chair", 2: "chair"})
    assert [d.box for d in SimDetector().detect(frame, ["chair"])] == [(10.0, 10.0, 16.0, 15.0)]
    assert len(SimDetector(min_pixels=25).detect(frame, ["chair"])) == 2
    with pytest.raises(ValueError, match="min_pixels"):
        SimDetector(min_pixels=0)


def test_hundreds_of_objects_are_capped_keeping_people_first():
    seg = np.full((224, 224), -1, np.int32)
    labels = {}
    k = 0
    for r in range(0, 224, 8):
        for c in range(0, 224, 8):
            seg[r : r + 7, c : c + 7] = k  # 49 px each, 784 instances
            labels[k] = "person" if k % 100 == 7 else "box"
            k += 1
    frame = make_frame(seg, labels)
    dets = SimDetector(max_detections=1000).detect(frame, ["box", "person"])
    assert len(dets) == k
    capped = SimDetector(max_detections=20).detect(frame, ["box", "person"])
    assert len(capped) == 20 and [d.index for d in capped] == list(range(20))
    assert sum(d.label == "person" for d in capped) == sum(v == "person" for v in labels.values())
    assert SimDetector(max_detections=0).detect(frame, ["box"]) == []


def test_blank_black_and_nan_frames():
    h = w = 32
    sky = make_frame(np.full((h, w), -1, np.int32), {0: "floor", 5: "person"})
    assert SimSegmenter().segment(sky, ["floor", "person"]).sum() == 0
    assert SimDetector().detect(sky, ["person"]) == []
    seg = np.zeros((h, w), np.int32)
    seg[5:20, 10:15] = 5
    nan = make_frame(seg, {0: "floor", 5: "person"}, depth=np.full((h, w), np.nan, np.float32))
    (det,) = SimDetector().detect(nan, ["person"])
    assert det.ground_xy is None and det.box == (10.0, 5.0, 15.0, 20.0)
    assert np.isnan(SimDepthEstimator().depth(nan)).all()
    assert SimSegmenter().segment(nan, ["floor"]).sum() == h * w - 75


def test_json_style_string_keys_and_unknown_ids():
    seg = np.zeros((16, 16), np.int32)
    seg[:8] = 7
    seg[8:, :4] = 500  # an id with no label
    frame = make_frame(seg, {"0": "floor", "7": "wall"})
    probs = SimSegmenter().segment(frame, ["wall", "floor"])
    assert probs[0].sum() == 128 and probs[1].sum() == 128 - 32


def test_bad_inputs_are_named():
    seg = np.zeros((8, 8), np.int32)
    frame = make_frame(seg, {0: "floor"})
    with pytest.raises(TypeError, match="single string"):
        SimSegmenter().segment(frame, "floor")
    real = Frame(np.zeros((8, 8, 3), np.uint8), np.ones((8, 8), np.float32), np.zeros(3), np.zeros(2))
    with pytest.raises(ValueError, match="segmentation"):
        SimDetector().detect(real, ["floor"])
    with pytest.raises(ValueError, match="like rgb"):
        SimSegmenter().segment(
            make_frame(
                np.zeros((4, 8), np.int32),
                {},
                rgb=np.zeros((8, 8, 3), np.uint8),
                depth=np.ones((8, 8), np.float32),
            ),
            ["floor"],
        )
    with pytest.raises(ValueError, match=">= -1"):
        SimSegmenter().segment(make_frame(np.full((8, 8), -3, np.int32), {}), ["floor"])
    with pytest.raises(ValueError, match="integer"):
        SimSegmenter().segment(make_frame(np.zeros((8, 8), np.float32), {}), ["floor"])
    with pytest.raises(ValueError, match="rgb"):
        SimSegmenter().segment(
            Frame(np.zeros((8, 8), np.uint8), np.ones((8, 8)), np.zeros(3), np.zeros(2)), ["a"]
        )
    with pytest.raises(TypeError, match="Frame"):
        SimDetector().detect({"rgb": 0}, ["a"])


def test_sim_depth_marks_no_return_as_nan(office_frames):
    frame, info = office_frames[0]
    d = SimDepthEstimator().depth(frame)
    assert d.dtype == np.float32 and d.shape == frame.depth.shape
    np.testing.assert_array_equal(d, frame.depth)
    far = info["camera"]["far"]
    d2 = SimDepthEstimator(max_depth=far).depth(frame)
    assert np.isnan(d2[frame.depth >= far]).all() and np.isfinite(d2[frame.depth < far]).all()
    assert d2 is not frame.depth and np.isfinite(frame.depth).all()  # input untouched
