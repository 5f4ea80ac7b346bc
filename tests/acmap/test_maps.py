import pytest
import torch

from recast_policy.acmap import ACMapConfig, build_frame_maps
from recast_policy.acmap.synthetic import synthetic_scene

CFG = ACMapConfig.preset("sim")


@pytest.fixture(scope="module")
def scene():
    return synthetic_scene(CFG)


def test_pivot_frame_has_all_components_in_their_ranges(scene):
    pv = build_frame_maps(
        scene.probs, scene.label_scores, scene.objects, CFG, zone_scores=scene.zone_scores, gaps=scene.gaps
    )
    for name in ("terrain", "collision", "heading", "m_in"):
        t = getattr(pv, name)
        assert t.shape == (1, 224, 224) and float(t.min()) >= 0 and float(t.max()) <= 1, name
    assert float(pv.gap.min()) >= 1 and float(pv.gap.max()) <= CFG.gamma + 1e-6
    assert pv.score.shape == (1, CFG.bev.nx, CFG.bev.ny)
    assert float(pv.score.min()) >= 0 and float(pv.score.max()) <= CFG.gamma + 1e-6
    assert float(pv.gap.max()) > 1.0  # the stones' gap is boosted
    assert bool(torch.isfinite(pv.score).all())


def test_current_frame_is_terrain_and_collision_only(scene):
    cur = build_frame_maps(scene.probs, scene.label_scores, scene.objects, CFG)
    assert cur.heading is None and cur.gap is None
    assert float(cur.score.max()) <= 1.0
    expected = (cur.terrain * (1 - cur.collision) / CFG.gamma).clamp(0, 1)
    assert torch.allclose(cur.m_in, expected)


def test_instruction_driven_score_changes_the_map(scene):
    # "never step onto the grass": grass score to 0 lowers the map on the grass, nowhere raises it.
    base = build_frame_maps(scene.probs, scene.label_scores, scene.objects, CFG)
    scores = scene.label_scores.clone()
    scores[0, scene.labels.index("grass")] = 0.0
    forbid = build_frame_maps(scene.probs, scores, scene.objects, CFG)
    assert bool((forbid.score <= base.score + 1e-6).all())
    assert float((base.score - forbid.score).max()) > 0.4


def test_size_mismatch_is_reported(scene):
    with pytest.raises(ValueError, match="probs"):
        build_frame_maps(scene.probs[..., :100], scene.label_scores, scene.objects, CFG)
