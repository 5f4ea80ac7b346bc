import pytest
import torch
from hypothesis import given
from hypothesis import strategies as st

from recast_policy.acmap import (
    ACMapConfig,
    bev_cell_centres,
    bev_lookup,
    ground_coverage,
    pixel_to_ground,
    project_points,
    rasterize_depth,
    rasterize_ground,
)
from recast_policy.acmap.camera import pixel_centres

CFG = ACMapConfig.preset("sim")
CAM, BEV = CFG.camera, CFG.bev


def ground_depth() -> torch.Tensor:
    xy, valid = pixel_to_ground(pixel_centres(CAM, torch.float64), CAM)
    _, z = project_points(torch.cat([xy, torch.zeros_like(xy[..., :1])], -1), CAM)
    return torch.where(valid, z, torch.full_like(z, 100.0)).to(torch.float32)[None]


def test_coverage_is_the_forward_frustum_within_range():
    cov = ground_coverage(CAM, BEV)
    cells = bev_cell_centres(BEV)
    assert cov.shape == (BEV.nx, BEV.ny)
    assert not bool(cov[cells[..., 0] < 0].any())  # nothing behind the robot
    ahead = (cells[..., 0] - 3.0).abs() < 0.03
    assert bool(cov[ahead & (cells[..., 1].abs() < 0.5)].all())
    rng = torch.linalg.norm(cells - torch.tensor([CAM.mount_x, 0.0]), dim=-1)
    assert not bool(cov[rng > BEV.max_range].any())


def test_constant_map_rasterises_to_constant_on_coverage():
    grid, cov = rasterize_ground(torch.full((2, 224, 224), 0.6), CAM, BEV)
    assert grid.shape == (2, BEV.nx, BEV.ny)
    assert torch.allclose(grid[:, cov], torch.tensor(0.6), atol=1e-6)
    assert float(grid[:, ~cov].abs().max()) == 0.0


def test_rasterised_cell_reads_its_pixel():
    # A map equal to the row index: each covered cell must read the row its ground point hits.
    rows = (torch.arange(224, dtype=torch.float32) + 0.5)[:, None].expand(224, 224)[None]
    grid, cov = rasterize_ground(rows, CAM, BEV)
    cells = bev_cell_centres(BEV)
    uv, _ = project_points(torch.cat([cells, torch.zeros_like(cells[..., :1])], -1), CAM)
    err = (grid[0][cov] - uv[..., 1][cov].clamp(0.5, 223.5)).abs()
    assert float(err.max()) < 0.51


def test_depth_rasterisation_of_flat_ground_matches_coverage():
    values = torch.full((1, 224, 224), 0.8)
    grid, cov = rasterize_depth(values, ground_depth(), CAM, BEV, stride=1)
    ground_cov = ground_coverage(CAM, BEV)
    assert float(grid[cov].min()) == pytest.approx(0.8)
    # Near the robot every ground cell is hit by some pixel.
    cells = bev_cell_centres(BEV)
    near = ground_cov & (cells[..., 0] < 4.0) & (cells[..., 0] > 1.0)
    assert float(cov[0][near].float().mean()) > 0.95


def test_depth_rasterisation_shadows_behind_an_obstacle():
    # A wall 3 m ahead across the central columns: cells behind it keep its value and are covered.
    depth = ground_depth()
    values = torch.ones(1, 224, 224)
    uv = pixel_centres(CAM)
    wall_cols = (uv[..., 0] > 92) & (uv[..., 0] < 132)
    xy, valid = pixel_to_ground(uv, CAM)
    beyond = wall_cols & ((~valid) | (xy[..., 0] > 3.0))
    # Depth along the optical axis of a vertical wall at x = 3 m.
    from recast_policy.acmap.camera import pixel_rays

    rays = pixel_rays(uv.to(torch.float64), CAM)
    lam = (3.0 - CAM.mount_x) / rays[..., 0]
    z_cam = lam  # the camera-frame ray has unit z, so lam is the optical depth
    depth = torch.where(beyond[None], z_cam.to(torch.float32)[None], depth)
    values = torch.where(beyond[None], torch.zeros(1), values)
    grid, cov = rasterize_depth(values, depth, CAM, BEV, stride=1)
    cells = bev_cell_centres(BEV)
    behind = (cells[..., 0] > 4.0) & (cells[..., 0] < 6.0) & (cells[..., 1].abs() < 0.3)
    assert bool(cov[0][behind].all())
    assert float(grid[0][behind].max()) == 0.0


@given(st.floats(-1.9, 9.9), st.floats(-4.9, 4.9))
def test_lookup_reads_the_containing_cell(x, y):
    grid = torch.arange(BEV.nx * BEV.ny, dtype=torch.float32).view(1, BEV.nx, BEV.ny)
    cov = torch.ones(BEV.nx, BEV.ny, dtype=torch.bool)
    val, ok = bev_lookup(grid, cov, torch.tensor([[[x, y]]]), BEV)
    assert bool(ok[0, 0])
    i, j = divmod(int(val[0, 0]), BEV.ny)
    tol = 1e-5
    assert BEV.x_min + i * BEV.resolution - tol <= x <= BEV.x_min + (i + 1) * BEV.resolution + tol
    assert BEV.y_min + j * BEV.resolution - tol <= y <= BEV.y_min + (j + 1) * BEV.resolution + tol


def test_lookup_outside_grid_or_coverage_is_untrusted():
    grid = torch.ones(1, BEV.nx, BEV.ny)
    cov = ground_coverage(CAM, BEV)
    val, ok = bev_lookup(grid, cov, torch.tensor([[[20.0, 0.0], [-1.0, 0.0], [3.0, 0.0]]]), BEV)
    assert ok.tolist() == [[False, False, True]]
    assert val.tolist() == [[0.0, 0.0, 1.0]]


def test_bad_inputs_name_the_argument():
    with pytest.raises(ValueError, match="maps"):
        rasterize_ground(torch.ones(1, 10, 10), CAM, BEV)
    with pytest.raises(ValueError, match="maps"):
        rasterize_ground(torch.full((1, 224, 224), float("inf")), CAM, BEV)
    with pytest.raises(ValueError, match="points"):
        bev_lookup(
            torch.ones(1, BEV.nx, BEV.ny), ground_coverage(CAM, BEV), torch.full((1, 2, 2), float("nan")), BEV
        )
