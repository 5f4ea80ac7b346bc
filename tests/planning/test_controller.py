import math

import pytest
import torch
from planning_helpers import CFG, relative

from envs.geometry import Footprints
from envs.robot import RobotLimits, RobotState, step_robot
from recast_policy.planning import Plan, PlanStatus, WaypointController, unicycle_rollout


def go_plan(controls: torch.Tensor, v0: float = 0.0) -> tuple[Plan, torch.Tensor]:
    roll = unicycle_rollout(controls[None], v0, 0.0, CFG)
    plan = Plan(PlanStatus.GO, roll.waypoints(CFG.substeps)[0], controls.clone())
    return plan, roll.xy[0]


def track(plan: Plan, seconds: float, v0: float = 0.0):
    """Follow one plan (no replanning) on the benchmark base; returns poses and commands."""
    ctrl, lim, free = WaypointController(CFG), RobotLimits(), Footprints.empty()
    state = RobotState(0.0, 0.0, 0.0, v0, 0.0)
    poses, cmds = [(0.0, 0.0, 0.0)], []
    for k in range(round(seconds / CFG.control_dt)):
        pose = (state.x, state.y, state.yaw)
        v, w = ctrl.command(plan, relative((0.0, 0.0, 0.0), pose), k * CFG.control_dt, state.v, state.w)
        cmds.append((v, w, state.v, state.w))
        state = step_robot(state, v, w, CFG.control_dt, lim, free)
        poses.append((state.x, state.y, state.yaw))
    return poses, cmds


def assert_within_limits(cmds):
    for v, w, v_prev, w_prev in cmds:
        assert CFG.v_min - 1e-9 <= v <= CFG.v_max + 1e-9 and abs(w) <= CFG.w_max + 1e-9
        assert abs(v - v_prev) <= CFG.a_max * CFG.control_dt + 1e-6
        assert abs(w - w_prev) <= CFG.alpha_max * CFG.control_dt + 1e-6


def distance_to_path(p: tuple[float, float], path: torch.Tensor) -> float:
    pts = torch.cat([torch.zeros(1, 2), path])
    a, b = pts[:-1], pts[1:]
    seg = b - a
    t = (((torch.tensor(p) - a) * seg).sum(-1) / seg.pow(2).sum(-1).clamp_min(1e-12)).clamp(0, 1)
    return float(torch.linalg.norm(a + t[:, None] * seg - torch.tensor(p), dim=-1).min())


def test_tracks_a_straight_path_and_stops_at_its_end():
    plan, path = go_plan(torch.tensor([[1.0, 0.0]] * CFG.horizon))
    poses, cmds = track(plan, 7.0)
    assert_within_limits(cmds)
    assert max(abs(y) for _, y, _ in poses) < 0.02
    end = path[-1]
    x, y, _ = poses[-1]
    assert math.hypot(x - float(end[0]), y - float(end[1])) < 0.15
    assert cmds[-1][0] == 0.0 and max(c[0] for c in cmds) > 0.9  # cruised, then slowed to a stop
    assert all(abs(p[0] - float(end[0])) < 0.15 or p[0] < float(end[0]) for p in poses)  # no overshoot


def test_tracks_a_curved_path_within_limits():
    controls = torch.tensor([[0.8, 0.35]] * 5 + [[0.8, -0.3]] * 5)
    plan, path = go_plan(controls)
    poses, cmds = track(plan, 6.5)
    assert_within_limits(cmds)
    err = max(distance_to_path((x, y), path) for x, y, _ in poses)
    assert err < 0.1
    x, y, _ = poses[-1]
    assert math.hypot(x - float(path[-1, 0]), y - float(path[-1, 1])) < 0.2


def test_turn_in_place_then_go():
    # the MPC may turn on the spot first: speed 0 for one step, then go
    controls = torch.tensor([[0.0, 1.0]] + [[0.6, 0.0]] * 9)
    plan, path = go_plan(controls)
    poses, cmds = track(plan, 6.0)
    assert_within_limits(cmds)
    err = max(distance_to_path((x, y), path) for x, y, _ in poses[10:])
    assert err < 0.15


def test_stop_and_rotate_commands():
    ctrl = WaypointController(CFG)
    z = torch.zeros(10, 2)
    stop = Plan(PlanStatus.STOP_VETOED, z, z)
    assert ctrl.command(stop, torch.zeros(3), 0.0, 1.0, 0.5) == pytest.approx(
        (1.0 - CFG.a_max * CFG.control_dt, 0.5 - CFG.alpha_max * CFG.control_dt)
    )
    rot = Plan(PlanStatus.ROTATE, z, z, rotate=-1)
    assert ctrl.command(rot, torch.zeros(3), 0.0, 0.0, -0.8) == pytest.approx((0.0, -CFG.rotate_speed))


def test_controller_bad_inputs():
    ctrl = WaypointController(CFG)
    plan, _ = go_plan(torch.tensor([[1.0, 0.0]] * CFG.horizon))
    with pytest.raises(ValueError, match="pose_plan_cur"):
        ctrl.command(plan, torch.zeros(2), 0.0)
    with pytest.raises(ValueError, match="NaN"):
        ctrl.command(plan, torch.tensor([float("nan"), 0.0, 0.0]), 0.0)
    with pytest.raises(ValueError, match="elapsed"):
        ctrl.command(plan, torch.zeros(3), -1.0)


def _traj_plan(controls: torch.Tensor, cfg, v0: float = 0.0) -> tuple[Plan, torch.Tensor]:
    """A GO plan carrying the dense rollout (as `MPPIPlanner.solve` returns it)."""
    from recast_policy.planning.mpc import MPCSolution

    roll = unicycle_rollout(controls[None], v0, 0.0, cfg)
    sol = MPCSolution(
        controls=controls.clone(),
        waypoints=roll.waypoints(cfg.substeps)[0],
        path=roll.xy[0],
        cost=0.0,
        feasible=True,
        n_feasible=1,
        n_samples=1,
        progress=0.0,
        heading=roll.theta[0],
        velocity=torch.stack([roll.v[0], roll.w[0]], -1),
    )
    return Plan(PlanStatus.GO, sol.waypoints.clone(), controls.clone(), solution=sol), roll.xy[0]


def _follow(plan: Plan, cfg, seconds: float, scale: float = 1.0):
    ctrl, lim, free = WaypointController(cfg), RobotLimits(), Footprints.empty()
    state = RobotState(0.0, 0.0, 0.0, 0.0, 0.0)
    poses, cmds = [(0.0, 0.0, 0.0)], []
    for k in range(round(seconds / cfg.control_dt)):
        pose = (state.x, state.y, state.yaw)
        rel = relative((0.0, 0.0, 0.0), pose)
        # with the runtime's speed scaling (people ahead, an old pivot)
        v, w = ctrl.command(plan, rel, k * cfg.control_dt, state.v, state.w, speed_scale=scale)
        cmds.append((v, w, state.v, state.w))
        state = step_robot(state, v, w, cfg.control_dt, lim, free)
        poses.append((state.x, state.y, state.yaw))
    return poses, cmds


def test_the_trajectory_tracker_drives_the_planned_path_where_pursuit_cuts_its_corner():
    """An S-bend: the trajectory tracker replays the rollout (the base integrates the same
    rate-limited dynamics), so the robot's path is the planned one to float rounding; pure
    pursuit leaves it by centimetres. Slowed to half speed, it still keeps to the path."""
    import dataclasses

    controls = torch.tensor([[0.9, 0.8]] * 3 + [[0.9, -0.8]] * 4 + [[0.6, 0.0]] * 3)
    traj = dataclasses.replace(CFG, tracker="trajectory")  # the default
    plan, path = _traj_plan(controls, traj)
    poses, cmds = _follow(plan, traj, 4.5)
    assert_within_limits(cmds)
    on_path = [(float(x), float(y)) for x, y in path[:44]]
    assert max(math.dist(p[:2], q) for p, q in zip(poses[1:45], on_path, strict=True)) < 1e-3
    pure = dataclasses.replace(CFG, tracker="pursuit")
    pursuit = max(distance_to_path((x, y), path) for x, y, _ in _follow(plan, pure, 4.5)[0])
    assert pursuit > 0.03
    slow, cmds = _follow(plan, traj, 9.0, scale=0.5)
    assert max(distance_to_path((x, y), path) for x, y, _ in slow) < 0.1
    with pytest.raises(ValueError, match="tracker"):
        dataclasses.replace(CFG, tracker="carrot")
    with pytest.raises(ValueError, match="speed_scale"):
        WaypointController(traj).command(plan, torch.zeros(3), 0.0, speed_scale=1.5)
