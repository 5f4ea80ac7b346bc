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
