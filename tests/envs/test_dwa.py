"""The `dwa` baseline and its Fox et al. variant `dwa_fox` on explicit scenarios."""

from __future__ import annotations

import numpy as np
import pytest
from floors import drive, open_floor

from envs.layout import Body
from envs.methods import make_method
from envs.methods.dwa import DWAMethod, DWAParams
from envs.nav_env import RecastNavEnv
from envs.robot import RobotLimits

LIM = RobotLimits()


def test_params_refuse_an_unknown_velocity_source_and_a_bad_window():
    with pytest.raises(ValueError, match=r"DWAParams.velocity must be one of command, odometry, got 'gps'"):
        DWAParams(velocity="gps")
    for bad in (0.0, -0.1, float("nan"), float("inf")):
        with pytest.raises(ValueError, match=r"DWAParams\.window must be finite and > 0"):
            DWAParams(window=bad)
    with pytest.raises(ValueError, match=r"DWAParams\.velocity"):
        make_method("dwa", velocity="gps")


def _first_obs():
    env = RecastNavEnv("office")
    obs, info = env.reset(options={"layout": open_floor()})
    env.close()
    return obs, info


def _moved(obs: dict, forward: float, turn: float = 0.0) -> dict:
    x, y, yaw = obs["pose"]
    return {**obs, "pose": np.array([x + forward * np.cos(yaw), y + forward * np.sin(yaw), yaw + turn])}


def test_the_odometry_window_is_centred_on_the_measured_velocity():
    obs, info = _first_obs()
    m = DWAMethod(velocity="odometry", window=0.1)
    m.reset(obs, info)
    # The first step measures no motion: the window is 0 +- a_max * 0.1 s.
    v, w = m.act(obs, info)
    assert 0.0 <= v <= LIM.a_max * 0.1 + 1e-6 and abs(w) <= LIM.alpha_max * 0.1 + 1e-6
    # The base moved 0.07 m and turned 0.02 rad in one control period: 0.7 m/s and 0.2 rad/s.
    v, w = m.act(_moved(obs, 0.07, 0.02), info)
    assert 0.7 - LIM.a_max * 0.1 - 1e-6 <= v <= 0.7 + LIM.a_max * 0.1 + 1e-6
    assert 0.2 - LIM.alpha_max * 0.1 - 1e-6 <= w <= 0.2 + LIM.alpha_max * 0.1 + 1e-6


def test_a_blocked_base_recentres_only_the_odometry_window():
    """After a command of 1 m/s that the base could not carry out (the pose did not move), the
    frozen baseline's window still assumes 1 m/s; the odometry window starts from standstill."""
    obs, info = _first_obs()
    frozen, fox = DWAMethod(), DWAMethod(velocity="odometry", window=0.1)
    for m in (frozen, fox):
        m.reset(obs, info)
        m.v = 1.0
    assert frozen.act(obs, info)[0] >= 1.0 - LIM.a_max * 0.5 - 1e-6
    assert fox.act(obs, info)[0] <= LIM.a_max * 0.1 + 1e-6


def _drive(method: str, layout, steps: int = 300) -> dict:
    metrics, extra = drive(method, layout, steps)
    return {**metrics, "ever_in_contact": extra["ever_in_contact"], "final_pose": extra["final_pose"]}


@pytest.mark.parametrize("method", ["dwa", "dwa_fox"])
def test_it_passes_a_box_beside_the_straight_line_without_touching_it(method):
    box = Body("box", 4.0, 0.6, 0.0, "box", (0.8, 0.8, 1.0), name="box_1")
    m = _drive(method, open_floor(bodies=(box,)))
    assert m["success"] and not m["ever_in_contact"] and m["path_length"] < 8.5


@pytest.mark.parametrize("method", ["dwa", "dwa_fox"])
def test_a_box_square_on_the_straight_line_stops_it_short_the_named_local_minimum(method):
    box = Body("box", 4.0, 0.0, 0.0, "box", (0.8, 0.8, 1.0), name="box_1")
    m = _drive(method, open_floor(bodies=(box,)), steps=200)
    # 20 s on, where the open floor takes 7 s: still short of the box's near face (x = 3.6).
    assert "success" not in m and not m["ever_in_contact"] and m["final_pose"][0] < 3.0


def test_the_measured_velocity_is_the_base_s_own():
    """Odometry differenced over one step gives the velocity the environment's base carried out
    (accelerating under its limits, and stopped dead by a wall)."""
    wall = Body("wall", 1.2, 0.0, 0.0, "box", (0.2, 4.0, 2.0), name="wall_1")
    env = RecastNavEnv("office")
    obs, info = env.reset(options={"layout": open_floor(bodies=(wall,))})
    m = DWAMethod(velocity="odometry", window=0.1)
    m.reset(obs, info)
    seen = []
    for _ in range(25):
        obs, *_ = env.step(np.array([1.0, 0.3], np.float32))
        st = env.unwrapped.state
        seen.append((m._centre(np.asarray(obs["pose"])), (st.v, st.w), st.in_contact))
    env.close()
    moving = [(c, t) for c, t, contact in seen if not contact]
    assert len(moving) >= 5
    for (v, w), (tv, tw) in moving:
        assert v == pytest.approx(tv, abs=0.02) and w == pytest.approx(tw, abs=1e-6)
    assert seen[-1][2], "the wall should have stopped the base"
    assert abs(seen[-1][0][0]) < 1e-6
