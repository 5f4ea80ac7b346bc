import numpy as np
import pytest
import torch
from judge_scenes import Patch, Thing

from recast_policy.acmap import ACMapConfig, build_frame_maps
from recast_policy.acmap.config import CameraConfig
from recast_policy.judge import (
    JudgeAnswer,
    JudgeRequest,
    ObjectVerdict,
    OracleConfig,
    OracleJudge,
    OracleNoise,
    SurfaceVerdict,
    gap_pairs,
    label_scores,
    object_class_score,
    object_set,
    terrain_class_score,
    to_acmap_inputs,
    zone_scores,
)
from recast_policy.perception import Detection


def _dets():
    return [
        Detection("chair", (10, 100, 40, 150), ground_xy=(3.0, 1.0)),
        Detection("person", (100, 80, 120, 160), ground_xy=(4.0, 0.0)),
        Detection("rug", (150, 180, 200, 220), ground_xy=None),  # no ground point
        Detection("widget", (60, 150, 90, 200), ground_xy=(2.0, 0.5)),
        Detection("chair", (0, 0, float("nan"), 10), ground_xy=(1.0, 1.0)),  # broken box
    ]


def test_class_tables():
    assert object_class_score("person") == 0.0
    assert object_class_score("Office_Chair") == 0.0  # falls back to the class it ends with
    assert object_class_score("rug") == 1.0
    assert object_class_score("mystery thing") == 0.0  # unknown objects are obstacles
    assert terrain_class_score("sidewalk") == 1.0
    assert terrain_class_score("gravel") < terrain_class_score("sidewalk")
    assert 0.0 <= terrain_class_score("lava field") <= 1.0


def test_object_set_fills_unmentioned_detections():
    answer = JudgeAnswer(objects=(ObjectVerdict(0, 0.7, False, 1.2, "chair"), ObjectVerdict(9, 0.0)))
    objs = object_set(answer, _dets())
    assert objs.boxes.shape == (1, 5, 4) and objs.batch == 1
    assert objs.scores[0].tolist() == pytest.approx([0.7, 0.0, 1.0, 0.0, 0.0])
    assert objs.obstacle[0].tolist() == [False, True, False, True, True]
    assert objs.radius[0].tolist() == pytest.approx([1.2, 0, 0, 0, 0])
    assert objs.mask[0].tolist() == [True, True, False, True, False]
    # The paper's literal reading: unflagged objects punch no hole, people still do.
    lit = object_set(answer, _dets(), unmentioned="ignore")
    assert lit.obstacle[0].tolist() == [False, True, False, False, False]
    assert lit.scores[0, 1] == 0.0
    # A camera gives the box bottom centre a ground point on the flat floor.
    placed = object_set(answer, _dets(), camera=CameraConfig())
    assert bool(placed.mask[0, 2]) and 0.3 < float(placed.ground_xy[0, 2, 0]) < 3.0
    with pytest.raises(ValueError, match="unmentioned"):
        object_set(answer, _dets(), unmentioned="maybe")


def test_gap_pairs_and_zones_and_labels():
    answer = JudgeAnswer(
        surfaces=(SurfaceVerdict("carpet", 1.0), SurfaceVerdict("rug", 0.0)),
        zone_scores=(0, 1, 2, 3, 4, 5, 6),
        gaps=((0, 1), (0, 2), (1, 3), (3, 7)),
    )
    objs = object_set(answer, _dets())
    gp = gap_pairs(answer, objs)
    assert gp.pairs[0].tolist() == [[0, 1], [1, 3]]  # 2 has no ground point, 7 does not exist
    gp.validate(objs)
    z = zone_scores(answer)
    assert z.shape == (1, 7) and z.dtype == torch.float32 and float(z[0, 6]) == 6.0
    labels, ls = label_scores(answer)
    assert labels == ["carpet", "rug"] and ls.tolist() == [[1.0, 0.0]]
    empty_labels, empty = label_scores(JudgeAnswer())
    assert empty_labels == [] and empty.shape == (1, 0)
    none = gap_pairs(JudgeAnswer(), object_set(JudgeAnswer(), []))
    assert none.pairs.shape == (1, 0, 2)


def test_oracle_answer_builds_valid_ac_maps(scene):
    frame, dets = scene(
        [Thing("bench", 3.0, 0.75), Thing("bench", 3.0, -0.75), Thing("person", 5.0, 2.0, 0.4, 1.7)],
        [Patch("rug", 1.0, 2.0, -1.0, 1.0)],
        constraint={"kind": "forbidden_terrain", "terrain": "rug", "objects": [], "distance": 0.0},
    )
    answer = OracleJudge(OracleConfig(noise=OracleNoise.off())).judge(JudgeRequest(frame, dets))
    inp = to_acmap_inputs(answer, dets)
    seg = frame.sim["segmentation"]
    names = frame.sim["instance_labels"]
    probs = torch.zeros(1, len(inp.labels), 224, 224)
    for c, label in enumerate(inp.labels):
        ids = [i for i, lab in names.items() if lab == label]
        probs[0, c] = torch.from_numpy(np.isin(seg, ids).astype(np.float32))
    maps = build_frame_maps(
        probs, inp.label_scores, inp.objects, ACMapConfig(), zone_scores=inp.zone_scores, gaps=inp.gaps
    )
    for m in (maps.terrain, maps.collision, maps.heading, maps.m_in):
        assert float(m.min()) >= 0.0 and float(m.max()) <= 1.0
    assert float(maps.gap.min()) >= 1.0 and float(maps.gap.max()) <= 1.3 + 1e-6
    assert float(maps.gap.max()) > 1.0  # the benches' gap opened a corridor
    rug_px = torch.from_numpy(seg >= 100_000)
    assert float(maps.terrain[0][rug_px].mean()) < 0.5  # the forbidden rug is low cost-map value
