import math

import numpy as np
import pytest
from script_module import load_script


def _module():
    return load_script("diag_tracker")


def _walk(n: int = 60, speed: float = 1.0, noise: float = 0.0, seed: int = 0) -> dict:
    """A recorded episode: the robot still at the origin facing +x, one person walking along
    y = 0.3 from x = 4 m toward it at `speed`, detected every tick with `noise` m of Gaussian
    position noise."""
    rng = np.random.default_rng(seed)
    ticks = []
    for k in range(n):
        t = k * 0.1
        p = np.array([[4.0 - speed * t, 0.3]])
        ticks.append(
            {
                "t": t,
                "pose": np.zeros(3),
                "det": p + rng.normal(0.0, noise, p.shape),
                "view": (np.array([0.3, 0.0, 0.0]), math.radians(45.0)),
                "pos": p.copy(),
                "vel": np.array([[-speed, 0.0]]),
                "started": np.array([True]),
            }
        )
    return {"family": "office", "index": 0, "ticks": ticks}


def test_the_window_tracker_recovers_a_straight_walks_velocity_exactly():
    mod = _module()
    tr = mod.WindowTracker(window=0.8)
    for k in range(8):
        tr.update(np.array([[1.0 + 0.1 * k, 2.0 - 0.05 * k]]), 0.1 * k)
    (state,) = tr.state_body(np.zeros(3))
    np.testing.assert_allclose(state[2:], [1.0, -0.5], atol=1e-9)


def test_a_perfectly_detected_walker_is_always_found_and_the_scores_see_the_smoothing_lag():
    mod = _module()
    ep = _walk()
    exact = mod.summarise([mod.score(ep, lambda: mod.WindowTracker(window=0.5), 1)])
    assert exact["recall"] == 1.0 and exact["false"] == 0
    assert exact["pos_err_m"] < 1e-9
    # The first decision's track is new (no velocity yet); every later one is exact.
    assert exact["vel_err_mps"] < 1.0 / exact["scored"] + 1e-9
    smoothed = mod.summarise([mod.score(ep, lambda: mod.PersonTracker(), mod.STEPS_PER_DECISION)])
    assert smoothed["recall"] == 1.0
    assert smoothed["vel_err_mps"] > 0.05  # the smoothed estimate lags a walker at 1 m/s
    assert smoothed["pred_1s_m"] > exact["pred_1s_m"]


def test_people_out_of_view_or_far_are_not_scored_and_phantom_tracks_count_as_false():
    mod = _module()
    ep = _walk(n=20)
    for tk in ep["ticks"]:
        tk["pos"] = np.vstack([tk["pos"], [[-3.0, 0.0], [9.0, 0.0]]])  # behind, beyond NEAR
        tk["vel"] = np.vstack([tk["vel"], [[0.0, 0.0], [0.0, 0.0]]])
        tk["started"] = np.array([True, True, True])
        tk["det"] = np.vstack([tk["det"], [[2.0, -2.5]]])  # nobody stands there
    out = mod.score(ep, lambda: mod.PersonTracker(), 1)
    assert out["n"] == 4  # the walker at the 4 decisions; the other two are never scored
    assert out["hit"] == 4
    assert out["false"] == 4  # the phantom, at every decision


def test_the_kalman_tracker_converges_on_a_walk_and_the_ray_shift_moves_detections_outward():
    mod = _module()
    ep = _walk(n=60, noise=0.05, seed=1)
    kal = mod.summarise([mod.score(ep, lambda: mod.KalmanTracker(), 1)])
    assert kal["recall"] == 1.0
    assert kal["pos_err_m"] < 0.1 and kal["vel_err_mps"] < 0.5
    tr = mod.KalmanTracker(noise=0.01)
    for k in range(30):
        tr.update(np.array([[0.1 * k, 1.0]]), 0.1 * k)
    (state,) = tr.state_body(np.zeros(3))
    np.testing.assert_allclose(state[2:], [1.0, 0.0], atol=0.05)
    moved = mod.shifted(_walk(n=1), 0.2)
    cam = moved["ticks"][0]["view"][0][:2]
    before = np.linalg.norm(_walk(n=1)["ticks"][0]["det"][0] - cam)
    assert np.linalg.norm(moved["ticks"][0]["det"][0] - cam) == pytest.approx(before + 0.2)


def test_raw_detections_are_scored_without_a_tracker_and_the_surface_points_replace_them():
    mod = _module()
    ep = _walk(n=20)
    for tk in ep["ticks"]:
        tk["det_surface"] = tk["pos"] + np.array([[-0.1, 0.0]])  # 0.1 m short along the ray
        tk["det"] = tk["pos"] + np.array([[-0.3, 0.0]])
    raw = mod.raw_errors(ep)
    assert raw["n"] == 20 and raw["hit"] == 20
    np.testing.assert_allclose(raw["pos"], 0.3, atol=0.02)
    assert np.mean(raw["ray"]) < -0.25  # short of the centre, toward the robot
    surf = mod.raw_errors(mod.surface(ep))
    np.testing.assert_allclose(surf["pos"], 0.1, atol=0.01)
    # A straight walk at constant velocity never changes it; a turn by 90 degrees does.
    assert mod.velocity_change(ep) == [0.0] * len(mod.velocity_change(ep)) and mod.velocity_change(ep)
    for tk in ep["ticks"][10:]:
        tk["vel"] = np.array([[0.0, 1.0]])
    assert max(mod.velocity_change(ep)) == pytest.approx(math.sqrt(2.0))
