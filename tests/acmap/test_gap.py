import pytest
import torch
from hypothesis import given
from hypothesis import strategies as st

from recast_policy.acmap import ACMapConfig, GapPairs, ObjectSet, bev_cell_centres, gap_map_bev, gap_map_image

CFG = ACMapConfig.preset("sim")
GAMMA = CFG.gamma


def pair() -> GapPairs:
    return GapPairs(torch.tensor([[[0, 1]]]), torch.ones(1, 1, dtype=torch.bool))


@given(st.floats(10, 100), st.floats(5, 80), st.floats(120, 200))
def test_image_boost_confined_to_its_corridor(left_edge, width, ground_row):
    boxes = [
        [left_edge - 20, ground_row - 30, left_edge, ground_row],
        [left_edge + width, ground_row - 30, left_edge + width + 20, ground_row],
    ]
    objs = ObjectSet.single([[4.0, 0.5], [4.0, -0.5]], [0.0, 0.0], boxes=boxes)
    mp = gap_map_image(objs, pair(), 224, 224, gamma=GAMMA)
    assert float(mp.min()) >= 1.0 and float(mp.max()) <= GAMMA + 1e-6
    u = torch.arange(224) + 0.5
    v = torch.arange(224) + 0.5
    inside = (v[:, None] >= ground_row) & ((u[None, :] - (left_edge + width / 2)).abs() <= width / 2)
    assert bool((mp[0][~inside] == 1.0).all())
    if bool(inside.any()):
        assert float(mp[0][inside].max()) > 1.0


def test_image_corridor_peaks_at_gamma_in_the_centre():
    objs = ObjectSet.single(
        [[4.0, 0.5], [4.0, -0.5]], [0, 0], boxes=[[50, 100, 90, 150], [130.5, 100, 170, 150]]
    )
    mp = gap_map_image(objs, pair(), 224, 224, gamma=GAMMA)
    assert float(mp[0, 200, 110]) == pytest.approx(GAMMA, abs=1e-3)
    assert float(mp[0, 140, 110]) == 1.0  # above the gap's ground row


def test_overlapping_boxes_give_no_corridor_and_order_does_not_matter():
    objs = ObjectSet.single(
        [[4.0, 0.5], [4.0, -0.5]], [0, 0], boxes=[[50, 100, 120, 150], [100, 100, 170, 150]]
    )
    assert float(gap_map_image(objs, pair(), 224, 224, gamma=GAMMA).max()) == 1.0
    a = ObjectSet.single([[4.0, 0.5], [4.0, -0.5]], [0, 0], boxes=[[50, 100, 90, 150], [130, 100, 170, 150]])
    b = ObjectSet.single([[4.0, -0.5], [4.0, 0.5]], [0, 0], boxes=[[130, 100, 170, 150], [50, 100, 90, 150]])
    assert torch.equal(
        gap_map_image(a, pair(), 224, 224, gamma=GAMMA), gap_map_image(b, pair(), 224, 224, gamma=GAMMA)
    )


def test_bev_corridor_is_metric_and_confined():
    objs = ObjectSet.single([[4.0, 1.0], [4.0, -1.0]], [0, 0])
    hw = torch.tensor([[0.2, 0.2]])
    mp = gap_map_bev(objs, pair(), hw, CFG.bev, gamma=GAMMA, corridor_length=2.0)
    cells = bev_cell_centres(CFG.bev)
    inside = ((cells[..., 1]).abs() <= 0.8) & ((cells[..., 0] - 4.0).abs() <= 1.0)
    assert bool((mp[0][~inside] == 1.0).all())
    assert float(mp[0][inside].max()) == pytest.approx(GAMMA, abs=0.01)
    assert float(mp.min()) >= 1.0


def test_bad_pairs():
    objs = ObjectSet.single([[4.0, 1.0], [4.0, -1.0]], [0, 0])
    with pytest.raises(ValueError, match="itself"):
        gap_map_image(
            objs, GapPairs(torch.tensor([[[1, 1]]]), torch.ones(1, 1).bool()), 224, 224, gamma=GAMMA
        )
    with pytest.raises(ValueError, match="index"):
        gap_map_image(
            objs, GapPairs(torch.tensor([[[0, 5]]]), torch.ones(1, 1).bool()), 224, 224, gamma=GAMMA
        )
    with pytest.raises(ValueError, match="mask"):
        GapPairs(torch.tensor([[[0, 1]]]), torch.ones(1, 2).bool())
    # Padding pairs are ignored, even if they hold nonsense.
    ok = GapPairs(torch.tensor([[[1, 1]]]), torch.zeros(1, 1).bool())
    assert float(gap_map_image(objs, ok, 224, 224, gamma=GAMMA).max()) == 1.0


@given(st.floats(1.5, 8.0), st.floats(-0.8, 0.8), st.floats(0.2, 2.0))
def test_half_widths_invert_the_pinhole_at_the_optical_axis_depth(x, bearing, width):
    """An object `width` m wide, its front edge across the camera's view at ground point (x, y):
    its box, projected by the camera, gives back half that width wherever it stands (before
    session 56 the range from the camera stood in for the depth: 1.4 times too wide at a
    bearing of 45 degrees)."""
    from recast_policy.acmap import object_half_widths
    from recast_policy.acmap.camera import project_points

    cam = CFG.camera
    y = (x - cam.mount_x) * torch.tan(torch.tensor(bearing)).item()
    edges = torch.tensor([[x, y + width / 2, 0.0], [x, y - width / 2, 0.0]])  # left, right
    uv, z = project_points(edges, cam)
    assert bool((z > 0).all())
    box = [float(uv[0, 0]), float(uv[0, 1]) - 30.0, float(uv[1, 0]), float(uv[0, 1])]
    objs = ObjectSet.single([[x, y]], [0.0], boxes=[box])
    assert float(object_half_widths(objs, cam)[0, 0]) == pytest.approx(width / 2, rel=1e-4)
