"""The reactive people guard (`recast_policy.planning.guard`)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from recast_policy.planning import MPCConfig
from recast_policy.planning.guard import (
    GuardConfig,
    blocked_hits,
    guard_command,
    intrusion_cost,
    rollout_commands,
)

CFG = MPCConfig()
GUARD = GuardConfig(enabled=True)
OFFSETS = tuple(CFG.footprint_offsets)


def guard(nominal, people, v0=0.0, w0=0.0, **kw):
    return guard_command(
        nominal,
        v0,
        w0,
        np.asarray(people, float),
        kw.pop("cfg", GUARD),
        dt=0.1,
        a_max=CFG.a_max,
        alpha_max=CFG.alpha_max,
        v_limits=(-0.3, CFG.v_max),
        w_max=CFG.w_max,
        offsets=OFFSETS,
        footprint_radius=CFG.footprint_radius,
        person_radius=CFG.person_radius,
        **kw,
    )


def min_gap(command, person, v0=0.0, w0=0.0) -> float:
    """Smallest footprint-to-person gap over the guard's horizon if `command` is held."""
    states = rollout_commands(np.array([command]), v0, w0, 0.1, 30, 15, CFG.a_max, CFG.alpha_max)[0]
    t = 0.1 * np.arange(1, 31)
    p = person[:2] + person[2:] * t[:, None]
    fx = states[:, 0, None] + np.array(OFFSETS) * np.cos(states[:, 2, None])
    fy = states[:, 1, None] + np.array(OFFSETS) * np.sin(states[:, 2, None])
    d = np.hypot(fx - p[:, 0, None], fy - p[:, 1, None]).min()
    return float(d - CFG.footprint_radius - CFG.person_radius)


def test_rollouts_hold_then_brake_under_the_acceleration_limits():
    s = rollout_commands(np.array([[1.0, 0.0], [0.0, 1.0]]), 0.0, 0.0, 0.1, 30, 15, 1.5, 3.0)
    assert s.shape == (2, 30, 3)
    step = np.hypot(*np.diff(s[0, :, :2], axis=0).T) / 0.1
    assert np.all(np.abs(np.diff(step)) <= 1.5 * 0.1 + 1e-9)  # a_max
    assert step.max() == pytest.approx(1.0)
    assert step[-1] == pytest.approx(0.0, abs=1e-9)  # stopped after the hold
    assert np.abs(s[1, :, :2]).max() < 1e-12  # turning on the spot stays put
    assert s[1, -1, 2] > 1.0


def test_no_person_near_the_commands_passes_through():
    res = guard((0.5, 0.2), [[6.0, 4.0, 0.0, 0.0]])
    assert not res.intervened and (res.v, res.w) == (0.5, 0.2)
    assert guard((0.5, 0.2), np.zeros((0, 4))).intrusion_nominal == 0.0


def test_a_person_walking_at_a_robot_standing_still_makes_it_get_out_of_the_way():
    person = np.array([3.0, 0.0, -1.2, 0.0])  # head-on, ignoring the robot
    assert min_gap((0.0, 0.0), person) < 0.2  # standing still: walked into
    res = guard((0.0, 0.0), [person])
    assert res.intervened and res.intrusion < res.intrusion_nominal
    # the first tick of the escape is reachable from a standstill
    assert abs(res.v) <= CFG.a_max * 0.1 + 1e-9 and abs(res.w) <= CFG.alpha_max * 0.1 + 1e-9


def test_a_person_crossing_ahead_stops_a_robot_driving_into_their_way():
    person = np.array([1.6, 2.0, 0.0, -1.2])  # crossing from the left, in 1.7 s at x = 1.6
    # By default the guard leaves a moving robot to the MPC ...
    assert not guard((1.0, 0.0), [person], v0=1.0).intervened
    # ... and on every command it brakes.
    res = guard((1.0, 0.0), [person], v0=1.0, cfg=GuardConfig(enabled=True, still_speed=np.inf))
    assert res.intervened and res.v < 1.0


def test_the_escape_never_drives_onto_more_blocked_cells_than_standing_still():
    # A wall 0.6 m to the robot's right and ahead of it, a person walking at it from the front
    # left: turning right or driving ahead would meet the wall.
    nx, ny, res_m, x0, y0 = 120, 100, 0.05, -2.0, -2.5
    blocked = np.zeros((nx, ny), bool)
    xs = x0 + (np.arange(nx) + 0.5) * res_m
    ys = y0 + (np.arange(ny) + 0.5) * res_m
    blocked[:, ys < -0.55] = True  # the wall on the right
    blocked[xs > 0.9, :] = True  # and ahead
    person = np.array([2.5, 0.8, -1.2, -0.3])
    kw = dict(blocked=blocked, pose_grid_cur=np.zeros(3), grid_origin=(x0, y0), resolution=res_m)
    res = guard((0.0, 0.0), [person], **kw)
    assert res.intervened
    held = rollout_commands(np.array([[res.v, res.w]]), 0.0, 0.0, 0.1, 30, 15, CFG.a_max, CFG.alpha_max)
    still = rollout_commands(np.zeros((1, 2)), 0.0, 0.0, 0.1, 30, 15, CFG.a_max, CFG.alpha_max)
    hits = blocked_hits(held, blocked, np.zeros(3), x0, y0, res_m, OFFSETS)
    assert hits[0] <= blocked_hits(still, blocked, np.zeros(3), x0, y0, res_m, OFFSETS)[0]


def test_blocked_hits_follow_the_pose_in_the_grid_frame():
    blocked = np.zeros((40, 40), bool)
    blocked[30:, :] = True  # x >= 1.0 in a grid with x_min -0.5, 0.05 m cells
    here = np.zeros((1, 1, 3))
    assert blocked_hits(here, blocked, np.zeros(3), -0.5, -1.0, 0.05, (0.0,))[0] == 0
    moved = np.array([1.2, 0.0, 0.0])  # the robot is now 1.2 m ahead of the grid's origin
    assert blocked_hits(here, blocked, moved, -0.5, -1.0, 0.05, (0.0,))[0] == 1
    far = np.array([9.0, 0.0, 0.0])  # outside the grid: free
    assert blocked_hits(here, blocked, far, -0.5, -1.0, 0.05, (0.0,))[0] == 0


@settings(max_examples=40, deadline=None)
@given(
    x=st.floats(-4, 4),
    y=st.floats(-4, 4),
    vx=st.floats(-1.5, 1.5),
    vy=st.floats(-1.5, 1.5),
    margin=st.floats(0.0, 0.5),
)
def test_intrusion_is_nonnegative_and_grows_with_the_margin(x, y, vx, vy, margin):
    states = rollout_commands(np.array([[0.0, 0.0], [0.6, 0.5]]), 0.0, 0.0, 0.1, 20, 10, 1.5, 3.0)
    people = np.array([[x, y, vx, vy]])
    a = intrusion_cost(states, people, 0.1, OFFSETS, 0.25, 0.25, margin, 1.5)
    b = intrusion_cost(states, people, 0.1, OFFSETS, 0.25, 0.25, margin + 0.1, 1.5)
    assert np.all(a >= 0) and np.all(b >= a - 1e-12)
    # with no margin a person whose every prediction stays 2 m clear costs nothing
    far = np.array([[x + 20.0, y, 0.0, 0.0]])
    assert np.all(intrusion_cost(states, far, 0.1, OFFSETS, 0.25, 0.25, margin, 1.5) == 0)


@pytest.mark.parametrize(
    "kw, name",
    [
        ({"horizon": 0.0}, "horizon"),
        ({"hold": 5.0}, "hold"),
        ({"margin": -0.1}, "margin"),
        ({"decay": 0.0}, "decay"),
        ({"speeds": ()}, "speeds"),
        ({"person_clear": -1.0}, "person_clear"),
    ],
)
def test_bad_guard_settings_name_the_field(kw, name):
    with pytest.raises(ValueError, match=name):
        GuardConfig(**kw)


def test_a_disabled_guard_or_bad_people_shape():
    person = [[1.5, 0.0, -1.0, 0.0]]
    assert not guard((0.0, 0.0), person, cfg=GuardConfig()).intervened  # off by default
    with pytest.raises(ValueError, match="people"):
        guard((0.0, 0.0), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="people"):
        guard((0.0, 0.0), [[np.nan, 0.0, 0.0, 0.0]])
