import pytest
import torch
from hypothesis import given
from hypothesis import strategies as st

from recast_policy.acmap import (
    ACMapConfig,
    ObjectSet,
    bev_cell_centres,
    collision_map_bev,
    collision_map_image,
    compose_input,
    project_points,
)

CFG = ACMapConfig.preset("sim")
CAM, BEV = CFG.camera, CFG.bev
KW = dict(radius=CFG.radius, half_width=CFG.robot_half_width, skirt_sigma=CFG.collision_skirt_sigma)
R = CFG.inflated_radius


def pixel_of(x: float, y: float) -> tuple[int, int]:
    uv, _ = project_points(torch.tensor([[x, y, 0.0]]), CAM)
    return int(uv[0, 1]), int(uv[0, 0])  # (row, col)


@given(st.floats(1.0, 8.0), st.floats(-2.0, 2.0), st.floats(0, 1))
def test_bev_hole_core_skirt_and_range(x, y, s):
    objs = ObjectSet.single([[x, y]], [s])
    mc = collision_map_bev(objs, BEV, **KW)
    assert float(mc.min()) >= 0 and float(mc.max()) <= 1 + 1e-6
    d = torch.linalg.norm(bev_cell_centres(BEV) - torch.tensor([x, y]), dim=-1)
    core = d <= R - 1e-4
    assert torch.allclose(mc[0][core], torch.tensor(1.0 - s), atol=1e-6)
    far = d > R + 3 * CFG.collision_skirt_sigma + 1e-4
    assert float(mc[0][far].abs().max()) == 0.0
    skirt = ~core & ~far
    assert float(mc[0][skirt].max()) <= 1.0 - s + 1e-6


def test_zero_score_obstacle_is_cut_out_over_its_core():
    objs = ObjectSet.single([[4.0, 0.5]], [0.0])
    mc = collision_map_image(objs, CAM, **KW)
    m_in = compose_input(torch.ones(1, 224, 224), mc, gamma=CFG.gamma)
    r, c = pixel_of(4.0, 0.5)
    core_px = int(CAM.fx * R / 4.0) - 2  # pixel core radius at ~4 m depth, with margin
    assert core_px > 3
    assert (
        float(m_in[0, r - core_px // 2 : r + core_px // 2, c - core_px // 2 : c + core_px // 2].max()) == 0.0
    )
    mc_bev = collision_map_bev(objs, BEV, **KW)
    d = torch.linalg.norm(bev_cell_centres(BEV) - torch.tensor([4.0, 0.5]), dim=-1)
    assert bool((mc_bev[0][d <= R - 1e-4] == 1.0).all())


def test_image_hole_shrinks_with_range():
    near = collision_map_image(ObjectSet.single([[2.0, 0.0]], [0.0]), CAM, **KW)
    far = collision_map_image(ObjectSet.single([[8.0, 0.0]], [0.0]), CAM, **KW)
    assert int((near > 0.99).sum()) > 4 * int((far > 0.99).sum()) > 0


@given(st.floats(0, 1), st.floats(0, 1))
def test_overlapping_holes_keep_the_deepest(s1, s2):
    objs = ObjectSet.single([[4.0, 0.0], [4.1, 0.0]], [s1, s2])
    both = collision_map_bev(objs, BEV, **KW)
    a = collision_map_bev(ObjectSet.single([[4.0, 0.0]], [s1]), BEV, **KW)
    b = collision_map_bev(ObjectSet.single([[4.1, 0.0]], [s2]), BEV, **KW)
    assert torch.allclose(both, torch.maximum(a, b))


@given(st.floats(0, 1), st.floats(0, 1))
def test_lower_object_score_never_raises_the_collision_map(s, drop):
    # Monotonicity (each hole has depth 1 - s_i): a lower s_i gives a deeper hole, so M^C can
    # only fall.
    hi = collision_map_image(ObjectSet.single([[3.0, 0.0]], [s]), CAM, **KW)
    lo = collision_map_image(ObjectSet.single([[3.0, 0.0]], [s * drop]), CAM, **KW)
    assert bool((lo >= hi - 1e-6).all())


def test_non_obstacles_padding_and_per_object_radius():
    objs = ObjectSet.single([[4.0, 0.0], [6.0, 1.0]], [0.0, 0.0], obstacle=[False, True], radius=[0.0, 1.0])
    mc = collision_map_bev(objs, BEV, **KW)
    cells = bev_cell_centres(BEV)
    d0 = torch.linalg.norm(cells - torch.tensor([4.0, 0.0]), dim=-1)
    d1 = torch.linalg.norm(cells - torch.tensor([6.0, 1.0]), dim=-1)
    assert float(mc[0][d0 < 0.3].max()) == 0.0  # not flagged: no hole
    assert bool((mc[0][d1 <= 1.0 + CFG.robot_half_width - 1e-3] == 1.0).all())  # widened core
    padded = ObjectSet(
        objs.boxes, objs.ground_xy, objs.scores, objs.obstacle, objs.radius, torch.tensor([[True, False]])
    )
    assert float(collision_map_bev(padded, BEV, **KW).max()) == 0.0


def test_objects_outside_the_image_or_behind_and_empty_sets():
    behind = ObjectSet.single([[-1.0, 0.0]], [0.0])
    assert float(collision_map_image(behind, CAM, **KW).max()) == 0.0
    assert float(collision_map_bev(behind, BEV, **KW).max()) == 1.0  # still in the metric map
    wide = ObjectSet.single([[3.0, 9.0]], [0.0], boxes=[[900, 100, 950, 150]])
    assert float(collision_map_image(wide, CAM, **KW).max()) == 0.0
    empty = ObjectSet.empty(2)
    assert collision_map_image(empty, CAM, **KW).shape == (2, 224, 224)
    assert float(collision_map_bev(empty, BEV, **KW).abs().max()) == 0.0


def test_bad_object_inputs_name_the_argument():
    with pytest.raises(ValueError, match="ground_xy"):
        ObjectSet.single([[float("nan"), 0.0]], [0.5])
    with pytest.raises(ValueError, match="scores"):
        ObjectSet.single([[1.0, 0.0]], [1.5])
    with pytest.raises(ValueError, match="boxes"):
        ObjectSet(
            torch.zeros(1, 2, 3),
            torch.zeros(1, 2, 2),
            torch.zeros(1, 2),
            torch.zeros(1, 2).bool(),
            torch.zeros(1, 2),
            torch.ones(1, 2).bool(),
        )
    with pytest.raises(ValueError, match="radius"):
        ObjectSet.single([[1.0, 0.0]], [0.5], radius=[-1.0])
