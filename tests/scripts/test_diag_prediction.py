import numpy as np
from floors import open_floor
from script_module import load_script

from envs.layout import Pedestrian


def test_constant_velocity_is_exact_on_a_straight_walk_and_misses_a_turn():
    mod = load_script("diag_prediction")
    straight = open_floor(pedestrians=(Pedestrian(((0.0, 0.0), (12.0, 0.0)), speed=1.0, loop=False),))
    turning = open_floor(
        pedestrians=(Pedestrian(((0.0, 0.0), (3.0, 0.0), (3.0, 4.0), (-1.0, 4.0)), speed=1.0, loop=False),)
    )
    e_straight = mod.prediction_errors(straight, 6.0)
    e_turn = mod.prediction_errors(turning, 6.0)
    assert e_straight["cv"].shape[0] == len(mod.HORIZONS) and e_straight["cv"].shape[1] >= 2
    assert e_straight["cv"].max() < 0.1  # at cruising speed a straight walk is constant velocity
    assert e_turn["cv"].max() > 1.0 and e_turn["route_blind"].max() > 1.0  # the turn is missed
    s = mod.summarise(e_turn)
    assert s["cv"]["n"] == e_turn["cv"].shape[1] and len(s["cv"]["mean_m"]) == len(mod.HORIZONS)


def test_the_script_refuses_a_walk_shorter_than_its_horizon(capsys):
    mod = load_script("diag_prediction")
    try:
        mod.main(["--seconds=2"])
    except SystemExit as e:
        assert e.code == 2
    assert "--seconds" in capsys.readouterr().err
    assert np.isfinite(max(mod.HORIZONS))


def test_the_geodesic_predictor_follows_a_corridor_round_its_bend():
    from envs.planning import CostGrid

    mod = load_script("diag_prediction")
    res = 0.2
    cost = np.full((30, 30), np.inf)  # (ny, nx) over [0, 6] x [0, 6]
    cost[0:5, 0:25] = 1.0  # a corridor along x, y in [0, 1], to x = 5 ...
    cost[0:30, 20:25] = 1.0  # ... that turns up along y, x in [4, 5]
    grid = CostGrid(cost, 0.0, 0.0, res)
    pos = np.array([[3.0, 0.5], [1.0, 0.5]])
    vel = np.array([[1.0, 0.0], [0.1, 0.0]])  # a walker heading for the bend; one standing
    out = mod.geodesic_prediction(grid, pos, vel, 30, 0.1)
    assert out.shape == (30, 2, 2)
    end = out[-1, 0]
    assert 4.0 <= end[0] <= 5.0 and end[1] > 1.5  # round the bend; constant velocity: (6, 0.5)
    np.testing.assert_allclose(np.linalg.norm(np.diff(out[:, 0], axis=0), axis=1).sum(), 2.9, atol=0.15)
    np.testing.assert_allclose(out[:, 1], pos[1] + vel[1] * (np.arange(1, 31) * 0.1)[:, None])
