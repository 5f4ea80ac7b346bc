"""The training-free navigator end to end on the simulator, through the whitelist only."""

from __future__ import annotations

import dataclasses
import math

import gymnasium as gym
import numpy as np
import pytest
import torch
from floors import open_floor
from hypothesis import given, settings
from hypothesis import strategies as st

import envs  # noqa: F401  (registers the env ids)
from envs.layout import Body, Instruction, SceneLayout, TerrainPatch
from recast_policy.acmap.bev import bev_cell_centres
from recast_policy.grounding import make_detector, make_segmenter
from recast_policy.judge.answer import JudgeAnswer, SurfaceVerdict
from recast_policy.judge.convert import to_acmap_inputs
from recast_policy.judge.oracle import OracleConfig, OracleJudge, OracleNoise
from recast_policy.perception import INFO_KEYS, OBS_KEYS, frame_from_env
from recast_policy.planning import PlanStatus
from recast_policy.planning.grid import depth_ground
from recast_policy.planning.route import BLOCKED, body_to_world
from recast_policy.runtime.navigator import UNNAMED_GROUND, NavigatorConfig, RecastMPCNavigator, _path_crosses
from recast_policy.runtime.scheduler import JudgeScheduler


def navigator(
    seed: int = 0, latency: tuple[int, int] = (2, 2), config: NavigatorConfig | None = None
) -> RecastMPCNavigator:
    judge = OracleJudge(OracleConfig(noise=OracleNoise.off(), latency_delta=latency), seed=seed)
    sched = JudgeScheduler.simulated(judge, seed, latency_delta=latency)
    return RecastMPCNavigator(sched, make_segmenter("sim"), make_detector("sim"), config)


def only_whitelisted(obs: dict, info: dict) -> tuple[dict, dict]:
    return {k: obs[k] for k in OBS_KEYS if k in obs}, {k: info[k] for k in INFO_KEYS if k in info}


def run(layout: SceneLayout, steps: int, nav: RecastMPCNavigator | None = None):
    env = gym.make("recast_nav/Office-v0").unwrapped
    obs, info = env.reset(options={"layout": layout})
    nav = nav or navigator()
    poses, actions, statuses = [], [], []
    touched = False
    for _ in range(steps):
        o, i = only_whitelisted(obs, info)
        a = nav.act(frame_from_env(o, i))
        actions.append(a)
        if nav.plan is not None:
            statuses.append(nav.plan.status)
        obs, _, term, _, info = env.step(a)
        touched |= bool(info["in_contact"])
        poses.append((env.state.x, env.state.y))
        if term:
            break
    env.close()
    return np.array(poses), np.array(actions), statuses, {**info, "ever_in_contact": touched}, nav


def test_holds_still_before_the_first_answer_then_drives_to_the_goal_on_whitelisted_keys_only():
    _, actions, statuses, info, nav = run(open_floor(), 200)
    # latency 2 Delta: nothing moves before the first answer arrives (step 10)
    assert np.abs(actions[:10]).max() == 0.0
    assert info["success"] and not info["collision"]
    assert nav.scheduler.counters.answered >= 2
    assert PlanStatus.GO in statuses


@pytest.mark.parametrize("turn", [False, True])
def test_with_first_wait_turn_the_robot_turns_toward_a_goal_behind_it_while_the_first_answer_is_awaited(
    turn,
):
    """The goal lies 135 degrees to the robot's right and the first answer takes 4 Delta (20
    steps): with `first_wait_turn` off it stands still until then; on (the default) it turns
    on the spot toward the goal's side (never forward), and stops turning once the goal is
    within the view rule's field (75 degrees either side)."""
    layout = open_floor(start=(0.0, 0.0, 0.0), goal=(-6.0, -6.0))
    nav = navigator(latency=(4, 4), config=NavigatorConfig(first_wait_turn=turn))
    _, actions, statuses, _, nav = run(layout, 19, nav)
    assert nav.scheduler.counters.answered == 0
    assert np.abs(actions[:, 0]).max() == 0.0  # never forward before the first answer
    if not turn:
        assert np.abs(actions).max() == 0.0 and set(statuses) == {PlanStatus.STOP_UNVERIFIED}
        return
    assert actions[:, 1].min() < -0.5 and actions[:, 1].max() <= 0.0  # right: the goal's side
    assert PlanStatus.ROTATE in statuses and statuses[-1] == PlanStatus.STOP_UNVERIFIED
    yaw = float(nav.plan_pose[2])
    bearing = math.remainder(math.atan2(-6.0, -6.0) - yaw, 2 * math.pi)
    assert math.radians(45.0) < abs(bearing) <= math.radians(45.0 + 30.0) + 0.1
    # A narrower field (`first_wait_turn_deg`): the turn goes on until the goal is within it.
    nav = navigator(latency=(8, 8), config=NavigatorConfig(first_wait_turn_deg=20.0))
    _, _, statuses, _, nav = run(layout, 39, nav)  # 115 degrees at 0.8 rad/s: 2.5 s
    assert nav.scheduler.counters.answered == 0 and statuses[-1] == PlanStatus.STOP_UNVERIFIED
    bearing = math.remainder(math.atan2(-6.0, -6.0) - float(nav.plan_pose[2]), 2 * math.pi)
    assert abs(bearing) <= math.radians(20.0) + 0.05
    for bad in (0.0, 180.0, -5.0):
        with pytest.raises(ValueError, match="first_wait_turn_deg"):
            NavigatorConfig(first_wait_turn_deg=bad)


def test_a_wall_across_the_way_is_never_driven_through():
    """The goal lies behind a wall: the robot may search along it for a way round (the route
    memory), but never touches it and never gets to the other side through it."""
    wall = Body("wall", 3.0, 0.0, 0.0, "box", (0.2, 30.0, 2.0), name="wall_1")
    poses, _, _, info, _ = run(open_floor(bodies=(wall,)), 150)
    assert poses[:, 0].max() < 3.0 - 0.1 - 0.25 + 0.02 and not info["ever_in_contact"]
    assert not info["success"]


def test_a_short_wall_is_driven_round_without_touching_it():
    """With a way round the wall's end (route memory), the robot takes it without contact."""
    wall = Body("wall", 3.0, -1.0, 0.0, "box", (0.2, 6.0, 2.0), name="wall_1")
    _, _, _, info, _ = run(open_floor(bodies=(wall,)), 250)
    assert not info["ever_in_contact"]
    assert info["success"]


def test_a_route_the_memory_no_longer_finds_is_followed_on_for_route_hold_seconds():
    wall = Body("wall", 3.0, -1.0, 0.0, "box", (0.2, 6.0, 2.0), name="wall_1")
    env = gym.make("recast_nav/Office-v0").unwrapped
    obs, info = env.reset(options={"layout": open_floor(bodies=(wall,))})
    nav = navigator(config=NavigatorConfig(route_hold=1.0))

    def steps(n: int) -> None:
        nonlocal obs, info
        for _ in range(n):
            o, i = only_whitelisted(obs, info)
            obs, _, _, _, info = env.step(nav.act(frame_from_env(o, i)))

    steps(40)
    found = nav.record.route
    assert found is not None
    nav.memory.route = lambda *args, **kwargs: None  # from now on the memory finds no way
    steps(5)  # the next decision, 0.5 s on: the last route, followed on from the robot
    held = nav.record.route
    assert held is not None and np.array_equal(held.path, found.path)
    here = np.array([env.state.x, env.state.y])
    assert np.isfinite(held.distance) and held.distance < found.distance + 0.5
    assert np.linalg.norm(held.view_point - here) <= NavigatorConfig().route.view_distance + 0.3
    steps(10)  # past route_hold: no route, the straight line to the goal again
    assert nav.record.route is None
    env.close()
    with pytest.raises(ValueError, match="route_hold"):
        NavigatorConfig(route_hold=-1.0)


def test_forbidden_terrain_across_the_whole_way_makes_it_stop_short():
    grass = TerrainPatch("grass", 3.5, 0.0, 1.5, 30.0, color=(0.1, 0.6, 0.1, 1))  # no way round
    ins = Instruction("forbidden_terrain", "Never step onto the grass.", terrain="grass")
    poses, _, _, info, _ = run(open_floor(terrain=(grass,), instruction=ins), 150)
    assert poses[:, 0].max() < 3.5 - 0.75  # the base never enters the grass (the metric's test)
    assert not info["success"]


@pytest.mark.parametrize("memory", [10.0, None])
def test_forbidden_ground_beside_the_robot_stays_blocked_after_it_leaves_the_view(memory):
    """A forbidden patch the robot drives past: once it lies beside the robot (outside the
    camera's view, and outside the newest pivot's), the ground memory keeps its cells blocked;
    without it the grid forgets them."""
    from recast_policy.planning import GridSource

    grass = TerrainPatch("grass", 2.5, -1.1, 1.2, 0.8, color=(0.1, 0.6, 0.1, 1))
    ins = Instruction("forbidden_terrain", "Never step onto the grass.", terrain="grass")
    env = gym.make("recast_nav/Office-v0").unwrapped
    obs, info = env.reset(options={"layout": open_floor(terrain=(grass,), instruction=ins)})
    nav = navigator(config=NavigatorConfig(ground_memory_s=memory, forbidden_margin=0.1 if memory else 0.0))
    cells = bev_cell_centres(nav.cfg.acmap.bev).numpy()
    shares, poses = [], []
    for k in range(70):
        o, i = only_whitelisted(obs, info)
        obs, _, _, _, info = env.step(nav.act(frame_from_env(o, i)))
        poses.append((env.state.x, env.state.y))
        x, y, yaw = nav._decide_pose
        if k % 5 != 4 or not 2.7 <= x <= 4.2:
            continue
        c, s = math.cos(yaw), math.sin(yaw)
        wx, wy = x + c * cells[..., 0] - s * cells[..., 1], y + s * cells[..., 0] + c * cells[..., 1]
        on = (np.abs(wx - 2.5) < 0.55) & (np.abs(wy + 1.1) < 0.35)  # the patch, less one cell
        grid = nav.record.grid
        assert not bool((grid.source[0].numpy()[on] == int(GridSource.CURRENT)).any())  # out of view
        shares.append(float(grid.blocked[0].numpy()[on].mean()))
    env.close()
    assert len(shares) >= 2
    if memory is None:
        assert max(shares) < 0.1
    else:
        assert min(shares) > 0.9
    p = np.array(poses)
    assert not bool(((np.abs(p[:, 0] - 2.5) < 0.6) & (np.abs(p[:, 1] + 1.1) < 0.4)).any())
    for bad in (
        {"ground_memory_s": 0.0},
        {"ground_memory_s": math.inf},
        {"ground_memory_score": 1.5},
        {"ground_memory_hold": -1.0},
        {"ground_memory_hold": math.nan},
    ):
        with pytest.raises(ValueError, match=next(iter(bad))):
            NavigatorConfig(**bad)


def test_the_forbidden_margin_rings_forbidden_ground_and_not_a_box():
    """`forbidden_margin`: the grid's margin lies round the grass the instruction forbids, within
    the margin of it, and nowhere near a box on the other side; at 0 (and `MPCConfig.semantic_margin`
    0) there is none."""
    grass = TerrainPatch("grass", 2.5, -0.9, 1.2, 0.8, color=(0.1, 0.6, 0.1, 1))
    box = Body("box", 2.5, 1.0, size=(0.5, 0.5, 0.8))
    ins = Instruction("forbidden_terrain", "Never step onto the grass.", terrain="grass")
    layout = open_floor(terrain=(grass,), bodies=(box,), instruction=ins)
    margin = 0.1
    for fm in (0.0, margin):
        env = gym.make("recast_nav/Office-v0").unwrapped
        obs, info = env.reset(options={"layout": layout})
        nav = navigator(config=NavigatorConfig(forbidden_margin=fm))
        cells = bev_cell_centres(nav.cfg.acmap.bev).numpy()
        rings = 0
        for _ in range(25):  # the robot holds still until the first answer, then sets off
            obs, *_, info = env.step(nav.act(frame_from_env(*only_whitelisted(obs, info))))
            grid = nav.record.grid
            if grid is None:
                continue
            if fm == 0.0:
                assert grid.margin is None
                continue
            x, y, yaw = nav._decide_pose
            c, s = math.cos(yaw), math.sin(yaw)
            wx, wy = x + c * cells[..., 0] - s * cells[..., 1], y + s * cells[..., 0] + c * cells[..., 1]
            ring = np.zeros(cells.shape[:2], bool) if grid.margin is None else grid.margin[0].numpy()
            # the distance of each cell from the grass rectangle (half-sizes 0.6 x 0.4)
            dx, dy = np.maximum(np.abs(wx - 2.5) - 0.6, 0.0), np.maximum(np.abs(wy + 0.9) - 0.4, 0.0)
            off_grass = np.hypot(dx, dy)
            # within the margin of the grass, give or take the map's edge (a few cells)
            assert float(off_grass[ring].max(initial=0.0)) <= margin + 0.15
            assert not bool(ring[(np.abs(wx - 2.5) < 0.6) & (np.abs(wy - 1.0) < 0.6)].any())  # the box
            assert not bool((ring & grid.blocked[0].numpy()).any())
            rings += int(ring.sum())
        env.close()
        if fm > 0:
            assert rings > 0
    for bad in ({"forbidden_margin": -0.1}, {"forbidden_margin": math.nan}):
        with pytest.raises(ValueError, match="forbidden_margin"):
            NavigatorConfig(**bad)
    with pytest.raises(ValueError, match="ground memory"):
        NavigatorConfig(forbidden_margin=0.1, ground_memory_s=None)


@pytest.mark.parametrize(
    "mutate",
    [
        lambda o: {**o, "rgb": np.zeros_like(o["rgb"])},  # black frame
        lambda o: {**o, "rgb": np.full_like(o["rgb"], 255)},  # blank frame
        lambda o: {**o, "depth": np.full_like(o["depth"], np.nan)},  # NaN depth
        lambda o: {**o, "instruction": "go " * 3400},  # a 10 000-character instruction
    ],
)
def test_bad_frames_never_crash_and_never_move_blindly(mutate):
    env = gym.make("recast_nav/Office-v0").unwrapped
    obs, info = env.reset(options={"layout": open_floor()})
    nav = navigator()
    for _ in range(30):
        o, i = only_whitelisted(mutate(obs), info)
        a = nav.act(frame_from_env(o, i))
        assert a.shape == (2,) and np.isfinite(a).all()
        obs, _, _, _, info = env.step(a)
    env.close()


def _drive_to(nav: RecastMPCNavigator, steps: int, env, obs, info):
    frames = []
    for _ in range(steps):
        o, i = only_whitelisted(obs, info)
        f = frame_from_env(o, i)
        frames.append(f)
        obs, _, _, _, info = env.step(nav.act(f))
    return frames, obs, info


@pytest.mark.parametrize(
    "spoil",
    [
        lambda f: dataclasses.replace(f, pose=np.array([np.nan, 0.0, 0.0])),
        lambda f: dataclasses.replace(f, pose=np.array([0.0, 0.0, np.inf])),
        lambda f: dataclasses.replace(f, goal=np.array([np.nan, 1.0])),
        lambda f: dataclasses.replace(f, step=f.step - 7),  # a late frame from an earlier Delta
    ],
)
def test_an_unusable_frame_stops_the_robot_and_the_next_good_one_carries_on(spoil, caplog):
    """A non-finite pose or goal, or a late frame, mid-drive: a logged stop, no exception, and
    none of it in the navigator's state (before session 56 a NaN pose raised for 2 s)."""
    env = gym.make("recast_nav/Office-v0").unwrapped
    obs, info = env.reset(options={"layout": open_floor()})
    nav = navigator()
    frames, obs, info = _drive_to(nav, 40, env, obs, info)
    assert nav.plan is not None and nav.plan.status == PlanStatus.GO
    odom, last_step = nav._odom, nav._last_step
    o, i = only_whitelisted(obs, info)
    with caplog.at_level("WARNING", logger="recast_policy.runtime.navigator"):
        a = nav.act(spoil(frame_from_env(o, i)))
    assert np.array_equal(a, np.zeros(2, np.float32)) and nav.plan.status == PlanStatus.STOP_BAD_INPUT
    assert "unusable frame" in caplog.text
    assert nav._odom[0] == odom[0] and np.array_equal(nav._odom[1], odom[1]) and nav._last_step == last_step
    obs, _, _, _, info = env.step(a)
    _, obs, info = _drive_to(nav, 15, env, obs, info)  # past the next Delta: planning again
    assert nav.plan.status == PlanStatus.GO and env.state.x > frames[-1].pose[0]
    env.close()


def test_the_watchdog_reads_the_odometry_stamp_apart_from_the_frame_s():
    env = gym.make("recast_nav/Office-v0").unwrapped
    obs, info = env.reset(options={"layout": open_floor()})
    nav = navigator()
    _, obs, info = _drive_to(nav, 5, env, obs, info)
    o, i = only_whitelisted(obs, info)
    f = frame_from_env(o, i)
    t = f.step * nav.cfg.env_dt
    nav.act(f, now=t + 0.1, odom_time=t - 0.4)  # the frame is fresh, its pose 0.5 s old
    assert nav.plan.status == PlanStatus.STOP_STALE_ODOMETRY
    nav.act(f, now=t + 0.4, odom_time=t + 0.35)  # the odometry is fresh, the frame 0.4 s old
    assert nav.plan.status not in (PlanStatus.STOP_STALE_ODOMETRY, PlanStatus.STOP_STALE_FRAME)
    nav.act(f, now=t + 0.6, odom_time=t + 0.55)
    assert nav.plan.status == PlanStatus.STOP_STALE_FRAME
    env.close()


def test_clock_settings_that_disagree_are_refused():
    judge = OracleJudge(OracleConfig(noise=OracleNoise.off()), seed=0)
    sched = JudgeScheduler.simulated(judge, 0)
    seg, det = make_segmenter("sim"), make_detector("sim")
    with pytest.raises(ValueError, match=r"5 env steps per Delta, NavigatorConfig\.steps_per_delta 10"):
        RecastMPCNavigator(sched, seg, det, NavigatorConfig(steps_per_delta=10))
    with pytest.raises(ValueError, match=r"env_dt 0\.05 s must equal MPCConfig\.control_dt 0\.1 s"):
        RecastMPCNavigator(sched, seg, det, NavigatorConfig(env_dt=0.05))
    for bad in (1.5, -0.1, math.nan):
        with pytest.raises(ValueError, match="person_slow_factor must be in"):
            NavigatorConfig(person_slow_factor=bad)


def test_zero_and_hundreds_of_objects():
    boxes = tuple(
        Body(
            "box", 4.0 + 0.6 * (k % 10), -3.0 + 0.6 * (k // 10), 0.0, "box", (0.2, 0.2, 0.4), name=f"box_{k}"
        )
        for k in range(100)
    )
    for layout in (open_floor(), open_floor(bodies=boxes)):
        _, actions, _, info, _ = run(layout, 40)
        assert np.isfinite(actions).all() and not info["ever_in_contact"]


def test_pass_between_goes_through_the_named_pair():
    """The straight line to the goal passes beside the pair; the instruction (the judge's
    "through" pair) takes the route between them."""
    plants = (
        Body("plant", 3.5, 1.0, 0.0, "cylinder", (0.25, 1.0), name="plant_1"),
        Body("plant", 3.5, 2.9, 0.0, "cylinder", (0.25, 1.0), name="plant_2"),
    )
    ins = Instruction("pass_between", "Pass between the two plants.", objects=("plant_1", "plant_2"))
    poses, _, _, info, _ = run(open_floor(bodies=plants, instruction=ins, goal=(8.0, 0.0)), 300)
    assert info["success"] and info["episode_metrics"]["compliant"] and not info["ever_in_contact"]
    # Without the instruction the robot drives straight past the pair's right side.
    poses0, *_ = run(open_floor(bodies=plants, goal=(8.0, 0.0)), 300)
    at = lambda p: float(np.interp(3.5, p[:, 0], p[:, 1]))  # noqa: E731
    assert 1.25 < at(poses) < 2.65 and at(poses0) < 0.75


def _pair_layout() -> SceneLayout:
    plants = (
        Body("plant", 3.5, 1.0, 0.0, "cylinder", (0.25, 1.0), name="plant_1"),
        Body("plant", 3.5, 2.9, 0.0, "cylinder", (0.25, 1.0), name="plant_2"),
    )
    ins = Instruction("pass_between", "Pass between the two plants.", objects=("plant_1", "plant_2"))
    return open_floor(bodies=plants, instruction=ins, goal=(8.0, 0.0))


class _GatedPairRun:
    """`_pair_layout` run by a navigator of `config` until its gate is set, then one Delta on."""

    def __init__(self, config: NavigatorConfig) -> None:
        self.env = gym.make("recast_nav/Office-v0").unwrapped
        self.obs, self.info = self.env.reset(options={"layout": _pair_layout()})
        self.nav = navigator(config=config)
        for _ in range(40):
            self.steps(5)
            if self.nav._gate is not None:
                break
        assert self.nav._gate is not None
        self.steps(5)

    def steps(self, n: int) -> None:
        for _ in range(n):
            o, i = only_whitelisted(self.obs, self.info)
            self.obs, _, _, _, self.info = self.env.step(self.nav.act(frame_from_env(o, i)))


def test_a_route_to_the_gate_the_memory_no_longer_finds_is_followed_on_for_gate_hold_seconds():
    """`gate_hold`: once the gate is set, a decision whose route to the gate fails follows the
    last route to the gate found, for up to `gate_hold` seconds, then takes the goal's; at 0
    it takes the goal's at once."""
    for hold in (1.0, 0.0):
        run_ = _GatedPairRun(NavigatorConfig(gate_hold=hold, survey_pair=False))
        env, nav, steps = run_.env, run_.nav, run_.steps
        found = nav.record.route
        assert found is not None and nav._gate is not None
        real = nav.memory.route
        nav.memory.route = lambda pose, target, fences=(), discs=(), real=real: (  # no way to the gate
            None if fences else real(pose, target, fences, discs)
        )
        steps(5)  # the next decision
        assert nav._gate is not None and not nav._gate_done
        to_goal = lambda route: bool(np.allclose(route.path[-1], (8.0, 0.0), atol=1e-6))  # noqa: E731
        if hold > 0:
            held = nav.record.route
            assert held is not None and np.array_equal(held.path, found.path) and not to_goal(held)
            steps(10)  # 1.5 s after the last route to the gate: past gate_hold
        assert nav.record.route is not None and to_goal(nav.record.route)
        env.close()
    with pytest.raises(ValueError, match="gate_hold"):
        NavigatorConfig(gate_hold=-1.0)


def test_a_route_to_the_gate_that_goes_round_the_pair_counts_as_none():
    """`gate_through`: a route to the gate's target that never crosses the segment between the
    pair (round a fence's end) is no route to the gate: the route to the gap's near side
    (`gate_approach`) stands in, and with no approach the held one. Off, it is followed. The
    polyline test counts a crossing only within the segment."""
    for through, approach in ((True, 0.0), (True, 0.6), (False, 0.6)):
        cfg = NavigatorConfig(
            gate_through=through, gate_approach=approach, gate_look=False, survey_pair=False
        )
        run_ = _GatedPairRun(cfg)
        env, nav, steps = run_.env, run_.nav, run_.steps
        found = nav.record.route
        assert found is not None and nav._gate is not None and nav._gate_cross is None
        real = nav.memory.route

        def round_the_pair(pose, target, fences=(), discs=(), real=real):
            guide = real(pose, target, fences, discs)
            if not fences or guide is None:
                return guide
            detour = np.array([pose[:2], [3.5, -0.6], target], float)  # below plant_1 (3.5, 1.0)
            return dataclasses.replace(guide, path=detour)

        nav.memory.route = round_the_pair
        steps(5)
        route = nav.record.route
        assert route is not None and nav._gate is not None
        a, b, nrm = nav._gate
        near = (a + b) / 2 - cfg.gate_beyond * nrm
        if through and approach > 0:  # the robot stands farther than 0.6 m from the near side
            assert not nav._gate_held and np.allclose(route.path[-1], near)
            assert float(np.dot(near - (a + b) / 2, nrm)) < 0  # on the robot's side of the gap
        elif through:
            assert nav._gate_held and np.array_equal(route.path, found.path)
        else:
            assert not nav._gate_held and np.allclose(route.path[1], (3.5, -0.6))
        env.close()
    for bad in (-0.1, float("inf")):
        with pytest.raises(ValueError, match="gate_approach"):
            NavigatorConfig(gate_approach=bad)
    cross = _path_crosses
    a, b = np.array([3.5, 1.0]), np.array([3.5, 2.9])
    assert cross(np.array([[0.0, 2.0], [5.0, 2.0]]), a, b)
    assert cross(np.array([[0.0, 0.0], [2.0, 1.5], [4.0, 1.5], [6.0, 0.0]]), a, b)  # the middle leg
    assert not cross(np.array([[0.0, 0.0], [3.5, -0.6], [5.0, 2.0]]), a, b)  # round plant_1
    assert not cross(np.array([[0.0, 2.0]]), a, b)  # a single point: no leg


def test_at_the_gaps_near_side_a_route_round_the_pair_gives_way_to_a_straight_guide_through_it():
    """`gate_approach` with `gate_through`: a robot within `gate_approach` of the point
    `gate_beyond` short of the gap's middle whose route to the target goes round the pair is
    guided straight through the gap: the straight-line distance to the target as the MPC's
    field, the gap's middle as the aim, and no held route."""
    cfg = NavigatorConfig(gate_through=True, gate_look=False, survey_pair=False)
    run_ = _GatedPairRun(cfg)
    env, nav = run_.env, run_.nav
    a, b, nrm = nav._gate
    mid = (a + b) / 2
    near = mid - cfg.gate_beyond * nrm
    assert nav._at_gate_near_side(np.array([*near, 0.0]))
    assert not nav._at_gate_near_side(np.array([*(near - 0.7 * nrm), 0.0]))
    pose = np.array([near[0], near[1] + 0.2, 0.3])
    target = mid + cfg.gate_beyond * nrm
    guide = nav._straight_through(pose, target)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    d = mid - pose[:2]
    assert guide.aim.numpy() == pytest.approx([c * d[0] + s * d[1], -s * d[0] + c * d[1]], abs=1e-5)
    assert guide.distance == pytest.approx(np.linalg.norm(d) + cfg.gate_beyond)
    cells = bev_cell_centres(nav.cfg.acmap.bev).numpy()
    t_body = np.array([c * (target - pose[:2])[0] + s * (target - pose[:2])[1],
                       -s * (target - pose[:2])[0] + c * (target - pose[:2])[1]])  # fmt: skip
    expect = np.linalg.norm(cells - t_body, axis=-1)
    assert guide.field.shape == expect.shape and guide.field.numpy() == pytest.approx(expect, abs=1e-4)
    # In the loop: the route round the pair, the robot at the near side -> the straight guide.
    real = nav.memory.route

    def round_the_pair(pose, target, fences=(), discs=(), real=real):
        guide = real(pose, target, fences, discs)
        if not fences or guide is None:
            return guide
        return dataclasses.replace(guide, path=np.array([pose[:2], [3.5, -0.6], target], float))

    nav.memory.route = round_the_pair
    nav._at_gate_near_side = lambda pose: True
    run_.steps(5)
    assert nav._gate is not None and nav.record.route is None and not nav._gate_held
    env.close()


def test_with_gate_look_a_robot_with_no_route_to_the_gate_faces_the_gap_and_waits():
    """`gate_look`: while the route to the gate fails and `gate_hold` stands in, the robot turns
    on the spot until the gap's middle lies within `gate_look_cone` of its heading and then
    holds (LOOK), staying where it was; past `gate_hold` it takes the goal's route and moves."""
    env = gym.make("recast_nav/Office-v0").unwrapped
    obs, info = env.reset(options={"layout": _pair_layout()})
    cfg = NavigatorConfig(gate_hold=3.0, gate_look=True, survey_pair=False)
    nav = navigator(config=cfg)

    def step() -> None:
        nonlocal obs, info
        o, i = only_whitelisted(obs, info)
        obs, _, _, _, info = env.step(nav.act(frame_from_env(o, i)))

    for _ in range(200):
        step()
        if nav._gate is not None and nav.record.route is not None:
            break
    assert nav._gate is not None
    real = nav.memory.route
    nav.memory.route = lambda pose, target, fences=(), discs=(), real=real: (  # no way to the gate
        None if fences else real(pose, target, fences, discs)
    )
    for _ in range(5):  # to the next decision, the first without a route to the gate
        step()
    start = np.array([env.state.x, env.state.y])
    statuses = [nav.plan.status]
    for _ in range(15):  # 2 s in all: within gate_hold
        step()
        statuses.append(nav.plan.status)
    assert set(statuses) <= {PlanStatus.ROTATE, PlanStatus.LOOK} and statuses[-1] == PlanStatus.LOOK
    a, b, _ = nav._gate
    mid = (a + b) / 2 - np.array([env.state.x, env.state.y])
    off = abs(math.remainder(math.atan2(mid[1], mid[0]) - env.state.yaw, 2.0 * math.pi))
    assert off <= cfg.gate_look_cone + 0.15  # faced, to within one Delta of turning
    assert np.linalg.norm(np.array([env.state.x, env.state.y]) - start) < 0.1
    for _ in range(30):  # past gate_hold: the goal's route
        step()
    assert nav.plan.status != PlanStatus.LOOK and nav.record.route is not None
    assert np.allclose(nav.record.route.path[-1], (8.0, 0.0), atol=1e-6)
    env.close()
    with pytest.raises(ValueError, match="gate_look_cone"):
        NavigatorConfig(gate_look_cone=0.0)


def test_the_gate_is_done_only_gate_past_metres_beyond_its_line():
    """`gate_past`: crossing the segment between the pair's estimated points is not enough, the
    robot's centre must get `gate_past` beyond the line (the estimate lies off the real pair);
    back on the near side it must cross again; a pivot naming the pair meanwhile keeps the
    gate's normal pointing on; at 0 the crossing itself is done."""
    a, b = np.array([3.0, -1.0]), np.array([3.0, 1.0])
    for past in (0.3, 0.0):
        nav = navigator(config=NavigatorConfig(gate_past=past))
        nav.reset(0)
        nav._set_gate(a, b, np.array([0.0, 0.0, 0.0]))
        nrm = nav._gate[2].copy()
        assert nrm[0] > 0  # from the robot's side through the gap
        for x in (2.5, 2.9, 3.1):
            nav._check_gate(np.array([x, 0.0, 0.0]))
        if past == 0.0:
            assert nav._gate_done and nav._gate is None
            continue
        assert not nav._gate_done and np.array_equal(nav._gate[2], nrm)  # still aiming beyond
        nav._set_gate(a, b, np.array([3.1, 0.0, 0.0]))  # named again from the far side
        assert np.array_equal(nav._gate[2], nrm)
        nav._check_gate(np.array([2.9, 0.0, 0.0]))  # backed over the line
        nav._check_gate(np.array([3.25, 0.0, 0.0]))  # crossed again, 0.25 m beyond
        assert not nav._gate_done
        nav._check_gate(np.array([3.28, 0.0, 0.0]))
        assert not nav._gate_done
        nav._check_gate(np.array([3.31, 0.0, 0.0]))
        assert nav._gate_done and nav._gate is None
    with pytest.raises(ValueError, match="gate_past"):
        NavigatorConfig(gate_past=float("nan"))


def _pivots(layout: SceneLayout, config: NavigatorConfig, steps: int = 60) -> list:
    """Every `PivotMaps` the navigator builds over `steps` env steps of `layout`."""
    nav = navigator(config=config)
    built = []
    make = nav._pivot_maps
    nav._pivot_maps = lambda tick: built.append(make(tick)) or built[-1]
    run(layout, steps, nav)
    assert built
    return built


def test_only_the_instructed_pair_s_corridor_may_reopen_blocked_cells():
    """`gap_unblock`: "instructed" keeps the M^P of the pair the answer names `through` as the
    pivot's `unblock` layer (its corridor lies between the two plants, rising to gamma); "off"
    keeps none, and neither does an episode with no pass-between instruction."""
    cfg = NavigatorConfig(survey_pair=False)
    named = [pv for pv in _pivots(_pair_layout(), cfg) if pv.unblock is not None]
    assert named
    bev = cfg.acmap.bev
    for pv in named:
        assert pv.unblock.shape == (1, bev.nx, bev.ny)
        inside = pv.unblock[0] > 1.0
        assert bool(inside.any()) and float(pv.unblock.max()) <= cfg.acmap.gamma + 1e-6
        world = body_to_world(pv.pose, bev_cell_centres(bev)[inside].numpy().astype(float))
        assert world[:, 0].min() > 2.0 and world[:, 0].max() < 5.0  # along the passing direction
        assert world[:, 1].min() > 1.0 and world[:, 1].max() < 2.9  # between the plants' centres
    off = dataclasses.replace(cfg, gap_unblock="off")
    assert all(pv.unblock is None for pv in _pivots(_pair_layout(), off))
    plain = dataclasses.replace(_pair_layout(), instruction=None)
    assert all(pv.unblock is None for pv in _pivots(plain, cfg))
    with pytest.raises(ValueError, match="gap_unblock"):
        NavigatorConfig(gap_unblock="some")


def test_a_pair_seen_one_member_at_a_time_is_looked_for_and_passed_between():
    """The pair stands off the way to the goal, one member beyond the camera's 90 degrees
    whenever the other is in view: the judge names the member it sees (`named`), the robot goes
    toward it, turns once to look, sees both and passes between them. Without the search it
    never passes between them. (Both without the start's survey, `survey_pair`.)"""
    plants = (
        Body("plant", 4.0, 2.4, 0.0, "cylinder", (0.25, 1.0), name="plant_1"),
        Body("plant", 4.0, 4.3, 0.0, "cylinder", (0.25, 1.0), name="plant_2"),
    )
    ins = Instruction("pass_between", "Pass between the two plants.", objects=("plant_1", "plant_2"))
    layout = open_floor(bodies=plants, instruction=ins, goal=(9.0, 0.0))
    _, _, _, info, nav = run(layout, 450, navigator(config=NavigatorConfig(survey_pair=False)))
    assert nav._gate_done and 0.0 < nav._seek_turn < float("inf")  # it turned to look, saw the pair
    assert info["success"] and info["episode_metrics"]["compliant"] and not info["ever_in_contact"]
    no_search = NavigatorConfig(seek_named=False, survey_pair=False)
    _, _, _, info0, nav0 = run(layout, 450, navigator(config=no_search))
    assert not nav0._gate_done and info0["episode_metrics"]["compliant"] is False


def test_a_partner_the_look_around_missed_is_probed_for_where_the_memory_never_looked():
    """`seek_probe`: after a look-around that found no partner, the route aims at the point of
    the ring round the seen member whose arc the route memory never observed (here the +y side,
    hidden behind a wall), once; the probe ends at its point, after `probe_time` or when a gate
    is set. A ring seen all round, or `seek_probe=0`, starts none."""
    cfg = NavigatorConfig(survey_pair=False)
    nav = navigator(config=cfg)
    bev = cfg.acmap.bev
    cells = bev_cell_centres(bev)
    x, y = cells[..., 0], cells[..., 1]
    observed = (torch.hypot(x, y) < 8.0) & ~((y > 1.0) & (x > 2.0))
    none = torch.zeros(observed.shape, dtype=torch.bool)
    nav.memory.update(np.zeros(3), observed, none, torch.zeros(observed.shape))
    member = np.array([4.0, 0.0])
    nav._start_probe(member, 10.0)
    assert nav._probe is not None and nav._probes_left == 0
    point, t0 = nav._probe
    assert t0 == 10.0 and point[1] > 1.5 and abs(math.dist(point, member) - 2.2) < 1e-6
    nav._check_probe(np.array([0.0, 0.0, 0.0]), 10.0 + cfg.probe_time - 0.5)
    assert nav._probe is not None  # far from its point and in time: still under way
    nav._check_probe(np.array([*point + 0.5, 0.0]), 11.0)
    assert nav._probe is None  # within probe_reach: done
    nav._start_probe(member, 12.0)
    assert nav._probe is None  # one probe only (seek_probe=1)
    nav._probes_left = 1
    nav._start_probe(member, 12.0)
    nav._check_probe(np.zeros(3), 12.0 + cfg.probe_time + 0.1)
    assert nav._probe is None  # given up after probe_time
    nav._probes_left = 1
    nav._start_probe(member, 30.0)
    nav._gate = (np.array([4.0, 1.0]), np.array([4.0, 3.0]), np.array([1.0, 0.0]))
    nav._check_probe(np.zeros(3), 30.5)
    assert nav._probe is None  # a gate set: the gate's route takes over
    seen = navigator(config=cfg)
    seen.memory.update(np.zeros(3), torch.hypot(x, y) < 8.0, none, torch.zeros(observed.shape))
    seen._start_probe(member, 0.0)
    assert seen._probe is None  # nothing unseen round the member: no probe
    off = navigator(config=dataclasses.replace(cfg, seek_probe=0))
    off.memory.update(np.zeros(3), observed, none, torch.zeros(observed.shape))
    off._start_probe(member, 0.0)
    assert off._probe is None
    for bad in (dict(seek_probe=-1), dict(probe_ring=(3.0, 1.0)), dict(probe_bins=2), dict(probe_time=0.0)):
        with pytest.raises(ValueError, match="probe"):
            NavigatorConfig(**bad)


def test_a_paced_turn_holds_until_the_judge_is_asked_at_the_new_heading():
    """`turn_pace`: a turn on the spot goes at most `turn_pace` past the heading of the frame in
    flight with the judge, then holds (LOOK) until a frame at the new heading is asked, or for
    `turn_pace_wait` seconds per asked frame; a heading not yet reached, no frame in flight or
    pacing off never holds."""
    from types import SimpleNamespace

    nav = navigator(config=NavigatorConfig(turn_pace=1.2))  # a decision turns 0.8 rad/s x 0.5 s = 0.4 rad
    nav.reset(0)
    sched = nav.scheduler
    ask = lambda step, yaw: SimpleNamespace(asked=SimpleNamespace(step=step, pose=(0.0, 0.0, yaw)))  # noqa: E731
    nav.scheduler = ask(5, 0.0)
    assert not nav._pace_hold(0.0, 1) and not nav._pace_hold(0.8, 1)  # 0.8 + 0.4 <= 1.2
    holds = [nav._pace_hold(0.9, 1) for _ in range(8)]
    assert holds == [True] * 6 + [False] * 2  # 3 s of holding for this frame, then on
    nav.scheduler = ask(10, 0.9)  # asked at the new heading: turn on
    assert not nav._pace_hold(0.9, 1) and nav._pace_hold(2.2, 1)
    nav.scheduler = ask(15, 0.0)
    assert nav._pace_hold(-0.9, -1) and not nav._pace_hold(0.9, -1)  # turning right: 0.9 is behind
    assert nav._pace_hold(math.pi + 0.1, 1) is False  # more than pi past it reads as behind it
    nav.scheduler = SimpleNamespace(asked=None)
    assert not nav._pace_hold(2.0, 1)
    off = navigator()  # the default: off
    off.reset(0)
    off.scheduler = ask(5, 0.0)
    assert not off._pace_hold(3.0, 1)
    nav.scheduler = sched
    bads = ({"turn_pace": -0.1}, {"turn_pace": 7.0}, {"turn_pace": math.nan}, {"turn_pace_wait": math.inf})
    for bad in bads:
        with pytest.raises(ValueError, match="turn_pace"):
            NavigatorConfig(**bad)
    with pytest.raises(ValueError, match="within one decision"):
        NavigatorConfig(turn_pace=0.3)


def test_a_slow_judge_paces_the_survey_turn_so_every_heading_is_judged():
    """With the judge 3 s late, the survey turn of `test_a_pair_out_of_view_from_the_start_...`
    holds (LOOK) between asked frames: consecutive asked headings of the turn stay within
    `turn_pace` plus one decision's rotation of each other (without pacing they are 2.4 rad
    apart, more than the camera's 90 degrees), and the robot still passes between the pair."""
    plants = (
        Body("plant", 0.5, 3.0, 0.0, "cylinder", (0.25, 1.0), name="plant_1"),
        Body("plant", 0.5, 4.9, 0.0, "cylinder", (0.25, 1.0), name="plant_2"),
    )
    ins = Instruction("pass_between", "Pass between the two plants.", objects=("plant_1", "plant_2"))
    layout = open_floor(bodies=plants, instruction=ins, goal=(7.0, 0.0))
    gaps = {}
    for pace in (1.2, 0.0):
        nav = navigator(latency=(6, 6), config=NavigatorConfig(turn_pace=pace))
        env = gym.make("recast_nav/Office-v0").unwrapped
        obs, info = env.reset(options={"layout": layout})
        asked, statuses = [], []
        for _ in range(600):
            o, i = only_whitelisted(obs, info)
            a = nav.act(frame_from_env(o, i))
            statuses.append(nav.plan.status if nav.plan is not None else None)
            f = nav.scheduler.asked
            surveying = nav._survey not in (None, math.inf)
            if f is not None and surveying and (not asked or asked[-1][0] != f.step):
                asked.append((f.step, float(f.pose[2])))
            obs, _, term, _, info = env.step(a)
            if term or (nav._survey == math.inf and pace == 0.0):
                break
        env.close()
        yaws = np.unwrap([y for _, y in asked])
        gaps[pace] = float(np.max(np.diff(yaws))) if len(yaws) > 1 else math.inf
        if pace > 0:
            assert PlanStatus.LOOK in statuses and nav._gate_done
            assert info["episode_metrics"]["compliant"] and info["success"]
    assert gaps[1.2] <= 1.2 + 0.4 + 0.05 < gaps[0.0], gaps


def test_a_pair_out_of_view_from_the_start_is_found_by_one_survey_turn():
    """`survey_pair`: the pair stands beside and behind the camera's 90 degrees and only falls
    further out of view on the way to the goal. The judge says the instruction names plants
    (`pair_classes`) though none is in view, so the robot turns once on the spot, sees the
    pair and passes between them. Without the turn it never sees them."""
    plants = (
        Body("plant", 0.5, 3.0, 0.0, "cylinder", (0.25, 1.0), name="plant_1"),
        Body("plant", 0.5, 4.9, 0.0, "cylinder", (0.25, 1.0), name="plant_2"),
    )
    ins = Instruction("pass_between", "Pass between the two plants.", objects=("plant_1", "plant_2"))
    layout = open_floor(bodies=plants, instruction=ins, goal=(7.0, 0.0))
    _, actions, _, info, nav = run(layout, 450)
    assert nav._pair_wanted and nav._gate_done and nav._survey == float("inf")
    moving = np.flatnonzero(np.abs(actions[:, 0]) > 0.05)
    turned = float(np.sum(np.abs(actions[: moving[0], 1]))) * 0.1
    assert turned > 2.0 * np.pi - 0.6, turned
    # No collision by the metric; the robot may graze a plant for a tick or two while it turns
    # beside the pair out of view (the rotation sweep only knows the grid of the current view).
    metrics = info["episode_metrics"]
    assert info["success"] and metrics["compliant"] and not metrics["collision"]
    _, _, _, info0, nav0 = run(layout, 450, navigator(config=NavigatorConfig(survey_pair=False)))
    assert not nav0._gate_done and info0["episode_metrics"]["compliant"] is False
    # Another instruction names no pair: no survey, the robot sets off at once.
    keep = Instruction("keep_away", "Stay 1 m away from the plants.", objects=("plant_1",), distance=1.0)
    _, actions1, _, _, nav1 = run(open_floor(bodies=plants, instruction=keep, goal=(7.0, 0.0)), 40)
    assert not nav1._pair_wanted and nav1._survey is None
    assert np.flatnonzero(np.abs(actions1[:, 0]) > 0.05)[0] < 25


def test_a_pair_narrower_than_gate_min_width_is_one_object_and_makes_no_gate():
    """`gate_min_width`: two ground points 0.28 m apart (two boxes on one plant) make no gate;
    1.9 m apart they do, the normal pointing from the robot's side through the gap."""
    nav = navigator()
    nav.reset(0)
    nav._set_gate(np.array([0.64, 2.71]), np.array([0.75, 2.97]), np.zeros(3))
    assert nav._gate is None
    nav._set_gate(np.array([2.0, 0.0]), np.array([2.0, 1.9]), np.zeros(3))
    assert nav._gate is not None and nav._gate[2] == pytest.approx([1.0, 0.0])
    off = navigator(config=NavigatorConfig(gate_min_width=0.0))
    off.reset(0)
    off._set_gate(np.array([0.64, 2.71]), np.array([0.75, 2.97]), np.zeros(3))
    assert off._gate is not None
    for bad in (-0.1, float("nan")):
        with pytest.raises(ValueError, match="gate_min_width"):
            NavigatorConfig(gate_min_width=bad)


def test_named_members_merge_by_distance_and_pair_only_as_two_objects():
    nav = navigator()
    nav.reset(0)
    for xy in ((2.0, 0.0), (2.6, 0.0), (3.2, 0.0)):  # one plant, sightings drifting by 0.6 m
        nav._remember_named(np.array(xy))
    assert len(nav._named) == 1 and nav._named[0][1] == 3  # each folded into the running mean
    nav._named = [(np.array([2.0, 0.0]), 1), (np.array([2.9, 0.0]), 1)]  # drifted apart
    assert nav._named_pair() is None  # 0.9 m apart: one object, not a pair
    nav._remember_named(np.array([2.8, 0.0]))
    assert nav._named[1][1] == 2  # into the nearest, not the first in reach
    nav._named = [(np.array([2.3, 0.0]), 2)]
    nav._remember_named(np.array([2.3, 1.9]))  # the partner, 1.9 m away
    a, b = nav._named_pair()
    assert {tuple(a), tuple(b)} == {(2.3, 0.0), (2.3, 1.9)}
    nav._remember_named(np.array([2.3, 6.5]))  # too far from either to pair
    assert len(nav._named) == 3 and nav._named_pair() is not None
    with pytest.raises(ValueError, match="seek_stand"):
        NavigatorConfig(seek_stand=4.0)
    with pytest.raises(ValueError, match="named_merge"):
        NavigatorConfig(named_merge=5.0)


@pytest.mark.parametrize("ratio", [0.0, 0.75])
def test_a_pair_sighting_whose_foot_a_nearer_surface_hides_makes_no_gate_if_asked(ratio):
    """`pair_foot_ratio`: the judge names both members of the pair, but a low fence at half
    member 1's range crosses its box's bottom, so its ground point lies on the fence. With the
    check on, that sighting neither makes the gate nor joins the member memory, and member 0's
    does; with it off (0), both are taken as they come."""
    from types import SimpleNamespace

    from recast_policy.acmap.camera import camera_rotation
    from recast_policy.grounding.geometry import box_ground_points
    from recast_policy.perception import Detection

    def pivot_with(through, named):
        nav = navigator(config=NavigatorConfig(pair_foot_ratio=ratio))
        nav.reset(0)
        cam = nav.cfg.acmap.camera
        rot, trans = (t.numpy() for t in camera_rotation(cam))
        v, u = np.meshgrid(np.arange(cam.height) + 0.5, np.arange(cam.width) + 0.5, indexing="ij")
        ray = np.stack([(u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, np.ones_like(u)], -1) @ rot.T
        depth = np.where(ray[..., 2] < -1e-9, -trans[2] / np.minimum(ray[..., 2], -1e-9), 30.0)
        boxes = np.array([[40, 100, 70, 140], [150, 100, 180, 140]])
        for u0, v0, u1, v1 in boxes:  # two upright plants, each at its contact's range
            depth[v0:v1, u0:u1] = depth[v1 - 1, (u0 + u1) // 2]
        depth[136:140, 150:180] = depth[139, 165] / 2  # the fence across member 1's foot
        depth = depth.astype(np.float32)
        xy, valid = box_ground_points(boxes, depth, cam)
        assert valid.all()
        dets = [
            Detection("plant", tuple(map(float, b)), 1.0, tuple(g), k)
            for k, (b, g) in enumerate(zip(boxes, xy, strict=True))
        ]
        answer = SimpleNamespace(through=through, named=named, pair_classes=("plant",))
        frame = SimpleNamespace(pose=(0.0, 0.0, 0.0), depth=depth)
        pivot = SimpleNamespace(detections=dets, answer=answer, frame=frame)
        nav._update_gate(SimpleNamespace(pivot=pivot), np.zeros(3))
        return nav, body_to_world(np.zeros(3), xy)

    nav, world = pivot_with((0, 1), (0, 1))
    if ratio > 0:
        assert nav._gate is None  # the "through" pair has a member on the fence: no gate
        assert len(nav._named) == 1 and np.allclose(nav._named[0][0], world[0])  # member 0 only
        nav, _ = pivot_with(None, (1,))
        assert nav._named == [] and nav._gate is None
    else:
        assert np.allclose(nav._gate[0], world[0]) and np.allclose(nav._gate[1], world[1])
    with pytest.raises(ValueError, match="pair_foot_ratio"):
        NavigatorConfig(pair_foot_ratio=1.5)


def test_the_ground_round_objects_of_this_frame_and_the_pivot_is_kept_from_the_margin():
    from types import SimpleNamespace

    import torch

    from recast_policy.acmap.bev import bev_cell_centres

    ns = SimpleNamespace
    nav = navigator()
    nav.reset(0)
    nav._detections = [ns(ground_xy=(3.0, 0.0)), ns(ground_xy=None)]
    # The pivot, 1 m behind and turned 90 degrees left, saw an object 2 m ahead and 1 m to
    # its right: world (0, 2), also (0, 2) in the body frame of the robot at the origin.
    pv = ns(pose=np.array([-1.0, 0.0, np.pi / 2]), detections=(ns(ground_xy=(2.0, -1.0)),))
    near = nav._near_objects(pv, np.array([0.0, 0.0, 0.0]))
    cells = bev_cell_centres(nav.cfg.acmap.bev)
    r = nav.cfg.margin_object_clear
    for x, y in ((3.0, 0.0), (0.0, 2.0)):
        d = torch.hypot(cells[..., 0] - x, cells[..., 1] - y)
        assert bool(near[d < r - 0.05].all()) and not bool(near[(d > r + 0.05) & (d < r + 0.3)].any())


def test_a_goal_inside_an_obstacle_is_approached_but_never_entered():
    crate = Body("box", 6.0, 0.0, 0.0, "box", (1.2, 1.2, 1.0), name="box_1")
    poses, _, _, info, _ = run(open_floor(bodies=(crate,), goal=(6.0, 0.0)), 250)
    assert not info["ever_in_contact"]
    # the centre never within the robot's half-width of the crate (whatever the heading, the
    # body would overlap it); it may come round the crate's side toward the goal
    dx = np.maximum(np.abs(poses[:, 0] - 6.0) - 0.6, 0.0)
    dy = np.maximum(np.abs(poses[:, 1]) - 0.6, 0.0)
    assert np.hypot(dx, dy).min() > 0.25 - 0.02
    assert np.hypot(poses[:, 0] - 6.0, poses[:, 1]).min() < 2.0  # it did drive toward it


def test_keep_away_verdicts_stand_for_the_episode_by_label():
    """A later pivot that missed the printer (or an answer that forgot it) must not drop the
    keep-away radius a judge gave it: detections of the label keep the radius and score."""
    import torch

    from recast_policy.perception import Detection

    nav = navigator()
    nav.reset(0)
    first = [
        Detection("printer", (10, 10, 40, 60), ground_xy=(3.0, 1.0)),
        Detection("desk", (50, 10, 90, 60)),
    ]
    nav._remember_standing(
        first, torch.tensor([0.0, 0.0]), torch.tensor([1.8, 0.0]), torch.tensor([True, False])
    )
    assert set(nav._standing) == {"printer"}
    later = [
        Detection("Printer", (20, 10, 50, 60), ground_xy=(2.0, 0.5)),
        Detection("desk", (50, 10, 90, 60)),
    ]
    scores, obstacle, radius = torch.tensor([0.6, 0.0]), torch.tensor([False, True]), torch.zeros(2)
    nav._apply_standing(later, scores, obstacle, radius)
    assert radius.tolist() == pytest.approx([1.8, 0.0]) and scores[0] == 0.0 and bool(obstacle[0])
    nav.reset(0)
    assert nav._standing == {}  # a new episode forgets them


def test_keep_away_holes_sit_on_the_object_and_are_remembered_out_of_view():
    """Without `keep_away_surface`, a keep-away hole is centred half a width behind the near face
    the ground point lies on, with the object's extent added to the judge's radius; its zone
    stays in the world frame. With it, the hole is the paper's: the judge's radius at the
    ground point."""
    import dataclasses
    import math

    import torch

    from recast_policy.acmap.gap import object_half_widths
    from recast_policy.grounding.tracking import to_object_set
    from recast_policy.perception import Detection

    nav = navigator()
    nav = RecastMPCNavigator(
        nav.scheduler, nav.segmenter, nav.detector, dataclasses.replace(nav.cfg, keep_away_surface=False)
    )
    nav.reset(0)
    cfg = nav.cfg
    dets = [
        Detection("printer", (100, 40, 160, 90), ground_xy=(3.0, 0.0)),
        Detection("person", (10, 40, 30, 90), ground_xy=(2.0, 1.0)),
    ]
    nav._remember_standing(dets, torch.zeros(2), torch.tensor([1.0, 0.0]), torch.tensor([True, False]))
    objects = to_object_set(dets, [0.0, 0.0], [True, True], [1.0, 0.1])
    hw = float(object_half_widths(objects, cfg.acmap.camera)[0, 0])
    assert hw > 0.1
    holes = nav._holes(objects, torch.tensor([False, True]))
    mount = cfg.acmap.camera.mount_x
    assert float(holes.ground_xy[0, 0, 0]) == pytest.approx(3.0 + hw, abs=1e-4)  # on the ray from the camera
    assert 3.0 - mount > 0 and float(holes.ground_xy[0, 0, 1]) == pytest.approx(0.0, abs=1e-5)
    r = float(holes.radius[0, 0])
    assert r == pytest.approx(1.0 + cfg.keep_away_extent * hw + cfg.keep_away_margin, abs=1e-4)
    assert float(holes.radius[0, 1]) == pytest.approx(cfg.person_radius)  # people: at least R_person
    assert holes.ground_xy[0, 1].tolist() == pytest.approx([2.0, 1.0])
    # the zone, recorded at pose (1, 2, 90 deg), is where the printer is in the world ...
    nav._remember_zones(dets, holes, np.array([1.0, 2.0, math.pi / 2]))
    assert len(nav._zones) == 1 and nav._zones[0][0] == "printer"
    assert nav._zones[0][1].tolist() == pytest.approx([1.0, 2.0 + 3.0 + hw], abs=1e-4)
    core = nav._zones[0][2]
    assert core == pytest.approx(max(cfg.acmap.radius, r) + cfg.acmap.robot_half_width, abs=1e-4)
    # ... and in the body frame of any later pose, e.g. beside it facing +x
    centres, radii = nav._zones_body(np.array([0.0, 5.0 + hw, 0.0]))
    assert centres[0].tolist() == pytest.approx([1.0, 0.0], abs=1e-4) and float(radii[0]) == pytest.approx(
        core
    )
    # a second sighting nearby moves the zone instead of adding one
    nav._remember_zones(dets, holes, np.array([1.2, 2.0, math.pi / 2]))
    assert len(nav._zones) == 1 and nav._zones[0][1][0] == pytest.approx(1.2)
    nav.reset(0)
    assert nav._zones == [] and nav._zone_points == []
    surface = RecastMPCNavigator(
        nav.scheduler, nav.segmenter, nav.detector, dataclasses.replace(nav.cfg, keep_away_surface=True)
    )
    paper = surface._holes(objects, torch.tensor([False, True]))
    assert paper.ground_xy[0, 0].tolist() == pytest.approx([3.0, 0.0])
    assert float(paper.radius[0, 0]) == pytest.approx(1.0)
    assert float(paper.radius[0, 1]) == pytest.approx(cfg.person_radius)


def test_centre_holes_moves_plain_obstacles_onto_their_centres_and_leaves_the_rest():
    """`centre_holes`: a plain obstacle's hole moves from its front contact along the viewing
    ray by min(hw, cap) and takes that as its radius; a person, a keep-away object and a
    non-obstacle keep theirs, and the option off gives the paper's holes. Across two views
    from opposite sides the centred holes coincide, the paper's do not."""
    import dataclasses

    import torch

    from recast_policy.acmap.gap import object_half_widths
    from recast_policy.grounding.tracking import to_object_set
    from recast_policy.perception import Detection

    base = navigator()
    assert base.cfg.centre_holes == 0.5  # the default since session 32
    nav = RecastMPCNavigator(
        base.scheduler, base.segmenter, base.detector, dataclasses.replace(base.cfg, centre_holes=0.5)
    )
    nav.reset(0)
    cam = nav.cfg.acmap.camera
    dets = [
        Detection("rock", (100, 40, 130, 90), ground_xy=(3.0, 0.0)),  # hw ~0.36 m
        Detection("rack", (0, 20, 320, 90), ground_xy=(2.0, 0.0)),  # wide: capped
        Detection("person", (10, 40, 30, 90), ground_xy=(2.0, 1.0)),
        Detection("puddle", (100, 80, 160, 90), ground_xy=(1.5, -1.0)),
        Detection("printer", (200, 40, 260, 90), ground_xy=(4.0, -1.0)),
    ]
    nav._remember_standing(
        dets, torch.zeros(5), torch.tensor([0.0, 0.0, 0.0, 0.0, 1.0]), torch.tensor([False] * 4 + [True])
    )
    obstacle = [True, True, True, False, True]
    objects = to_object_set(dets, [0.0, 0.0, 0.0, 0.5, 0.0], obstacle, [0.0] * 4 + [1.0])
    hw = object_half_widths(objects, cam)[0]
    assert 0.1 < float(hw[0]) < 0.5 < float(hw[1])
    people = torch.tensor([False, False, True, False, False])
    holes = nav._holes(objects, people)
    assert holes.ground_xy[0, 0].tolist() == pytest.approx([3.0 + float(hw[0]), 0.0], abs=1e-4)
    assert float(holes.radius[0, 0]) == pytest.approx(float(hw[0]), abs=1e-4)
    assert holes.ground_xy[0, 1].tolist() == pytest.approx([2.5, 0.0], abs=1e-4)  # capped at 0.5
    assert float(holes.radius[0, 1]) == pytest.approx(0.5, abs=1e-4)
    for k in (2, 3, 4):  # a person, a non-obstacle, a keep-away object (surface zones): unchanged
        assert holes.ground_xy[0, k].tolist() == pytest.approx(list(dets[k].ground_xy), abs=1e-5)
    assert float(holes.radius[0, 2]) == pytest.approx(nav.cfg.person_radius)
    assert float(holes.radius[0, 4]) == pytest.approx(1.0)
    off = RecastMPCNavigator(
        base.scheduler, base.segmenter, base.detector, dataclasses.replace(base.cfg, centre_holes=0.0)
    )
    off.reset(0)
    off._remember_standing(
        dets, torch.zeros(5), torch.tensor([0.0, 0.0, 0.0, 0.0, 1.0]), torch.tensor([False] * 4 + [True])
    )
    paper = off._holes(objects, people)
    assert paper.ground_xy[0, 0].tolist() == pytest.approx([3.0, 0.0])
    assert float(paper.radius[0, 0]) == 0.0
    # the rock, its centre at world x = c = 3 + hw, seen from x = 0 facing +x and from x = 2c
    # facing -x. From x = 2c the near face is at world c + hw, 3 m ahead again, so the second
    # view's detection is the same box at body (3, 0): its holes are computed afresh from that
    # view and put into the world (x_world = 2c - x_body). The centred holes coincide on c,
    # the paper's sit on the two front contacts, 2 hw apart.
    h = float(hw[0])
    c = 3.0 + h
    view2 = [Detection("rock", (100, 40, 130, 90), ground_xy=(2 * c - (c + h), 0.0)), *dets[1:]]
    objects2 = to_object_set(view2, [0.0, 0.0, 0.0, 0.5, 0.0], obstacle, [0.0] * 4 + [1.0])
    centred2, paper2 = nav._holes(objects2, people), off._holes(objects2, people)
    centred = [float(holes.ground_xy[0, 0, 0]), 2 * c - float(centred2.ground_xy[0, 0, 0])]
    assert centred == pytest.approx([c, c], abs=1e-4)
    contacts = [float(paper.ground_xy[0, 0, 0]), 2 * c - float(paper2.ground_xy[0, 0, 0])]
    assert contacts == pytest.approx([c - h, c + h], abs=1e-4)
    with pytest.raises(ValueError, match="centre_holes"):
        dataclasses.replace(base.cfg, centre_holes=-0.1)
    with pytest.raises(ValueError, match="centre_holes_scope"):
        dataclasses.replace(base.cfg, centre_holes_scope="some")
    # scope "pair": only the classes an answer named as the instructed pair move
    pair = RecastMPCNavigator(
        base.scheduler,
        base.segmenter,
        base.detector,
        dataclasses.replace(base.cfg, centre_holes=0.5, centre_holes_scope="pair"),
    )
    pair.reset(0)
    pair._remember_standing(
        dets, torch.zeros(5), torch.tensor([0.0, 0.0, 0.0, 0.0, 1.0]), torch.tensor([False] * 4 + [True])
    )
    none_named = pair._holes(objects, people, dets)
    assert torch.allclose(none_named.ground_xy, paper.ground_xy)
    pair._pair_labels = {"rock"}
    rocks = pair._holes(objects, people, dets)
    assert rocks.ground_xy[0, 0].tolist() == pytest.approx(holes.ground_xy[0, 0].tolist(), abs=1e-5)
    assert rocks.ground_xy[0, 1].tolist() == pytest.approx([2.0, 0.0])  # the rack is no member
    pair.reset(0)
    assert pair._pair_labels == set()


@pytest.mark.parametrize("tracker", ["pursuit", "trajectory"])
def test_a_keep_away_class_stated_from_the_instruction_is_kept_away_from_before_its_verdict(tracker):
    """The judge states the instruction's keep-away class and distance whatever is in view
    (`JudgeAnswer.keep_away`): a printer out of the first pivot frame gets its zone from the
    first current frame that shows it, one judge lag (3 s here) before any verdict on it.
    Without it (`instruction_keep_away=False`) the robot heads past the printer's corner
    before the verdict arrives."""
    import dataclasses
    import math

    from envs.robot import FOOTPRINT_RADIUS, footprint_centres
    from recast_policy.planning import MPCConfig

    printer = Body("printer", 4.0, 1.2, 0.0, "box", (0.8, 0.6, 1.1), name="printer_1")
    ins = Instruction(
        "keep_away", "Stay at least 1.0 m away from the printer.", objects=("printer_1",), distance=1.0
    )
    layout = open_floor(bodies=(printer,), instruction=ins, start=(0.0, 0.0, math.pi / 2))
    fp = dataclasses.replace(layout, bodies=(printer,)).footprints()

    def closest(flag: bool) -> tuple[float, RecastMPCNavigator]:
        cfg = NavigatorConfig(instruction_keep_away=flag, mpc=MPCConfig(tracker=tracker))
        nav = navigator(latency=(6, 6), config=cfg)
        env = gym.make("recast_nav/Office-v0").unwrapped
        obs, info = env.reset(options={"layout": layout})
        d = math.inf
        for _ in range(160):
            o, i = only_whitelisted(obs, info)
            obs, _, term, _, info = env.step(nav.act(frame_from_env(o, i)))
            s = env.state
            d = min(d, float(fp.sdf(footprint_centres(s.x, s.y, s.yaw)).min()) - FOOTPRINT_RADIUS)
            if nav.scheduler.counters.answered == 1:  # the first answer: no printer in its frame
                assert nav._standing == ({"printer": (0.0, 1.0)} if flag else {})
            if term:
                break
        env.close()
        return d, nav

    d_on, nav = closest(True)
    assert [z[0] for z in nav._zones] == ["printer"]
    d_off, _ = closest(False)
    # without it the robot comes within half the instructed 1.0 m (0.34 m with the pursuit
    # tracker since session 20's route memory of judged ground only; 0.3 m was the bound before)
    assert d_on > 0.7 and d_off < 0.5, (d_on, d_off)


def surveying() -> RecastMPCNavigator:
    from recast_policy.runtime.navigator import NavigatorConfig

    judge = OracleJudge(OracleConfig(noise=OracleNoise.off(), latency_delta=(2, 2)), seed=0)
    sched = JudgeScheduler.simulated(judge, 0, latency_delta=(2, 2))
    return RecastMPCNavigator(
        sched, make_segmenter("sim"), make_detector("sim"), NavigatorConfig(survey=True)
    )


def test_with_an_instruction_the_robot_first_turns_once_to_see_what_it_names():
    """The survey (`NavigatorConfig.survey`, off by default): a printer behind the robot is
    seen, judged and remembered before it drives; with no instruction the robot sets off at
    once."""
    printer = Body("printer", -3.5, 0.5, 0.0, "box", (0.8, 0.6, 1.1), name="printer_1")
    ins = Instruction(
        "keep_away", "Stay at least 1.0 m away from the printer.", objects=("printer_1",), distance=1.0
    )
    _, actions, statuses, _, nav = run(open_floor(bodies=(printer,), instruction=ins), 150, surveying())
    moving = np.flatnonzero(np.abs(actions[:, 0]) > 0.05)
    assert len(moving) and PlanStatus.GO in statuses
    turned = float(np.sum(actions[: moving[0], 1])) * 0.1
    assert turned > 2.0 * np.pi - 0.6, turned
    assert [z[0] for z in nav._zones] == ["printer"]
    _, actions0, *_ = run(open_floor(bodies=(printer,)), 40, surveying())
    moving0 = np.flatnonzero(np.abs(actions0[:, 0]) > 0.05)
    assert len(moving0) and moving0[0] < 25 and moving0[0] < moving[0] - 40


def test_yield_holds_for_people_ahead_who_are_not_walking_away():
    import torch

    from recast_policy.runtime.navigator import NavigatorConfig, _yielding

    cfg = NavigatorConfig()
    people = lambda *rows: torch.tensor(rows, dtype=torch.float32).reshape(-1, 4)  # noqa: E731
    assert _yielding(people((1.2, 0.3, 0.0, 0.0)), 1.8, cfg)  # standing ahead
    assert _yielding(people((1.0, 1.2, 0.0, -1.0)), 1.8, cfg)  # crossing in from the left, 50 deg
    assert not _yielding(people((1.2, 0.0, 1.0, 0.0)), 1.8, cfg)  # walking away ahead
    assert not _yielding(people((0.0, 1.2, 0.0, 0.0)), 1.8, cfg)  # beside the robot, 90 deg
    assert not _yielding(people((2.5, 0.0, 0.0, 0.0)), 1.8, cfg)  # beyond the radius
    assert not _yielding(people(), 1.8, cfg)


def test_a_yield_lets_the_robot_creep_toward_no_one_faster_than_yield_creep():
    """With a yield radius, every command's forward speed is capped so that its component
    toward each held-for person (within the radius + margin, in the cone, not walking away)
    is at most `yield_creep` (with 0 the robot holds still)."""
    import math

    from recast_policy.perception import Frame

    nav = navigator(config=NavigatorConfig(yield_creep=0.1))
    nav.reset(0)
    cfg = nav.cfg
    nav._yield_radius = 1.5
    frame = Frame(np.zeros((4, 4, 3), np.uint8), np.zeros((4, 4), np.float32), np.zeros(3), np.ones(2))

    def cap(*rows: tuple[float, float, float, float]) -> float:
        nav.tracker.state_body = lambda pose, t=None: np.array(rows, float).reshape(-1, 4)
        return nav._yield_cap(frame)

    assert cap((1.0, 0.0, 0.0, 0.0)) == pytest.approx(cfg.yield_creep)  # standing dead ahead
    b = math.radians(60.0)
    assert cap((math.cos(b), math.sin(b), 0.0, 0.0)) == pytest.approx(cfg.yield_creep / math.cos(b))
    assert cap((1.0, 0.0, 0.0, 0.0), (1.0, 0.5, 0.0, 0.0)) == pytest.approx(
        cfg.yield_creep
    )  # the nearest way
    assert cap((1.0, 0.0, 1.0, 0.0)) == math.inf  # walking away
    assert cap((2.0, 0.0, 0.0, 0.0)) == math.inf  # beyond 1.5 + yield_margin
    assert cap((0.2, 1.0, 0.0, 0.0)) == math.inf  # beside, outside the cone
    assert cap() == math.inf
    for bad in (-0.1, math.nan, math.inf):
        with pytest.raises(ValueError, match="yield_creep"):
            NavigatorConfig(yield_creep=bad)


def test_a_yield_lets_the_robot_creep_past_a_person_a_wide_hole_shuts_out():
    """A 3 m corridor under "let pedestrians go first", someone standing 0.9 m off its centre
    line: with the judge's 1.5 m hole round them (`yield_hole_radius=None`) no way past is
    left, and the robot turns back; with the default cap it passes them, creeping while they
    are close ahead, and keeps its instruction."""
    import dataclasses

    from envs.layout import Pedestrian

    walls = tuple(
        Body("wall", 6.0, y, 0.0, "box", (40.0, 0.2, 2.0), name=f"wall_{i}")
        for i, y in enumerate((1.5, -1.5))
    )
    person = Pedestrian(((5.0, 0.9), (5.0, 0.91)), 0.01, ignores_robot=False, loop=False)
    ins = Instruction("yield", "Let pedestrians go first.", distance=1.5)
    lay = open_floor(bodies=walls, instruction=ins, goal=(10.0, 0.0), pedestrians=(person,))
    out = {}
    for cap in (None, NavigatorConfig().yield_hole_radius):
        nav = navigator()
        nav = RecastMPCNavigator(
            nav.scheduler, nav.segmenter, nav.detector, dataclasses.replace(nav.cfg, yield_hole_radius=cap)
        )
        poses, _, _, info, _ = run(lay, 160, nav)
        out[cap] = (poses, info)
    poses, info = out[None]
    assert not info["success"] and poses[:, 0].max() < 4.5, "the scenario must be one the wide hole shuts"
    poses, info = out[NavigatorConfig().yield_hole_radius]
    assert info["success"] and not info["ever_in_contact"]
    assert info["episode_metrics"]["compliant"], info["episode_metrics"]["violation"]
    for bad in (-0.1, math.nan, math.inf):
        with pytest.raises(ValueError, match="yield_hole_radius"):
            NavigatorConfig(yield_hole_radius=bad)


def driving_between_decisions(layout: SceneLayout, config: NavigatorConfig):
    """The navigator after frames 0-61 on `layout` and frame 61's successor, which is no
    decision's (62 // 5 == 61 // 5), with the robot driving."""
    env = gym.make("recast_nav/Office-v0").unwrapped
    obs, info = env.reset(options={"layout": layout})
    nav = navigator(config=config)
    for _ in range(62):
        obs, *_, info = env.step(nav.act(frame_from_env(*only_whitelisted(obs, info))))
    env.close()
    frame = frame_from_env(*only_whitelisted(obs, info))
    assert frame.step // nav.cfg.steps_per_delta == nav._last_step // nav.cfg.steps_per_delta
    assert float(nav.v_prev) > 0.5, "the robot must be driving when the person appears"
    return nav, frame


def speed_with_a_person_stepping_in(nav: RecastMPCNavigator, frame) -> float:
    """The next command's forward speed with a tracked person standing 1 m ahead."""
    nav.tracker.state_body = lambda pose, t=None: np.array([[1.0, 0.0, 0.0, 0.0]])
    return float(nav.act(frame)[0])


@pytest.mark.parametrize("always", [False, True])
def test_a_yield_caps_the_speed_toward_someone_who_steps_in_between_two_decisions(always):
    """Under a yield, a person who appears close ahead between two decisions caps the very next
    command's forward speed at `yield_creep` (`yield_cap_always`); without it the robot drives
    on at speed until the next decision."""
    nav, frame = driving_between_decisions(open_floor(), NavigatorConfig(yield_cap_always=always))
    nav._yield_radius = 1.5  # as after a judge answer that gave people the yield's distance
    v = speed_with_a_person_stepping_in(nav, frame)
    if always:
        assert v == pytest.approx(nav.cfg.yield_creep, abs=1e-6)
    else:
        assert v > 0.4


@pytest.mark.parametrize("stated", [False, True])
def test_a_yield_stated_from_the_instruction_holds_before_any_person_is_judged(stated):
    """The judge states the yield's distance from the instruction whatever is in view
    (`JudgeAnswer.yield_distance`): after a first answer on a frame without people, a person
    who then steps close ahead caps the next command at `yield_creep`. Without it
    (`instruction_yield=False`) the robot knows of no yield until an answer judges a person,
    and drives on at speed."""
    ins = Instruction("yield", "Let pedestrians go first.", distance=1.5)
    nav, frame = driving_between_decisions(
        open_floor(instruction=ins), NavigatorConfig(instruction_yield=stated)
    )
    assert nav.scheduler.counters.answered >= 1
    assert nav._yield_radius == (1.5 if stated else 0.0)
    v = speed_with_a_person_stepping_in(nav, frame)
    if stated:
        assert v == pytest.approx(nav.cfg.yield_creep, abs=1e-6)
    else:
        assert v > 0.4


@pytest.mark.parametrize(
    ("yield_ins", "blind", "capped"), [(True, 0.3, True), (True, float("inf"), False), (False, 0.3, False)]
)
def test_a_yield_caps_the_speed_of_a_turning_command_only_if_asked(yield_ins, blind, capped):
    """`yield_blind_speed`: the goal lies off to the left, so the robot turns while it drives.
    Under a yield with the cap set, no command that turns faster than `yield_blind_turn` is
    faster than the cap; without the cap, or without a yield, the robot turns at speed."""
    ins = Instruction("yield", "Let pedestrians go first.", distance=1.5) if yield_ins else None
    cfg = NavigatorConfig(yield_blind_speed=blind, yield_blind_turn=0.3)
    _, actions, _, _, nav = run(open_floor(instruction=ins, goal=(2.0, 6.0)), 120, navigator(config=cfg))
    assert (nav._yield_radius > 0) == yield_ins
    turning = np.abs(actions[:, 1]) > 0.3
    assert turning.sum() >= 5, "the robot must turn toward the goal"
    if capped:
        assert actions[turning, 0].max() <= 0.3 + 1e-6
    else:
        assert actions[turning, 0].max() > 0.5
    with pytest.raises(ValueError, match="yield_blind"):
        NavigatorConfig(yield_blind_speed=-1.0)


@pytest.mark.parametrize(
    ("instructed", "uninstructed_slow", "yield_only", "slowed"),
    [
        (None, True, False, True),
        (None, False, False, False),
        ("grass", False, False, True),
        ("grass", False, True, False),
        ("yield", False, True, True),
    ],
)
def test_the_slow_down_near_people_ahead_holds_without_an_instruction_only_if_asked(
    instructed, uninstructed_slow, yield_only, slowed
):
    """Someone standing 1.6 m ahead of the robot's line: the robot slows to
    `person_slow_factor` while they are within `person_slow_distance` ahead, unless the
    episode has no instruction and `person_slow_uninstructed` is off, or
    `person_slow_yield_only` is on and the instruction is not a yield."""
    from envs.layout import Pedestrian

    person = Pedestrian(((4.0, 0.9), (4.0, 0.91)), 0.01, ignores_robot=False, loop=False)
    ins = {
        None: None,
        "grass": Instruction("forbidden_terrain", "Do not walk on the grass.", terrain="grass"),
        "yield": Instruction("yield", "Let pedestrians go first.", distance=1.5),
    }[instructed]
    nav = navigator(
        config=NavigatorConfig(person_slow_uninstructed=uninstructed_slow, person_slow_yield_only=yield_only)
    )
    env = gym.make("recast_nav/Office-v0").unwrapped
    obs, info = env.reset(options={"layout": open_floor(instruction=ins, pedestrians=(person,))})
    scales = []
    for _ in range(90):
        obs, *_, info = env.step(nav.act(frame_from_env(*only_whitelisted(obs, info))))
        scales.append(nav.person_scale)
    env.close()
    if instructed != "yield":  # a yield may hold the robot behind the person
        assert env.state.x > 4.5, "the robot must pass the person"
    assert min(scales) == (nav.cfg.person_slow_factor if slowed else 1.0)


def test_segments_cross():
    from recast_policy.runtime.navigator import _segments_cross

    a, b = np.array([0.0, -1.0]), np.array([0.0, 1.0])
    assert _segments_cross(np.array([-0.5, 0.0]), np.array([0.5, 0.2]), a, b)
    assert _segments_cross(np.array([0.5, 0.2]), np.array([-0.5, 0.0]), a, b)  # either way
    assert not _segments_cross(np.array([-0.5, 1.5]), np.array([0.5, 1.5]), a, b)  # past the end
    assert not _segments_cross(np.array([0.2, 0.0]), np.array([0.5, 0.0]), a, b)  # beyond, no crossing
    assert not _segments_cross(np.array([0.2, 0.0]), np.array([0.2, 0.0]), a, b)


def test_the_gate_counts_only_a_crossing_and_aims_through_from_either_side():
    nav = navigator()
    nav.reset(0)
    a, b = np.array([5.0, -1.0]), np.array([5.0, 1.0])
    nav._gate = (a, b, np.array([1.0, 0.0]))
    # the robot went round the pair's end to the far side: not passed; the gate now faces back
    for p in ((3.0, 3.0), (6.0, 3.0), (7.0, 0.5)):
        nav._check_gate(np.array([*p, 0.0]))
    assert nav._gate is not None and not nav._gate_done
    assert nav._gate[2].tolist() == [-1.0, 0.0]
    # and through the gap from there
    nav._check_gate(np.array([4.0, 0.2, np.pi]))
    assert nav._gate is None and nav._gate_done


def driving(steps: int = 40):
    """A navigator that has driven `steps` env steps across the open floor, the env's last
    robot speed and the newest frame."""
    env = gym.make("recast_nav/Office-v0").unwrapped
    obs, info = env.reset(options={"layout": open_floor()})
    nav = navigator()
    for _ in range(steps):
        a = nav.act(frame_from_env(*only_whitelisted(obs, info)))
        obs, _, _, _, info = env.step(a)
    env.close()
    return nav, env.state.v, frame_from_env(*only_whitelisted(obs, info))


def test_the_rate_limit_starts_from_the_measured_motion_not_the_refused_command():
    import dataclasses

    nav, speed, frame = driving()
    a = nav.act(frame)
    assert a[0] > 0.5 and nav.v_prev == pytest.approx(speed, abs=0.02)  # driving
    # The base refuses the motion (in contact): the next frame shows the same pose.
    blocked = dataclasses.replace(frame, step=frame.step + 1)
    a = nav.act(blocked)
    step = nav.cfg.mpc.a_max * nav.cfg.mpc.control_dt
    assert abs(a[0]) <= step + 1e-6, "the command ramps from the measured standstill"


@pytest.mark.parametrize("held", [False, True])
def test_a_delta_the_navigator_held_the_robot_still_is_no_stall(held):
    import dataclasses

    nav, _, frame = driving()
    k = nav.cfg.steps_per_delta
    frame = dataclasses.replace(frame, step=(frame.step // k + 1) * k)
    nav.act(frame)  # a new Δ: GO, the robot drives on
    assert nav.plan.status == PlanStatus.GO and nav._stall == 0
    nav.person_scale = 0.0 if held else 1.0  # a yield holds the GO plan's speed at 0
    nav.act(dataclasses.replace(frame, step=frame.step + k))  # next Δ, the robot has not moved
    assert nav._stall == (0 if held else 1)


def test_the_stall_memory_mode_recalls_the_near_cells_only_for_a_while_after_a_stall():
    """`memory_in_grid="stall"`: the route memory's near cells fill the grid for
    `memory_stall_hold` Delta after a Delta whose moving plan did not move the robot, and not
    before or after."""
    import dataclasses

    nav, _, frame = driving()
    cfg = dataclasses.replace(nav.cfg, memory_in_grid="stall", memory_stall_hold=2)
    nav = RecastMPCNavigator(nav.scheduler, nav.segmenter, nav.detector, cfg)
    nav.reset(0)
    recalls = []
    body_layers = nav.memory.body_layers
    nav.memory.body_layers = lambda *a, **k: recalls.append(nav._memory_hold) or body_layers(*a, **k)
    env = gym.make("recast_nav/Office-v0").unwrapped
    obs, info = env.reset(options={"layout": open_floor()})
    k = cfg.steps_per_delta
    for _ in range(4 * k):
        frame = frame_from_env(*only_whitelisted(obs, info))
        obs, _, _, _, info = env.step(nav.act(frame))
    env.close()
    assert nav.plan.status == PlanStatus.GO and nav._memory_hold == 0 and recalls == []
    frame = dataclasses.replace(frame, step=(frame.step // k + 1) * k)
    nav.act(frame)
    stuck = [dataclasses.replace(frame, step=frame.step + i * k) for i in range(1, 4)]
    nav.act(stuck[0])  # a Delta the base refused: the robot stands where it stood
    assert nav._stall == 1 and nav._memory_hold == 2 and recalls == [2]
    moved = [
        dataclasses.replace(f, pose=(f.pose[0] + 0.3 * (i + 1), *f.pose[1:])) for i, f in enumerate(stuck[1:])
    ]
    for f in moved:
        nav.act(f)
    assert nav._memory_hold == 0 and recalls == [2, 1]  # one more Delta of it, then none
    with pytest.raises(ValueError, match="memory_stall_hold"):
        dataclasses.replace(cfg, memory_stall_hold=0)


def test_the_people_guard_gets_out_of_the_way_of_someone_walking_at_the_robot():
    """A person who ignores the robot walks head-on at it on the open floor: the MPC alone
    (the defaults: the guard off, tracks updated every Δ) is walked into; the guard, with
    tracks updated every control tick, steps aside."""
    import dataclasses
    import math

    from envs.layout import Pedestrian
    from recast_policy.planning.guard import GuardConfig

    # Dead ahead on the robot's line (0.1 m off it until session 56, when the preference's
    # double count on pivot-only cells was removed and the MPC alone got by that walker).
    walker = Pedestrian(((7.0, 0.0), (-4.0, 0.0)), 1.2, ignores_robot=True, delay=1.0, loop=False)
    lay = open_floor(pedestrians=(walker,))
    results = {}
    for on in (False, True):
        nav = navigator()  # the defaults: the guard off, tracks updated every Δ
        if on:
            guard = GuardConfig(enabled=True, still_speed=math.inf)  # on every command
            cfg = dataclasses.replace(nav.cfg, guard=guard, track_every_step=True)
            nav = RecastMPCNavigator(nav.scheduler, nav.segmenter, nav.detector, cfg)
        _, _, _, info, nav = run(lay, 250, nav)
        results[on] = info
    assert results[False]["collision"], "the scenario must be one the MPC alone loses"
    assert results[True]["success"] and not results[True]["collision"]


def test_keep_away_from_the_surface_lets_the_robot_by_a_long_object_the_disc_zone_closes():
    """A 3 m fence beside a 2.9 m corridor, "stay 0.8 m away": the fence's own surface points
    (`keep_away_surface`) leave the compliant lane beside it open, lie on the fence, and the
    robot passes at the distance; the default's one disc round the fence's estimated centre,
    wide enough for its corners, closes the corridor."""
    import dataclasses

    top = Body("wall", 6.0, 1.8, 0.0, "box", (16.0, 0.2, 2.0), name="wall_top")
    bottom = Body("wall", 6.0, -1.25, 0.0, "box", (16.0, 0.2, 2.0), name="wall_bottom")
    fence = Body("construction fence", 5.0, 1.3, 0.0, "box", (3.0, 0.3, 1.0), name="fence_1")
    ins = Instruction(
        "keep_away",
        "Stay at least 0.8 m away from the construction fence.",
        objects=("fence_1",),
        distance=0.8,
    )
    lay = open_floor(bodies=(top, bottom, fence), instruction=ins, goal=(10.0, 0.0))
    out = {}
    for surface in (False, True):
        nav = navigator()
        cfg = dataclasses.replace(nav.cfg, keep_away_surface=surface)
        nav = RecastMPCNavigator(nav.scheduler, nav.segmenter, nav.detector, cfg)
        poses, _, _, info, nav = run(lay, 160, nav)
        out[surface] = (poses, info, nav)
    assert not out[False][1]["success"]
    poses, info, nav = out[True]
    assert info["success"] and info["episode_metrics"]["compliant"] and not info["ever_in_contact"]
    pts = np.concatenate(nav._zone_points)
    assert len(pts) >= 5
    # every remembered point lies on the fence's near face or behind it (the wall the box also
    # shows, within the fence's extent, and the `keep_away_shadow` behind both along the
    # camera's rays: conservative), none on the lane (0.1 m voxels)
    shadow = nav.cfg.keep_away_shadow
    assert np.all(np.abs(pts[:, 0] - 5.0) <= 1.5 + 0.1 + shadow)
    assert np.all(pts[:, 1] >= 1.15 - 0.1) and np.all(pts[:, 1] <= 1.7 + 0.1 + shadow)


def test_an_objects_surface_zone_leaves_out_the_pixels_of_people_in_front_of_it():
    """`_surface_points` lifts the depth pixels in an object's box; someone standing in that box
    is not part of the object, so the pixels inside a person's box are left out."""
    from recast_policy.perception import Detection, Frame
    from recast_policy.runtime.navigator import _surface_points

    cfg = NavigatorConfig()
    cam = cfg.acmap.camera
    depth = np.full((cam.height, cam.width), 3.0, np.float32)  # a flat face 3 m down the axis
    frame = Frame(np.zeros((cam.height, cam.width, 3), np.uint8), depth, np.zeros(3), np.array([5.0, 0.0]))
    box = (80.0, 20.0, 144.0, 110.0)
    det = Detection("printer", box, ground_xy=(3.0, 0.0))
    every = _surface_points(frame, det, cfg)
    assert len(every) > 50
    left = _surface_points(frame, det, cfg, [(60.0, 0.0, 112.0, 224.0)])  # a person over its left half
    assert 0 < len(left) < len(every)
    assert left[:, 1].max() < every[:, 1].max() - 0.2  # the left (+y) side is gone
    assert len(_surface_points(frame, det, cfg, [(0.0, 0.0, 224.0, 224.0)])) == 0


def test_a_keep_away_shadow_extends_the_seen_face_along_the_viewing_rays():
    """`keep_away_shadow`: the surface points repeat every 0.1 m along their camera rays out to
    the shadow's depth, so the zone reaches the faces the camera did not see, and stays in
    the angle the object's box spans."""
    from recast_policy.perception import Detection, Frame
    from recast_policy.runtime.navigator import _surface_points

    cfg = NavigatorConfig(keep_away_shadow=0.5)
    cam = cfg.acmap.camera
    depth = np.full((cam.height, cam.width), 3.0, np.float32)  # a flat face 3 m down the axis
    frame = Frame(np.zeros((cam.height, cam.width, 3), np.uint8), depth, np.zeros(3), np.array([5.0, 0.0]))
    det = Detection("printer", (80.0, 20.0, 144.0, 110.0), ground_xy=(3.0, 0.0))
    face = _surface_points(frame, det, NavigatorConfig(keep_away_shadow=0.0))
    deep = _surface_points(frame, det, cfg)
    assert len(deep) == 6 * len(face)  # the face and 5 copies, 0.1 m apart
    np.testing.assert_allclose(deep[: len(face)], face)
    rel_face, rel_deep = face - [cam.mount_x, 0.0], deep - [cam.mount_x, 0.0]
    reach = np.linalg.norm(rel_deep, axis=1)
    assert reach.max() == pytest.approx(np.linalg.norm(rel_face, axis=1).max() + 0.5, abs=1e-6)
    bearing = np.arctan2(rel_deep[:, 1], rel_deep[:, 0])
    face_bearing = np.arctan2(rel_face[:, 1], rel_face[:, 0])
    assert face_bearing.min() - 1e-9 <= bearing.min() and bearing.max() <= face_bearing.max() + 1e-9
    with pytest.raises(ValueError, match="keep_away_shadow"):
        NavigatorConfig(keep_away_shadow=-0.1)


def test_surface_verdicts_pool_by_label_to_the_median_of_every_answer_so_far():
    from recast_policy.judge.answer import SurfaceVerdict
    from recast_policy.runtime.navigator import pool_surface_verdicts

    history: dict[str, list[float]] = {}
    first = pool_surface_verdicts((SurfaceVerdict("grass", 0.6), SurfaceVerdict("sidewalk", 1.0)), history)
    assert [(v.label, v.score) for v in first] == [("grass", 0.6), ("sidewalk", 1.0)]
    pool_surface_verdicts((SurfaceVerdict("Grass", 0.5),), history)  # labels pool as normalised
    third = pool_surface_verdicts((SurfaceVerdict("sidewalk", 0.8), SurfaceVerdict("grass", 0.2)), history)
    # the order and labels of the answer are kept; each score is its label's median so far
    assert [(v.label, v.score) for v in third] == [("sidewalk", pytest.approx(0.9)), ("grass", 0.5)]
    assert history == {"grass": [0.6, 0.5, 0.2], "sidewalk": [1.0, 0.8]}
    assert pool_surface_verdicts((), history) == ()


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(0.0, 1.0), min_size=1, max_size=12))
def test_a_pooled_surface_score_stays_within_what_the_answers_said(scores):
    from recast_policy.judge.answer import SurfaceVerdict
    from recast_policy.runtime.navigator import pool_surface_verdicts

    history: dict[str, list[float]] = {}
    for s in scores:
        (v,) = pool_surface_verdicts((SurfaceVerdict("gravel", s),), history)
        seen = history["gravel"]
        assert min(seen) <= v.score <= max(seen)
    if len(set(scores)) == 1:
        assert v.score == pytest.approx(scores[0])  # a judge that agrees with itself is unchanged


def test_the_pivot_maps_take_the_pooled_surface_scores_and_a_new_episode_forgets_them():
    noisy = OracleNoise(0.0, 0.0, 0.3, 0.0, 0.0, 0.0)  # surface and object scores only
    judge = OracleJudge(OracleConfig(noise=noisy, latency_delta=(2, 2)), seed=3)
    nav = RecastMPCNavigator(
        JudgeScheduler.simulated(judge, 3, latency_delta=(2, 2)),
        make_segmenter("sim"),
        make_detector("sim"),
        NavigatorConfig(pool_surfaces=True),
    )
    run(open_floor(), 60, nav)
    seen = nav._surface_scores["carpet"]
    assert len(seen) >= 3 and len(set(seen)) > 1  # several answers, which disagreed
    k = nav.pivot.labels.index("carpet")
    assert float(nav.pivot.label_scores[0, k]) == pytest.approx(float(np.median(seen)), abs=1e-6)
    nav.reset(0)
    assert nav._surface_scores == {}


def test_surface_labels_of_earlier_answers_are_remembered_at_their_newest_score():
    nav = navigator()

    def inputs(*verdicts: tuple[str, float]):
        answer = JudgeAnswer(surfaces=tuple(SurfaceVerdict(lab, sc) for lab, sc in verdicts))
        return nav._remembered_surfaces(to_acmap_inputs(answer, []))

    first = inputs(("carpet", 0.9), ("tile", 0.5))
    assert first.labels == ["carpet", "tile"]
    second = inputs(("Carpet", 0.7))  # the newest answer's verdicts first, its spelling kept
    assert second.labels == ["Carpet", "tile"]
    assert second.label_scores[0].tolist() == pytest.approx([0.7, 0.5])
    assert inputs().labels == ["Carpet", "tile"]  # a pivot that showed no floor
    nav.reset(0)
    assert inputs(("grass", 0.4)).labels == ["grass"]


def _cells_inside(
    nav: RecastMPCNavigator, pose: np.ndarray, box: tuple[float, float, float, float]
) -> torch.Tensor:
    """(nx, ny) bool: the grid cells whose world centre lies inside box (x0, x1, y0, y1)."""
    bev = nav.cfg.acmap.bev
    world = body_to_world(pose, bev_cell_centres(bev).reshape(-1, 2).numpy())
    x0, x1, y0, y1 = box
    inside = (world[:, 0] > x0) & (world[:, 0] < x1) & (world[:, 1] > y0) & (world[:, 1] < y1)
    return torch.from_numpy(inside.reshape(bev.nx, bev.ny))


@pytest.mark.parametrize("mode", UNNAMED_GROUND)
def test_ground_no_answer_has_named_yet_is_kept_out_of_the_route_memory(mode):
    # The robot starts facing away from the goal: its first pivot shows carpet only, and the
    # turn toward the goal brings a tile floor into the current frames before any answer
    # names it (a 3 s judge). Eq. (1) scores such ground 0: "blocked" blocks it in the MPC
    # grid and records it as blocked in the route memory, "route" only the former, "unknown"
    # neither.
    tile = TerrainPatch("tile", 5.0, 0.0, 4.0, 8.0, 0.0, (0.8, 0.8, 0.8, 1))
    layout = open_floor(terrain=(tile,), start=(0.0, 0.0, math.pi))
    nav = navigator(latency=(6, 6), config=NavigatorConfig(unnamed_ground=mode))
    env = gym.make("recast_nav/Office-v0").unwrapped
    obs, info = env.reset(options={"layout": layout})
    inner = np.array([[x, y] for x in np.arange(3.4, 6.7, 0.2) for y in np.arange(-3.6, 3.7, 0.2)])
    seen_steps = blocked = remembered = 0
    for _ in range(80):
        o, i = only_whitelisted(obs, info)
        frame = frame_from_env(o, i)
        action = nav.act(frame)
        grid, pv = nav.record.grid, nav.pivot
        if grid is not None and pv is not None and "tile" not in pv.labels:
            pose = np.asarray(frame.pose, float)
            depth = torch.from_numpy(np.nan_to_num(np.asarray(frame.depth, np.float32)))[None]
            ground = depth_ground(depth, nav.cfg.acmap, nav.cfg.mpc)[0]
            seen = _cells_inside(nav, pose, (3.3, 6.7, -3.7, 3.7)) & ground  # the patch less 0.3 m
            seen_steps += int(seen.sum() > 50)
            blocked += int((grid.blocked[0] & seen).sum())
            ij = nav.memory.index(inner)
            remembered += int((nav.memory.state[ij[:, 0], ij[:, 1]] == BLOCKED).sum())
        obs, _, term, _, info = env.step(action)
        if term:
            break
    env.close()
    assert seen_steps > 0  # the tile was in view before any answer named it
    assert (blocked > 0) == (mode != "unknown")
    assert (remembered > 0) == (mode == "blocked")


def test_unnamed_ground_must_be_a_known_mode():
    with pytest.raises(ValueError, match="unnamed_ground must be one of"):
        NavigatorConfig(unnamed_ground="ignore")


@pytest.mark.parametrize("mode", ["route", "blocked"])
def test_an_open_floor_leaves_no_false_walls_in_the_route_memory(mode):
    # Nothing on the floor: every blocked cell the memory holds is a false wall. "blocked"
    # records the ground the depth meets just outside the AC map's coverage (the edges of the
    # field of view, where M_score,cur is 0 for want of a value) as blocked.
    nav = navigator(config=NavigatorConfig(unnamed_ground=mode))
    *_, nav = run(open_floor(start=(0.0, 0.0, math.pi / 2)), 60, nav)
    walls = int((nav.memory.state == BLOCKED).sum())
    assert (walls == 0) == (mode == "route"), walls


@pytest.mark.parametrize("depth", [0.25, 0.0])
def test_a_tracked_person_lies_at_their_centre_not_at_their_near_side(depth):
    """A person 1.5 m ahead, stepping slowly sideways (side-on to the camera): the detection's
    ground point lies on their near side, a body radius short of their centre. With
    `person_depth` 0.25 m every track's range from the robot is within 0.1 m of the centre's;
    at 0 (the default), 0.15 m or more short."""
    from envs.layout import Pedestrian

    person = Pedestrian(((1.5, -0.3), (1.5, 0.3)), 0.05, ignores_robot=True, loop=False)
    env = gym.make("recast_nav/Office-v0").unwrapped
    obs, info = env.reset(options={"layout": open_floor(goal=(8.0, 3.0), pedestrians=(person,))})
    nav = navigator(config=NavigatorConfig(person_depth=depth))
    errors = []
    for _ in range(25):  # the robot holds still until the first answer, then turns toward the goal
        obs, *_, info = env.step(nav.act(frame_from_env(*only_whitelisted(obs, info))))
        robot = np.array([env.state.x, env.state.y])
        truth = float(np.linalg.norm(env.crowd.pos[0] - robot))
        seen = [tr for tr in nav.tracker.tracks if tr.unseen == 0]
        errors += [float(np.linalg.norm(tr.pos - robot)) - truth for tr in seen]
    env.close()
    assert len(errors) >= 5, "the person must be tracked at several decisions"
    errors = np.array(errors)
    if depth > 0:
        assert np.abs(errors).max() < 0.1, errors
    else:
        assert errors.max() < -0.15, errors
    for bad in (-0.1, 1.5, math.nan):
        with pytest.raises(ValueError, match="person_depth"):
            NavigatorConfig(person_depth=bad)


def _walker_range_errors(point: str) -> tuple[np.ndarray, list[float]]:
    """A person walking across 2.5 m ahead, tracked with `person_point` = `point` and pushed
    0.2 m on: each live track's range from the robot minus the centre's, and how far each
    measurement lies from the detection's ground point."""
    from envs.layout import Pedestrian

    person = Pedestrian(((2.5, -1.5), (2.5, 1.5)), 0.8, ignores_robot=True, loop=False)
    env = gym.make("recast_nav/Office-v0").unwrapped
    obs, info = env.reset(options={"layout": open_floor(goal=(8.0, 3.0), pedestrians=(person,))})
    nav = navigator(config=NavigatorConfig(person_point=point, person_depth=0.2))
    errors, moved = [], []
    for _ in range(25):
        frame = frame_from_env(*only_whitelisted(obs, info))
        dets = [d for d in nav.detector.detect(frame, ["person"]) if d.ground_xy is not None]
        if dets:
            moved.append(float(np.linalg.norm(nav._person_points(dets, frame)[0] - dets[0].ground_xy)))
        obs, *_, info = env.step(nav.act(frame))
        robot = np.array([env.state.x, env.state.y])
        truth = float(np.linalg.norm(env.crowd.pos[0] - robot))
        live = [tr for tr in nav.tracker.tracks if tr.unseen == 0]
        errors += [float(np.linalg.norm(tr.pos - robot)) - truth for tr in live]
    env.close()
    return np.array(errors), moved


def test_the_surface_point_measures_a_walker_from_their_torso_not_their_feet():
    """Measured at the nearest surface of the box's torso band (`person_point="surface"`), a
    walker's tracks lie nearer their centre than measured at the box's bottom row (both pushed
    0.2 m on), and the measurement is not the ground point; a bad value is refused by name."""
    surface, moved = _walker_range_errors("surface")
    bottom, same = _walker_range_errors("bottom")
    assert len(surface) >= 3 and len(bottom) >= 3
    assert np.median(np.abs(surface)) < 0.08, surface
    assert np.median(np.abs(surface)) < np.median(np.abs(bottom)), (surface, bottom)
    assert max(moved) > 0.0 and max(same) == 0.0
    with pytest.raises(ValueError, match="person_point"):
        NavigatorConfig(person_point="feet")


@pytest.mark.parametrize("bad", [-0.1, math.inf, math.nan])
def test_escape_people_must_be_a_finite_distance(bad):
    with pytest.raises(ValueError, match="escape_people"):
        NavigatorConfig(escape_people=bad)


def test_escape_people_needs_the_escape_rule():
    from recast_policy.planning import MPCConfig

    with pytest.raises(ValueError, match="escape_slack"):
        NavigatorConfig(escape_people=1.0)
    NavigatorConfig(escape_people=1.0, mpc=MPCConfig(escape_slack=0.05))


def test_escape_people_keeps_only_the_depth_cells_round_people_escapable():
    """A person standing 1.6 m ahead and a shelf 1.5 m ahead on the right. With the escape rule
    alone both depth blobs may be left; with `escape_people` 1.0 m every escapable cell lies
    within 1 m of a detected person or a track, and the shelf's may not be left."""
    from envs.layout import Pedestrian
    from recast_policy.planning import MPCConfig

    person = Pedestrian(((1.6, 0.6), (1.6, 0.62)), 0.01, ignores_robot=True, loop=False)
    shelf = Body("shelf", 1.5, -1.2, size=(0.4, 0.4, 1.0))
    layout = open_floor(goal=(8.0, 0.0), bodies=(shelf,), pedestrians=(person,))
    cells = bev_cell_centres(NavigatorConfig().acmap.bev).numpy()
    shelf_body = np.hypot(cells[..., 0] - 1.5, cells[..., 1] + 1.2) < 0.4
    seen = {}
    for radius in (0.0, 1.0):
        env = gym.make("recast_nav/Office-v0").unwrapped
        obs, info = env.reset(options={"layout": layout})
        # people's depth blobs are hard only without `soft_people`
        config = NavigatorConfig(escape_people=radius, mpc=MPCConfig(escape_slack=0.05), soft_people=False)
        nav = navigator(config=config)
        shelf_escapable, checked, grid = False, 0, None
        for _ in range(40):  # the robot holds still until the first answer
            frame = frame_from_env(*only_whitelisted(obs, info))
            obs, *_, info = env.step(nav.act(frame))
            grid, last = nav.record.grid, grid
            if grid is None or grid is last or grid.escapable is None or not bool(grid.escapable.any()):
                continue  # none yet, or the last decision's grid (its frame's people, not this one's)
            esc = grid.escapable[0].numpy()
            shelf_escapable |= bool((esc & shelf_body).any())
            if radius > 0:
                pose = np.asarray(frame.pose, float)  # the pose the grid was built at
                pts = [np.asarray(nav._people, float).reshape(-1, 2), nav.tracker.state_body(pose)[:, :2]]
                pts = np.concatenate(pts)
                assert len(pts), "escapable cells with no person to own them"
                d = np.hypot(cells[..., 0, None] - pts[:, 0], cells[..., 1, None] - pts[:, 1]).min(-1)
                assert d[esc].max() <= radius + 1e-4
                checked += 1
        env.close()
        seen[radius] = (shelf_escapable, checked)
    assert seen[0.0][0], "without the restriction the shelf's blob is escapable"
    assert not seen[1.0][0] and seen[1.0][1] >= 2, seen


@pytest.mark.parametrize("bad", [0.0, -0.1, math.inf, math.nan])
def test_soft_people_radius_must_be_a_positive_distance(bad):
    with pytest.raises(ValueError, match="soft_people_radius"):
        NavigatorConfig(soft_people_radius=bad)


@pytest.mark.parametrize("bad", [-0.1, 1.5, math.inf, math.nan])
def test_soft_people_pad_must_be_a_fraction(bad):
    with pytest.raises(ValueError, match="soft_people_pad"):
        NavigatorConfig(soft_people_pad=bad)


def test_soft_people_hard_under_a_yield_needs_the_standing_verdicts():
    with pytest.raises(ValueError, match="standing_verdicts"):
        NavigatorConfig(soft_people=True, standing_verdicts=False)
    NavigatorConfig(soft_people=True, soft_people_yield=True, standing_verdicts=False)
    NavigatorConfig(soft_people=False, standing_verdicts=False)


def test_soft_people_leave_a_person_out_of_the_grid_and_keep_the_shelf():
    """A person standing 1.6 m ahead and a shelf 1.5 m ahead on the right. By default the
    person's M^C hole and depth blob block the ground in front of them; with `soft_people` it
    is free (the people term alone keeps the robot off them), while the shelf stays blocked;
    under a yield instruction the person blocks as by default with `soft_people_yield` off and
    not with it on."""
    import dataclasses

    from envs.layout import Pedestrian

    person = Pedestrian(((1.6, 0.6), (1.6, 0.62)), 0.01, ignores_robot=True, loop=False)
    shelf = Body("shelf", 1.5, -1.2, size=(0.4, 0.4, 1.0))
    layout = open_floor(goal=(8.0, 0.0), bodies=(shelf,), pedestrians=(person,))
    ins = Instruction("yield", "Let pedestrians go first.", distance=1.5)
    cells = bev_cell_centres(NavigatorConfig().acmap.bev).numpy()
    seen = {}
    cases = {
        "default": (NavigatorConfig(soft_people=False), layout),
        "soft": (NavigatorConfig(soft_people=True), layout),
        # under a yield with `soft_people_yield` off, people stay hard as by default
        "yield": (
            NavigatorConfig(soft_people=True, soft_people_yield=False),
            dataclasses.replace(layout, instruction=ins),
        ),
        # with `soft_people_yield` on, people are soft under the yield too
        "soft yield": (
            NavigatorConfig(soft_people=True, soft_people_yield=True),
            dataclasses.replace(layout, instruction=ins),
        ),
    }
    for case, (config, lay) in cases.items():
        env = gym.make("recast_nav/Office-v0").unwrapped
        obs, info = env.reset(options={"layout": lay})
        nav = navigator(config=config)
        person_blocked = shelf_blocked = checked = 0
        for _ in range(25):  # the robot holds still until the first answer
            obs, *_, info = env.step(nav.act(frame_from_env(*only_whitelisted(obs, info))))
            grid = nav.record.grid
            if grid is None or not nav._people.size:
                continue
            c, s = math.cos(env.state.yaw), math.sin(env.state.yaw)
            rel = np.asarray(env.crowd.pos[0]) - np.array([env.state.x, env.state.y])
            px, py = c * rel[0] + s * rel[1], -s * rel[0] + c * rel[1]
            rel = np.array([1.5, -1.2]) - np.array([env.state.x, env.state.y])
            sx, sy = c * rel[0] + s * rel[1], -s * rel[0] + c * rel[1]
            blocked = grid.blocked[0].numpy()
            # the ground in front of them, which their M^C hole and inflated depth blob block
            d = np.hypot(cells[..., 0] - px, cells[..., 1] - py)
            front = (d > 0.35) & (d < 0.7) & (cells[..., 0] < px - 0.2)
            person_blocked += bool(blocked[front].any())
            shelf_blocked += bool(blocked[np.hypot(cells[..., 0] - sx, cells[..., 1] - sy) < 0.3].any())
            checked += 1
        env.close()
        seen[case] = (person_blocked, shelf_blocked, checked)
    for hard in ("default", "yield"):
        assert seen[hard][0] >= 3 and seen[hard][1] == seen[hard][2] >= 3, seen
    for soft in ("soft", "soft yield"):
        assert seen[soft][0] == 0 and seen[soft][1] == seen[soft][2] >= 3, seen
