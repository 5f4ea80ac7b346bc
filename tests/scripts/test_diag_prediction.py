import numpy as np
import pytest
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
    with pytest.raises(SystemExit) as e:
        mod.main(["--seconds=2"])
    assert e.value.code == 2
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


def test_route_follow_keeps_walkers_on_the_route_either_way_and_leaves_the_rest():
    mod = load_script("diag_prediction")
    path = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 4.0]])  # east, then north at x = 4
    pos = np.array([[3.0, 0.2], [4.1, 3.0], [2.0, 2.0], [1.0, 0.0], [2.0, 0.0]])
    vel = np.array([[1.0, 0.0], [0.0, -1.0], [1.0, 0.0], [0.0, 1.0], [0.1, 0.0]])
    # with the route; against it; 2 m off it; across it; standing
    out = mod.route_follow_prediction(path, pos, vel, 20, 0.1)
    assert out.shape == (20, 5, 2)
    np.testing.assert_allclose(out[-1, 0], [4.0, 1.2], atol=1e-6)  # round the bend, shifted 0.2 m
    np.testing.assert_allclose(out[-1, 1], [4.1, 1.0], atol=1e-6)  # back along it the other way
    cv = pos[None] + vel[None] * (np.arange(1, 21) * 0.1)[:, None, None]
    np.testing.assert_allclose(out[:, 2:], cv[:, 2:])
    far = mod.route_follow_prediction(path, pos[:1], vel[:1], 60, 0.1)
    np.testing.assert_allclose(far[-1, 0], [4.0, 4.2], atol=1e-6)  # stops at the route's end
    with pytest.raises(ValueError, match="path must be"):
        mod.route_follow_prediction(np.zeros((1, 2)), pos, vel, 5, 0.1)


def test_history_reads_what_a_walker_did_next_at_the_same_place_and_heading():
    mod = load_script("diag_prediction")
    dt, n = 0.1, 20
    t = np.arange(60) * dt  # one earlier walker: east along y = 0 until x = 3 (t = 3 s), then north
    xy = np.where(t[:, None] < 3.0, np.stack([t, 0 * t], 1), np.stack([3.0 + 0 * t, t - 3.0], 1))
    v = np.where(t[:, None] < 3.0, [[1.0, 0.0]], [[0.0, 1.0]])
    past_pos, past_vel, past_active = xy[:, None], v[:, None], np.ones((60, 1), bool)
    pos = np.array([[2.0, 0.1], [2.0, 0.1], [2.0, 3.0]])
    vel = np.array([[1.0, 0.0], [-1.0, 0.0], [1.0, 0.0]])  # the same walk; the other way; elsewhere
    out, used = mod.history_prediction(past_pos, past_vel, past_active, pos, vel, n, dt)
    assert used.tolist() == [True, False, False]
    assert out[-1, 0, 1] > 0.5 and out[-1, 0, 0] < 3.5  # turned north about x = 3 (cv: (4, 0.1))
    cv = pos[None] + vel[None] * (np.arange(1, n + 1) * dt)[:, None, None]
    np.testing.assert_allclose(out[:, 1:], cv[:, 1:])
    none, used0 = mod.history_prediction(past_pos[:10], past_vel[:10], past_active[:10], pos, vel, n, dt)
    assert not used0.any()  # no earlier walk known `n` steps ahead
    np.testing.assert_allclose(none, cv)


def test_the_report_splits_errors_by_role_and_by_history_found():
    mod = load_script("diag_prediction")
    floor = open_floor(pedestrians=(Pedestrian(((0.0, 0.0), (5.0, 0.0)), speed=1.0, loop=True),))
    e = mod.prediction_errors(floor, 30.0)
    assert set(mod.PREDICTORS) | set(mod.EXTRA) == set(e)
    assert e["role"].shape == (1, e["cv"].shape[1]) and (e["role"] == -1).all()  # no roles given
    assert e["history_used"].any()  # back and forth on one line: the history knows the turn back
    at_turn = e["history_used"][0] > 0
    assert e["history"][-1, at_turn].mean() < e["cv"][-1, at_turn].mean()
