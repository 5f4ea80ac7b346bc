import math

import pytest

from recast_policy.acmap import ACMapConfig, BEVConfig, CameraConfig, SelectionConfig
from recast_policy.acmap import config as config_module
from recast_policy.judge.answer import NUM_ZONES


def test_defaults_and_presets_construct():
    for cfg in (CameraConfig(), BEVConfig(), SelectionConfig(), ACMapConfig()):
        assert cfg == type(cfg)()
    assert ACMapConfig.preset("real").selection.window == (0.0, 3.0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"width": 0}, r"CameraConfig\.width must be an int >= 1, got 0"),
        ({"height": -4}, r"CameraConfig\.height must be an int >= 1, got -4"),
        ({"width": 224.0}, r"CameraConfig\.width must be an int >= 1, got 224\.0"),
        ({"hfov_deg": 0.0}, r"CameraConfig\.hfov_deg must be in \(0, 180\), got 0\.0"),
        ({"hfov_deg": 180.0}, r"CameraConfig\.hfov_deg must be in \(0, 180\), got 180\.0"),
        ({"hfov_deg": math.nan}, r"CameraConfig\.hfov_deg must be a finite number, got nan"),
        ({"mount_height": 0.0}, r"CameraConfig\.mount_height must be > 0, got 0\.0"),
        ({"mount_x": math.inf}, r"CameraConfig\.mount_x must be a finite number, got inf"),
        ({"pitch_deg": 95.0}, r"CameraConfig\.pitch_deg must be in \[-90, 90\], got 95\.0"),
    ],
)
def test_camera_config_rejects_bad_values(kwargs, match):
    with pytest.raises(ValueError, match=match):
        CameraConfig(**kwargs)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"resolution": 0.0}, r"BEVConfig\.resolution must be > 0, got 0\.0"),
        ({"resolution": -0.05}, r"BEVConfig\.resolution must be > 0, got -0\.05"),
        ({"x_min": 10.0}, r"BEVConfig\.x_min must be < x_max, got \(10\.0, 10\.0\)"),
        ({"y_min": 6.0}, r"BEVConfig\.y_min must be < y_max, got \(6\.0, 5\.0\)"),
        ({"max_range": 0.0}, r"BEVConfig\.max_range must be > 0, got 0\.0"),
        ({"x_max": math.nan}, r"BEVConfig\.x_max must be a finite number, got nan"),
        (
            {"resolution": 100.0},
            r"BEVConfig grid must have at least one cell per axis, got \(nx, ny\) = \(0, 0\)",
        ),
    ],
)
def test_bev_config_rejects_bad_values(kwargs, match):
    with pytest.raises(ValueError, match=match):
        BEVConfig(**kwargs)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"tau": -0.1}, r"SelectionConfig\.tau must be in \[0, 1\], got -0\.1"),
        ({"tau": 1.5}, r"SelectionConfig\.tau must be in \[0, 1\], got 1\.5"),
        ({"window": (4.0, 1.0)}, r"SelectionConfig\.window must satisfy 0 <= lo < hi, got \(4\.0, 1\.0\)"),
        ({"window": (-1.0, 1.0)}, r"SelectionConfig\.window must satisfy 0 <= lo < hi, got \(-1\.0, 1\.0\)"),
        ({"window": (1.0,)}, r"SelectionConfig\.window must be a \(lo, hi\) pair, got \(1\.0,\)"),
        ({"window": (1.0, math.inf)}, r"SelectionConfig\.window\[1\] must be a finite number, got inf"),
        ({"percentile": 101.0}, r"SelectionConfig\.percentile must be in \[0, 100\], got 101\.0"),
        ({"percentile": math.nan}, r"SelectionConfig\.percentile must be a finite number, got nan"),
        ({"align_weight": -1.0}, r"SelectionConfig\.align_weight must be >= 0, got -1\.0"),
        ({"align_weight": math.inf}, r"SelectionConfig\.align_weight must be a finite number, got inf"),
        ({"sigma_theta_deg": 0.0}, r"SelectionConfig\.sigma_theta_deg must be > 0, got 0\.0"),
        ({"densify_spacing": 0.0}, r"SelectionConfig\.densify_spacing must be > 0, got 0\.0"),
    ],
)
def test_selection_config_rejects_bad_values(kwargs, match):
    with pytest.raises(ValueError, match=match):
        SelectionConfig(**kwargs)


def test_heading_zones_must_match_the_judge():
    assert config_module._JUDGE_NUM_ZONES == NUM_ZONES
    assert ACMapConfig(heading_zones=NUM_ZONES).heading_zones == 7
    for bad in (5, 1, 0):
        with pytest.raises(
            ValueError, match=rf"ACMapConfig\.heading_zones must be 7, got {bad}: the judge's heading query"
        ):
            ACMapConfig(heading_zones=bad)
