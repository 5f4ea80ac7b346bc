import math

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from recast_policy.acmap.camera import camera_rotation, pixel_to_ground
from recast_policy.acmap.config import CameraConfig
from recast_policy.grounding.geometry import (
    box_foot_ratio,
    box_ground_points,
    camera_for_frame,
    camera_from_info,
    row_nanmedian,
)

CAM = CameraConfig()


def scene_depth(cam: CameraConfig, wall_x: float | None = None, half_width: float = 0.5, height: float = 1.0):
    """Exact depth of the ground plane, plus optionally a wall facing the robot at x = wall_x
    (|y| < half_width, 0 < z < height); returns (depth, wall mask). Sky: 30 m."""
    rot, trans = (t.numpy() for t in camera_rotation(cam))
    v, u = np.meshgrid(np.arange(cam.height) + 0.5, np.arange(cam.width) + 0.5, indexing="ij")
    d = np.stack([(u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, np.ones_like(u)], -1) @ rot.T
    depth = np.full(u.shape, 30.0)
    down = d[..., 2] < -1e-9
    depth[down] = -trans[2] / d[..., 2][down]
    mask = np.zeros(u.shape, bool)
    if wall_x is not None:
        zw = (wall_x - trans[0]) / d[..., 0]
        p = trans + zw[..., None] * d
        mask = (zw > 0) & (np.abs(p[..., 1]) < half_width) & (p[..., 2] > 0) & (p[..., 2] < height)
        mask &= zw < depth
        depth[mask] = zw[mask]
    return depth.astype(np.float32), mask


def test_boxes_on_the_floor_land_on_the_ground_plane_exactly():
    depth, _ = scene_depth(CAM)
    boxes = np.array([[100, 150, 124, 180], [10, 120, 40, 140], [200, 200, 224, 224], [60, 130, 61, 131]])
    xy, valid = box_ground_points(boxes, depth, CAM)
    assert valid.all()
    uv = torch.tensor([[(b[0] + b[2]) / 2, b[3] - 0.5] for b in boxes], dtype=torch.float64)
    ref, ok = pixel_to_ground(uv, CAM)
    assert ok.all()
    np.testing.assert_allclose(xy, ref.numpy(), atol=1e-4)


@pytest.mark.parametrize("wall_x", [1.5, 3.0, 6.0])
def test_an_object_gets_its_front_contact_point(wall_x):
    depth, mask = scene_depth(CAM, wall_x)
    rows, cols = np.nonzero(mask)
    box = [cols.min(), rows.min(), cols.max() + 1, rows.max() + 1]
    # A detector's box is never pixel-exact: one row too low or two too high must not matter much.
    for dv in (0, 1, -2):
        xy, valid = box_ground_points(np.array([[box[0], box[1], box[2], box[3] + dv]]), depth, CAM)
        assert valid[0]
        assert abs(xy[0, 0] - wall_x) < 0.08 * wall_x
        assert abs(xy[0, 1]) < 0.05


@pytest.mark.parametrize("wall_x", [2.0, 4.0, 7.0])
def test_a_box_whose_foot_a_nearer_surface_hides_has_a_low_foot_ratio(wall_x):
    """A wall's box: its bottom row is the wall's contact, near the wall's range (ratio about
    1: the pitched camera's optical depth grows a little down a vertical surface). With a low
    fence at half the range across the box's three lowest rows, the bottom row reads the
    fence (ratio about 0.5) and the ground point lands on the fence, short of the wall.
    Cropping the box to the wall's upper part (its foot out of the box) keeps the ratio."""
    depth, mask = scene_depth(CAM, wall_x)
    rows, cols = np.nonzero(mask)
    box = np.array([[cols.min(), rows.min(), cols.max() + 1, rows.max() + 1]], float)
    assert 0.95 < box_foot_ratio(box, depth)[0] < 1.25
    hidden = depth.copy()
    hidden[rows.max() - 2 : rows.max() + 1, cols.min() : cols.max() + 1] = wall_x / 2
    assert box_foot_ratio(box, hidden)[0] < 0.65
    assert box_ground_points(box, hidden, CAM)[0][0, 0] < 0.7 * wall_x
    top = box.copy()
    top[0, 3] = rows.max() - 3  # the box ends above the fence
    assert 0.95 < box_foot_ratio(top, hidden)[0] < 1.25


def test_the_foot_ratio_is_nan_without_usable_depth_and_names_bad_input():
    depth, _ = scene_depth(CAM)
    box = np.array([[100, 150, 124, 180], [10, 10, 10, 20]], float)  # the second is empty
    r = box_foot_ratio(box, depth)
    assert 0.8 < r[0] < 1.0 and np.isnan(r[1])  # a box on bare floor: its bottom rows nearer
    holed = depth.copy()
    holed[179, :] = np.nan
    assert np.isnan(box_foot_ratio(box[:1], holed)[0])
    assert box_foot_ratio(np.zeros((0, 4)), depth).shape == (0,)
    with pytest.raises(ValueError, match="samples"):
        box_foot_ratio(box, depth, samples=0)
    with pytest.raises(ValueError, match="NaN or inf"):
        box_foot_ratio(np.array([[0.0, 0.0, np.nan, 5.0]]), depth)
    with pytest.raises(ValueError, match="depth must be"):
        box_foot_ratio(box, depth[0])


def test_unusable_depth_gives_invalid_points_and_falls_back_up_the_box():
    depth, _ = scene_depth(CAM)
    box = np.array([[100, 150, 124, 180]])
    nan = np.full_like(depth, np.nan)
    xy, valid = box_ground_points(box, nan, CAM)
    assert not valid[0] and np.isnan(xy).all()
    for bad in (0.0, -1.0, np.inf):
        assert not box_ground_points(box, np.full_like(depth, bad), CAM)[1][0]
    assert not box_ground_points(box, depth, CAM, max_depth=0.5)[1][0]
    # Bottom row lost: the row above is used, one row's worth of range nearer.
    holed = depth.copy()
    holed[179, :] = np.nan
    xy2, valid2 = box_ground_points(box, holed, CAM)
    assert valid2[0]
    ref = pixel_to_ground(torch.tensor([[112.0, 178.5]], dtype=torch.float64), CAM)[0].numpy()
    np.testing.assert_allclose(xy2, ref, atol=1e-4)


def test_box_edge_cases():
    depth, _ = scene_depth(CAM)
    xy, valid = box_ground_points(np.zeros((0, 4)), depth, CAM)
    assert xy.shape == (0, 2) and valid.shape == (0,)
    # Outside the image: clipped; entirely outside: invalid.
    xy, valid = box_ground_points(np.array([[-50, 150, 20, 400], [300, 10, 400, 20]]), depth, CAM)
    assert valid.tolist() == [True, False]
    with pytest.raises(ValueError, match="camera"):
        box_ground_points(np.array([[0, 0, 1, 1]]), depth[:100], CAM)
    with pytest.raises(ValueError, match="NaN"):
        box_ground_points(np.array([[0, 0, np.nan, 1]]), depth, CAM)
    with pytest.raises(ValueError, match="depth must be"):
        box_ground_points(np.array([[0, 0, 1, 1]]), depth[None], CAM)


def test_camera_from_info_and_frame_size_checks():
    info = {"fx": 112.0, "width": 224, "height": 224, "hfov_deg": 90.0, "mount_x": 0.3, "mount_y": 0.0}
    info |= {"mount_height": 0.55, "pitch_deg": 20.0, "near": 0.05}
    cam = camera_from_info(info)
    assert cam == CameraConfig() and math.isclose(cam.fx, 112.0)
    with pytest.raises(ValueError, match="lacks"):
        camera_from_info({"width": 224})
    with pytest.raises(ValueError, match="mount_y"):
        camera_from_info(info | {"mount_y": 0.1})
    assert camera_for_frame(None, {"camera": info}, 224, 224) == cam
    small = camera_for_frame(None, {}, 48, 64)
    assert (small.height, small.width, small.hfov_deg) == (48, 64, CAM.hfov_deg)
    with pytest.raises(ValueError, match="frame is 48x64"):
        camera_for_frame(CAM, {}, 48, 64)


@settings(max_examples=200, deadline=None)
@given(
    st.integers(1, 6).flatmap(
        lambda n: st.integers(1, 10).flatmap(
            lambda s: st.lists(
                st.lists(
                    st.one_of(
                        st.just(math.nan), st.floats(0.01, 40.0), st.sampled_from([1.0, 2.5, 2.5000001])
                    ),
                    min_size=s,
                    max_size=s,
                ),
                min_size=n,
                max_size=n,
            )
        )
    )
)
def test_row_nanmedian_equals_numpys_bit_for_bit(rows):
    z = np.array(rows, dtype=np.float64)
    z[np.isnan(z).all(1), 0] = 3.0  # every row holds a value
    np.testing.assert_array_equal(row_nanmedian(z), np.nanmedian(z, axis=1))


def test_row_nanmedian_rejects_an_empty_row_and_a_bad_shape():
    with pytest.raises(ValueError, match="at least one non-NaN"):
        row_nanmedian(np.array([[1.0, 2.0], [math.nan, math.nan]]))
    with pytest.raises(ValueError, match=r"\(N, S\)"):
        row_nanmedian(np.array([1.0, 2.0]))


@pytest.mark.parametrize("wall_x", [1.5, 3.0, 6.0])
def test_the_surface_point_is_the_facing_surface_of_the_box_band(wall_x):
    from recast_policy.grounding.geometry import box_surface_points

    depth, mask = scene_depth(CAM, wall_x, half_width=0.25, height=1.7)
    rows, cols = np.nonzero(mask)
    box = np.array([[cols.min(), rows.min(), cols.max() + 1, rows.max() + 1]], float)
    xy, valid = box_surface_points(box, depth, CAM)
    assert valid[0]
    np.testing.assert_allclose(xy[0], [wall_x, 0.0], atol=0.03)
    # The background past the body's edges is farther: a box 40 % too wide still finds the wall.
    wide = box + np.array([[-0.2, 0.0, 0.2, 0.0]]) * (box[0, 2] - box[0, 0])
    xy_wide, _ = box_surface_points(wide, depth, CAM)
    np.testing.assert_allclose(xy_wide[0], [wall_x, 0.0], atol=0.05)


def test_the_surface_point_refuses_bad_arguments_and_flags_boxes_without_depth():
    from recast_policy.grounding.geometry import box_surface_points

    depth = np.full((CAM.height, CAM.width), np.nan, np.float32)
    xy, valid = box_surface_points(np.array([[10, 10, 30, 60]]), depth, CAM)
    assert not valid[0] and np.isnan(xy[0]).all()
    assert box_surface_points(np.zeros((0, 4)), depth, CAM)[0].shape == (0, 2)
    with pytest.raises(ValueError, match="band"):
        box_surface_points(np.array([[10, 10, 30, 60]]), depth, CAM, band=(0.8, 0.2))
    with pytest.raises(ValueError, match="quantile"):
        box_surface_points(np.array([[10, 10, 30, 60]]), depth, CAM, quantile=1.5)
    with pytest.raises(ValueError, match="camera"):
        box_surface_points(np.array([[10, 10, 30, 60]]), depth[:-1], CAM)
    with pytest.raises(ValueError, match="NaN or inf"):
        box_surface_points(np.array([[10, np.nan, 30, 60]]), depth, CAM)
