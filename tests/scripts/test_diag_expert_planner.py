import dataclasses
import math

import numpy as np
import pytest
from floors import open_floor
from script_module import load_script

from envs.methods.expert import ExpertParams, choose_rollout, lattice_commands, lattice_rollouts
from envs.nav_env import RecastNavEnv
from envs.robot import FOOTPRINT_OFFSETS, RobotLimits
from recast_policy.planning.route import RouteGuide


def _module():
    return load_script("diag_expert_planner")


def test_the_lattice_and_rollouts_are_the_experts_two_segment_commands():
    cmds = lattice_commands((0.0, 1.0), 3, 1.0)
    assert all(len(a) == 4 * 2 * 3 for a in cmds)
    v_cmd, w_cmd, v2, w2 = cmds
    k = len(v_cmd) // 4  # the four follow-ups: keep, straighten, stop, counter-turn
    np.testing.assert_array_equal(v2[:k], v_cmd[:k])
    np.testing.assert_array_equal(w2[k : 2 * k], 0.0)
    np.testing.assert_array_equal(v2[2 * k : 3 * k], 0.0)
    np.testing.assert_array_equal(w2[3 * k :], -w_cmd[3 * k :])
    p, lim = ExpertParams(), RobotLimits()
    straight = tuple(np.array([a]) for a in (1.0, 0.0, 1.0, 0.0))
    x, y, yaw, v = lattice_rollouts((1.0, 2.0, 0.0), 1.0, 0.0, straight, p, lim)
    assert x.shape == (1, round(p.horizon / p.dt))
    np.testing.assert_allclose(x[0, -1], 1.0 + p.horizon, atol=1e-9)  # already at 1 m/s
    np.testing.assert_allclose(y, 2.0)
    np.testing.assert_allclose(yaw, 0.0)
    # From standstill the speed ramps at a_max.
    _, _, _, v = lattice_rollouts((0.0, 0.0, 0.0), 0.0, 0.0, straight, p, lim)
    np.testing.assert_allclose(v[0, 0], lim.a_max * p.dt)


def test_the_field_lookup_reads_the_crop_and_its_border_beyond():
    mod = _module()
    field = np.arange(12, dtype=float).reshape(3, 4)
    guide = RouteGuide(field, (10.0, 20.0), 0.5, 0.0, np.zeros((2, 2)), np.zeros(2))
    pts = np.array([[10.1, 20.1], [11.4, 21.9], [0.0, 0.0], [99.0, 99.0]])
    np.testing.assert_array_equal(mod.field_at(guide, pts), [0.0, 11.0, 0.0, 11.0])


def test_the_expert_planner_on_recasts_perception_drives_to_a_goal_on_open_ground():
    mod = _module()
    env = RecastNavEnv("office")
    obs, info = env.reset(options={"layout": open_floor(goal=(6.0, 0.0))})
    method = mod.ExpertPlannerOnRecast()
    method.reset(obs, info)
    done, steps = False, 0
    while not done and steps < 200:
        obs, _, term, trunc, info = env.step(method.act(obs, info))
        done, steps = term or trunc, steps + 1
    assert method.guide is not None  # the route memory's route drove it
    assert info["success"] and not env.monitor.collisions
    assert steps < 150  # 4.5 m in well under 15 s
    env.close()
    assert math.isfinite(method.v) and math.isfinite(method.w)


def test_the_privileged_variants_refuse_to_run_without_the_environment():
    mod = _module()
    assert set(mod.METHODS) == {
        "mpc_expert_planner",
        "mpc_expert_planner_camera_people",
        "mpc_expert_planner_true_map_camera_people",
        "mpc_expert_planner_go",
        "mpc_expert_planner_rules",
    }
    env = RecastNavEnv("office")
    obs, info = env.reset(options={"layout": open_floor(goal=(6.0, 0.0))})
    for name in ("mpc_expert_planner_camera_people", "mpc_expert_planner_true_map_camera_people"):
        method = mod.METHODS[name]()
        assert method.privileged
        with pytest.raises(RuntimeError, match="privileged"):
            method.reset(obs, info, None)
        method.reset(obs, info, env)  # installs the camera's true people (and the true map)
        assert method.nav.tracker.state_body(np.zeros(3)).shape == (0, 4)  # nobody about
    env.close()


def test_the_choice_keeps_everything_first_then_the_people_margins_then_least_intrusion():
    cost = np.array([3.0, 1.0, 2.0])
    yes, no = np.ones(3, bool), np.zeros(3, bool)
    zero = np.zeros(3)
    assert choose_rollout(cost, yes, yes, yes, zero, zero) == 1
    soft = np.array([True, False, True])
    assert choose_rollout(cost, yes, yes, soft, zero, zero) == 2
    # the yield rule leaves nothing inside the margins: the margins win, the breach kept short
    assert choose_rollout(cost, yes, yes, no, zero, np.array([0.1, 0.5, 0.5])) == 0
    # nothing keeps the margins: least intrusion first
    assert choose_rollout(cost, yes, no, yes, np.array([0.2, 0.1, 0.3]), zero) == 1
    assert choose_rollout(cost, no, yes, yes, zero, zero) is None


@pytest.mark.parametrize("name", ["mpc_expert_planner_go", "mpc_expert_planner_rules"])
def test_the_variants_that_keep_recasts_rules_drive_to_a_goal_and_hand_the_first_wait_to_the_navigator(name):
    mod = _module()
    env = RecastNavEnv("office")
    obs, info = env.reset(options={"layout": open_floor(goal=(6.0, 0.0))})
    method = mod.METHODS[name]()
    method.reset(obs, info)
    first = method.act(obs, info)  # no answer yet: the navigator's own wait, not the expert's
    assert method.guide is None and float(first[0]) == 0.0
    steps = 1
    obs, _, term, trunc, info = env.step(first)
    while not (term or trunc) and steps < 200:
        obs, _, term, trunc, info = env.step(method.act(obs, info))
        steps += 1
    assert method.guide is not None
    assert info["success"] and not env.monitor.collisions
    env.close()


def test_the_rules_variant_refuses_rollouts_over_cells_the_mpc_grid_blocks():
    mod = _module()
    env = RecastNavEnv("office")
    obs, info = env.reset(options={"layout": open_floor(goal=(6.0, 0.0))})
    method = mod.METHODS["mpc_expert_planner_rules"]()
    method.reset(obs, info)
    for _ in range(40):  # until the first answer's grid exists
        obs, _, _, _, info = env.step(method.act(obs, info))
    grid = method.nav.record.grid
    assert grid is not None
    blocked = grid.blocked.clone()
    bev = grid.bev
    i = int((1.0 - bev.x_min) / bev.resolution)  # a wall 1 m ahead of the decision's pose
    blocked[0, i : i + 4, :] = True
    pose = np.asarray(method.nav.plan_pose, float)
    method._grid = (dataclasses.replace(grid, blocked=blocked, margin=None), pose)
    heading = np.array([math.cos(pose[2]), math.sin(pose[2])])
    here = pose[:2] + np.asarray(FOOTPRINT_OFFSETS)[:, None] * heading
    ahead = here[None, None] + 1.1 * heading  # the centre disc on the wall
    still = here[None, None]
    ok = method._static_extra(np.concatenate([ahead, still], 0), here)
    assert not ok[0] and ok[1]  # through the wall: refused; standing: kept
    env.close()
