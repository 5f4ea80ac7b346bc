import math

import numpy as np
import pytest
from floors import open_floor
from script_module import load_script

from envs.layout import Pedestrian
from envs.nav_env import RecastNavEnv


def _module():
    return load_script("diag_true_people")


def test_the_diagnostic_hands_the_planner_every_pedestrians_true_state_in_the_body_frame():
    mod = _module()
    walker = Pedestrian(((3.0, 2.0), (3.0, -2.0)), speed=1.0)
    far = Pedestrian(((30.0, 0.0), (31.0, 0.0)), speed=1.0)
    env = RecastNavEnv("office")
    obs, info = env.reset(options={"layout": open_floor(goal=(9.0, 0.0), pedestrians=(walker, far))})
    method = mod.TruePeopleMPC()
    with pytest.raises(RuntimeError, match="privileged"):
        method.reset(obs, info, None)
    method.reset(obs, info, env)
    for _ in range(5):
        obs, *_, info = env.step(np.zeros(2, np.float32))
    crowd = env.crowd
    pose = np.array([1.0, 1.0, math.pi / 2])  # at (1, 1) facing +y
    got = method.nav.tracker.state_body(pose)
    assert got.shape == (1, 4)  # the one 30 m away is beyond RANGE
    dx, dy = crowd.pos[0] - pose[:2]
    np.testing.assert_allclose(got[0, :2], [dy, -dx], atol=1e-9)  # body x = world y here
    np.testing.assert_allclose(got[0, 2:], [crowd.vel[0, 1], -crowd.vel[0, 0]], atol=1e-9)
    env.close()


def test_the_model_diagnostic_hands_the_mpc_the_crowd_models_prediction_in_the_body_frame():
    import torch

    mod = _module()
    # A walker whose route turns at (3, 0): constant velocity would carry it on along +x.
    walker = Pedestrian(((0.0, 3.0), (3.0, 3.0), (3.0, 8.0)), speed=1.0, ignores_robot=True)
    env = RecastNavEnv("office")
    obs, info = env.reset(options={"layout": open_floor(goal=(9.0, 0.0), pedestrians=(walker,))})
    method = mod.ModelPeopleMPC()
    method.reset(obs, info, env)
    for _ in range(20):
        obs, *_, info = env.step(np.zeros(2, np.float32))
    st = env.state
    pose = np.array([st.x, st.y, st.yaw])
    people = torch.as_tensor(method.nav.tracker.state_body(pose), dtype=torch.float32)
    mpc = method.nav.planner.mpc
    px, py, wt = mpc._predict_people(people)
    steps = mpc.cfg.horizon * mpc.cfg.substeps
    truth = env.crowd.predict(steps, mpc.cfg.dt, pose[:2], float(pose[2]))[:, 0]  # (T, 2) world
    c, s = math.cos(pose[2]), math.sin(pose[2])
    body = (truth - pose[:2]) @ np.array([[c, s], [-s, c]]).T
    np.testing.assert_allclose(px[:, 0].numpy(), body[:, 0], atol=1e-4)
    np.testing.assert_allclose(py[:, 0].numpy(), body[:, 1], atol=1e-4)
    assert float(py[-1, 0] - people[0, 1]) > 1.0  # the turn is in the prediction
    assert wt.shape == (steps,) and float(wt[-1]) == 0.0  # beyond people_horizon
    assert mpc._predict_people(None) is None
    env.close()


def test_the_partial_foresight_diagnostics_predict_by_their_own_crowd_predictors():
    import torch

    mod = _module()
    ladder = load_script("diag_expert_ladder")
    assert set(mod.METHODS) == {
        "mpc_true_people",
        "mpc_model_people",
        "mpc_model_people_no_turnback",
        "mpc_model_people_route_blind",
    }
    walker = Pedestrian(((0.0, 3.0), (3.0, 3.0), (3.0, 8.0)), speed=1.0, ignores_robot=True)
    for name, predictor in (
        ("mpc_model_people_no_turnback", ladder.predict_no_turnback),
        ("mpc_model_people_route_blind", ladder.predict_route_blind),
    ):
        env = RecastNavEnv("office")
        obs, info = env.reset(options={"layout": open_floor(goal=(9.0, 0.0), pedestrians=(walker,))})
        method = mod.METHODS[name]()
        method.reset(obs, info, env)
        for _ in range(20):
            obs, *_, info = env.step(np.zeros(2, np.float32))
        st = env.state
        pose = np.array([st.x, st.y, st.yaw])
        people = torch.as_tensor(method.nav.tracker.state_body(pose), dtype=torch.float32)
        mpc = method.nav.planner.mpc
        px, _, _ = mpc._predict_people(people)
        steps = mpc.cfg.horizon * mpc.cfg.substeps
        world = predictor(env.crowd, steps, mpc.cfg.dt, pose[:2], float(pose[2]))[:, 0]
        c, s = math.cos(pose[2]), math.sin(pose[2])
        body = (world - pose[:2]) @ np.array([[c, s], [-s, c]]).T
        np.testing.assert_allclose(px[:, 0].numpy(), body[:, 0], atol=1e-4)
        env.close()
