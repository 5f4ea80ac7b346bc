import math

import pytest
import torch
from hypothesis import given
from hypothesis import strategies as st

from recast_policy.acmap import ACMapConfig, CameraConfig, lift_depth, pixel_to_ground, project_points
from recast_policy.acmap.camera import pixel_centres

CAM = ACMapConfig.preset("sim").camera


def horizon_row(cam: CameraConfig) -> float:
    return cam.cy - cam.fy * math.tan(math.radians(cam.pitch_deg))


@given(st.floats(0, 223.99), st.floats(0, 1))
def test_pixel_ground_pixel_round_trip(u, t):
    v = horizon_row(CAM) + 1.0 + t * (CAM.height - horizon_row(CAM) - 1.0)
    uv = torch.tensor([[u, v]], dtype=torch.float64)
    xy, valid = pixel_to_ground(uv, CAM)
    assert bool(valid.all())
    back, z = project_points(torch.cat([xy, torch.zeros(1, 1, dtype=torch.float64)], -1), CAM)
    assert float(z[0]) > 0
    assert torch.allclose(back, uv, atol=1e-6)


@given(st.floats(0.5, 9.5), st.floats(-3, 3))
def test_ground_pixel_ground_round_trip(x, y):
    p = torch.tensor([[x, y, 0.0]], dtype=torch.float64)
    uv, z = project_points(p, CAM)
    xy, valid = pixel_to_ground(uv, CAM)
    assert bool(valid.all()) and float(z[0]) > 0
    assert torch.allclose(xy, p[:, :2], atol=1e-6)


def test_rays_above_the_horizon_are_invalid():
    xy, valid = pixel_to_ground(torch.tensor([[112.0, 2.0], [112.0, 220.0]]), CAM)
    assert valid.tolist() == [False, True]
    assert xy[0].abs().sum() == 0


def test_optical_axis_hits_ground_at_the_pitch_distance():
    xy, valid = pixel_to_ground(torch.tensor([[CAM.cx, CAM.cy]], dtype=torch.float64), CAM)
    expected = CAM.mount_x + CAM.mount_height / math.tan(math.radians(CAM.pitch_deg))
    assert bool(valid[0]) and abs(float(xy[0, 0]) - expected) < 1e-9 and abs(float(xy[0, 1])) < 1e-9


def test_depth_lifting_inverts_projection():
    # Depth of the ground plane per pixel, lifted back, lies on the ground at the ray's hit.
    uv = pixel_centres(CAM, torch.float64)
    xy, valid = pixel_to_ground(uv, CAM)
    pts = torch.cat([xy, torch.zeros_like(xy[..., :1])], -1)
    _, z = project_points(pts, CAM)
    depth = torch.where(valid, z, torch.full_like(z, 50.0))[None]
    lifted = lift_depth(depth, CAM)[0]
    assert torch.allclose(lifted[valid][:, :2], xy[valid], atol=1e-6)
    assert float(lifted[valid][:, 2].abs().max()) < 1e-6


def test_left_of_robot_projects_left_in_image():
    uv, _ = project_points(torch.tensor([[3.0, 1.0, 0.0], [3.0, -1.0, 0.0]]), CAM)
    assert uv[0, 0] < CAM.cx < uv[1, 0]


def test_bad_depth_raises():
    with pytest.raises(ValueError, match="depth"):
        lift_depth(torch.full((1, 224, 224), float("nan")), CAM)
    with pytest.raises(ValueError, match="depth"):
        lift_depth(torch.zeros(1, 224, 224), CAM)
    with pytest.raises(ValueError, match="depth"):
        lift_depth(torch.ones(1, 100, 224), CAM)
