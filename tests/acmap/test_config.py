import pytest

from recast_policy.acmap import ACMapConfig, SelectionConfig


def test_presets_match_the_paper():
    sim, real = ACMapConfig.preset("sim"), ACMapConfig.preset("real")
    assert (sim.radius, sim.selection.tau, sim.selection.window) == (0.25, 0.35, (1.0, 4.0))
    assert (real.radius, real.selection.tau, real.selection.window[1]) == (0.4, 0.15, 3.0)
    for c in (sim, real):
        assert c.gamma == 1.3 and c.selection.percentile == 10 and c.selection.align_weight == 1
        assert c.selection.sigma_theta_deg == 45 and c.camera.width == c.camera.height == 224
        assert c.bev.resolution == 0.05 and (c.bev.nx, c.bev.ny) == (240, 200)
        assert c.num_modes == 10 and c.horizon == 10
        assert c.inflated_radius == c.radius + c.robot_half_width


def test_unknown_preset_lists_valid_ones():
    with pytest.raises(ValueError, match="'sim', 'real'"):
        ACMapConfig.preset("mars")


def test_overrides_and_validation():
    assert ACMapConfig.preset("sim", radius=0.5).radius == 0.5
    with pytest.raises(ValueError, match="gamma"):
        ACMapConfig(gamma=0.5)
    with pytest.raises(ValueError, match="window"):
        ACMapConfig(selection=SelectionConfig(window=(4.0, 1.0)))
