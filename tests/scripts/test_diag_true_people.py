import math

import numpy as np
import pytest
from floors import open_floor
from script_module import load_script

from envs.layout import Pedestrian
from envs.nav_env import RecastNavEnv


def _module():
    return load_script("diag_true_people")


def _mpc_view(method, env):
    """The robot's pose, the people `method`'s tracker hands its MPC (body frame), the MPC's
    prediction of them, its number of substeps and the MPC."""
    import torch

    st = env.state
    pose = np.array([st.x, st.y, st.yaw])
    people = torch.as_tensor(method.nav.tracker.state_body(pose), dtype=torch.float32)
    mpc = method.nav.planner.mpc
    return pose, people, mpc._predict_people(people), mpc.cfg.horizon * mpc.cfg.substeps, mpc


def _prediction_against(method_cls, predictor):
    """Run `method_cls` 2 s beside a walker whose route turns at (3, 3) (constant velocity
    would carry them on along +x); return its MPC's prediction px, py, wt of the people it is
    handed, those people (body frame), `predictor(crowd, steps, dt, xy, yaw)`'s prediction of
    the walker in the body frame (T, 2), and the MPC."""

    walker = Pedestrian(((0.0, 3.0), (3.0, 3.0), (3.0, 8.0)), speed=1.0, ignores_robot=True)
    env = RecastNavEnv("office")
    obs, info = env.reset(options={"layout": open_floor(goal=(9.0, 0.0), pedestrians=(walker,))})
    method = method_cls()
    method.reset(obs, info, env)
    for _ in range(20):
        obs, *_, info = env.step(np.zeros(2, np.float32))
    pose, people, (px, py, wt), steps, mpc = _mpc_view(method, env)
    world = predictor(env.crowd, steps, mpc.cfg.dt, pose[:2], float(pose[2]))[:, 0]  # (T, 2)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    env.close()
    return px, py, wt, people, (world - pose[:2]) @ np.array([[c, s], [-s, c]]).T, mpc


def _reset_privileged(method_cls, pedestrians, steps: int = 5):
    """`method_cls` reset on an open floor with `pedestrians` (refused first without the
    environment), after `steps` standing ticks; returns (method, env)."""
    env = RecastNavEnv("office")
    obs, info = env.reset(options={"layout": open_floor(goal=(9.0, 0.0), pedestrians=tuple(pedestrians))})
    method = method_cls()
    with pytest.raises(RuntimeError, match="privileged"):
        method.reset(obs, info, None)
    method.reset(obs, info, env)
    for _ in range(steps):
        env.step(np.zeros(2, np.float32))
    return method, env


def test_the_diagnostic_hands_the_planner_every_pedestrians_true_state_in_the_body_frame():
    mod = _module()
    walker = Pedestrian(((3.0, 2.0), (3.0, -2.0)), speed=1.0)
    far = Pedestrian(((30.0, 0.0), (31.0, 0.0)), speed=1.0)
    method, env = _reset_privileged(mod.TruePeopleMPC, (walker, far))
    crowd = env.crowd
    pose = np.array([1.0, 1.0, math.pi / 2])  # at (1, 1) facing +y
    got = method.nav.tracker.state_body(pose)
    assert got.shape == (1, 4)  # the one 30 m away is beyond RANGE
    dx, dy = crowd.pos[0] - pose[:2]
    np.testing.assert_allclose(got[0, :2], [dy, -dx], atol=1e-9)  # body x = world y here
    np.testing.assert_allclose(got[0, 2:], [crowd.vel[0, 1], -crowd.vel[0, 0]], atol=1e-9)
    env.close()


def test_the_camera_diagnostic_hands_over_only_the_people_in_view_and_keeps_them_2_s():
    mod = _module()
    ahead = Pedestrian(((3.0, -2.0), (3.0, 2.0)), speed=1.0)  # crosses 3 m in front
    behind = Pedestrian(((-3.0, -2.0), (-3.0, 2.0)), speed=1.0)  # never in the forward view
    method, env = _reset_privileged(mod.CameraTruePeopleMPC, (ahead, behind))
    st = env.state
    pose = np.array([st.x, st.y, st.yaw])
    got = method.nav.tracker.state_body(pose)
    assert got.shape == (1, 4)  # the one behind is not handed over
    np.testing.assert_allclose(got[0, :2], env.crowd.pos[0] - pose[:2], atol=1e-9)  # facing +x
    seen_pos, seen_vel = env.crowd.pos[0].copy(), env.crowd.vel[0].copy()
    t_seen = env.steps * 0.1
    # Turned away (facing -y, both people 75 degrees off the heading), the person is kept at
    # constant velocity from the last sighting for 2 s.
    away = np.array([st.x, st.y, -math.pi / 2])
    for _ in range(10):
        env.step(np.zeros(2, np.float32))
    env.state.yaw = away[2]
    got = method.nav.tracker.state_body(away)
    assert got.shape == (1, 4)
    wx, wy = seen_pos + seen_vel * (env.steps * 0.1 - t_seen) - away[:2]
    np.testing.assert_allclose(got[0, :2], [-wy, wx], atol=1e-6)  # body x = -world y here
    for _ in range(11):
        env.step(np.zeros(2, np.float32))
    assert method.nav.tracker.state_body(away).shape == (0, 4)  # 2.1 s unseen: dropped
    env.close()


def test_the_model_diagnostic_hands_the_mpc_the_crowd_models_prediction_in_the_body_frame():
    px, py, wt, people, body, mpc = _prediction_against(
        _module().ModelPeopleMPC, lambda crowd, *a: crowd.predict(*a)
    )
    np.testing.assert_allclose(px[:, 0].numpy(), body[:, 0], atol=1e-4)
    np.testing.assert_allclose(py[:, 0].numpy(), body[:, 1], atol=1e-4)
    assert float(py[-1, 0] - people[0, 1]) > 1.0  # the turn is in the prediction
    assert wt.shape == (mpc.cfg.horizon * mpc.cfg.substeps,) and float(wt[-1]) == 0.0  # past the horizon
    assert mpc._predict_people(None) is None


def test_the_partial_foresight_diagnostics_predict_by_their_own_crowd_predictors():
    mod = _module()
    ladder = load_script("diag_expert_ladder")
    assert set(mod.METHODS) == {
        "mpc_true_people",
        "mpc_true_people_camera",
        "mpc_model_people",
        "mpc_model_people_no_turnback",
        "mpc_model_people_route_blind",
        "mpc_true_people_route_follow",
        "mpc_true_people_history",
        "mpc_true_people_camera_history",
    }
    for name, predictor in (
        ("mpc_model_people_no_turnback", ladder.predict_no_turnback),
        ("mpc_model_people_route_blind", ladder.predict_route_blind),
    ):
        px, py, _, _, body, _ = _prediction_against(mod.METHODS[name], predictor)
        np.testing.assert_allclose(px[:, 0].numpy(), body[:, 0], atol=1e-4)
        np.testing.assert_allclose(py[:, 0].numpy(), body[:, 1], atol=1e-4)


def test_the_route_follow_diagnostic_predicts_by_the_true_route_in_the_body_frame():
    mod = _module()
    pred = load_script("diag_prediction")
    walker = Pedestrian(((6.0, 0.3), (0.5, 0.3)), speed=1.0, ignores_robot=True)  # down the route
    method, env = _reset_privileged(mod.RouteFollowPeopleMPC, (walker,), steps=0)
    assert method.path is not None and np.linalg.norm(method.path[-1] - np.array([9.0, 0.0])) < 0.3
    obs, info = env.reset(options={"layout": env.layout})
    method.reset(obs, info, env)
    for _ in range(10):
        obs, *_, info = env.step(method.act(obs, info))
    pose, _, (px, py, _), steps, mpc = _mpc_view(method, env)
    world = pred.route_follow_prediction(method.path, env.crowd.pos, env.crowd.vel, steps, mpc.cfg.dt)[:, 0]
    c, s = math.cos(pose[2]), math.sin(pose[2])
    body = (world - pose[:2]) @ np.array([[c, s], [-s, c]]).T
    np.testing.assert_allclose(px[:, 0].numpy(), body[:, 0], atol=1e-4)
    np.testing.assert_allclose(py[:, 0].numpy(), body[:, 1], atol=1e-4)
    env.close()


def test_the_history_diagnostic_keeps_every_tick_of_the_crowd_and_reads_it():
    mod = _module()
    walker = Pedestrian(((3.0, 2.0), (3.0, -2.0)), speed=1.0, ignores_robot=True)
    method, env = _reset_privileged(mod.HistoryPeopleMPC, (walker,), steps=0)
    pos, vel = np.array([[3.0, 0.0]]), np.array([[0.0, -1.0]])
    cv = pos[None] + vel[None] * (np.arange(1, 51) * 0.1)[:, None, None]
    np.testing.assert_allclose(method.world_prediction(pos, vel, 50, 0.1), cv)  # nothing seen yet
    obs, info = env.reset(options={"layout": env.layout})
    method.reset(obs, info, env)
    for _ in range(12):
        obs, *_, info = env.step(method.act(obs, info))
    assert len(method.past) == 12 and method.past[-1][0].shape == (1, 2)
    out = method.world_prediction(pos, vel, 50, 0.1)
    assert out.shape == (50, 1, 2) and np.isfinite(out).all()
    env.close()
