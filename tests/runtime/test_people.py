"""Person tracking and the MPC's predicted-people term."""

import math

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from recast_policy.acmap import ACMapConfig, ground_coverage
from recast_policy.planning import MPCConfig, MPPIPlanner, build_cost_grid
from recast_policy.runtime.people import PersonTracker, TrackerConfig, person_centres

ACM = ACMapConfig.preset("sim")
CFG = MPCConfig()


def test_tracker_estimates_velocity_and_keeps_identities():
    tr = PersonTracker()
    v_a, v_b = np.array([1.0, 0.0]), np.array([0.0, -0.8])
    for k in range(6):
        t = 0.5 * k
        pts = np.array([[0.0, 0.0] + v_a * t, [3.0, 2.0] + v_b * t])
        tr.update(pts[::-1] if k % 2 else pts, t)  # detection order must not matter
    assert len(tr.tracks) == 2
    vel = sorted(tuple(np.round(t.vel, 1)) for t in tr.tracks)
    assert np.allclose(vel, sorted([tuple(v_a), tuple(v_b)]), atol=0.15)


def test_tracker_drops_unseen_tracks_and_clamps_speed():
    tr = PersonTracker(TrackerConfig(max_unseen=1.0, max_speed=2.0, gate=5.0))
    tr.update(np.array([[0.0, 0.0]]), 0.0)
    tr.update(np.array([[4.0, 0.0]]), 0.5)  # 8 m/s: a mismatch, not a sprint
    assert float(np.linalg.norm(tr.tracks[0].vel)) <= 2.0 + 1e-9
    for k in range(3):
        tr.update(np.zeros((0, 2)), 1.0 + 0.5 * k)
    assert tr.tracks == []
    tr.update(np.array([[np.nan, 1.0]]), 3.0)  # a broken ground point is ignored
    assert tr.tracks == []


def test_a_track_out_of_the_view_survives_longer_than_one_unseen_inside_it():
    """`max_unseen_hidden`: a person who walks out of the camera's view beside the robot is
    predicted on for that long; one that is no longer detected in view goes after
    `max_unseen`, as before; without a view every track counts as in view."""
    cfg = TrackerConfig(max_unseen=1.0, max_unseen_hidden=3.0)
    view = (np.array([0.0, 0.0, 0.0]), math.radians(45.0))  # camera at the origin, facing +x
    out = PersonTracker(cfg)  # walking past the robot's left side, out of the 90° view
    inside = PersonTracker(cfg)  # 3 m ahead, then no longer detected
    unviewed = PersonTracker(cfg)
    for k in range(3):
        t = 0.5 * k
        out.update(np.array([[1.0 - 0.5 * t, 0.5 + t]]), t, view=view)
        inside.update(np.array([[3.0, 0.0]]), t, view=view)
        unviewed.update(np.array([[1.0 - 0.5 * t, 0.5 + t]]), t)
    for k in range(1, 5):  # unseen for 0.5 .. 2.0 s
        t = 1.0 + 0.5 * k
        for tr, v in ((out, view), (inside, view), (unviewed, None)):
            tr.update(np.zeros((0, 2)), t, view=v)
    assert len(out.tracks) == 1 and out.tracks[0].unseen == pytest.approx(2.0)
    assert out.tracks[0].pos[1] > 2.5  # predicted on, beside and behind the robot
    assert inside.tracks == [] and unviewed.tracks == []
    for k in range(5, 8):  # and gone once unseen for more than 3 s
        out.update(np.zeros((0, 2)), 1.0 + 0.5 * k, view=view)
    assert out.tracks == []
    for bad in (-0.5, math.nan, math.inf):
        with pytest.raises(ValueError, match="max_unseen_hidden"):
            TrackerConfig(max_unseen_hidden=bad)
    # never shorter than `max_unseen` (raising that alone raises both)
    longer = PersonTracker(TrackerConfig(max_unseen=2.5, max_unseen_hidden=1.0))
    longer.update(np.array([[1.0, 0.5]]), 0.0, view=view)
    longer.update(np.array([[0.5, 1.5]]), 1.0, view=view)
    longer.update(np.zeros((0, 2)), 3.0, view=view)  # out of view, unseen 2 s
    assert len(longer.tracks) == 1


def test_tracks_of_one_person_merge_and_updates_at_any_rate_give_the_same_velocity():
    tr = PersonTracker(TrackerConfig(merge_distance=0.45))
    tr.update(np.array([[2.0, 0.0]]), 0.0)
    tr.update(np.array([[2.1, 0.0], [2.4, 0.1]]), 0.1)  # a split box: one person, not two
    assert len(tr.tracks) == 1
    tr.update(np.array([[2.2, 0.0], [3.2, 0.0]]), 0.2)  # two people 1 m apart stay two
    assert len(tr.tracks) == 2
    # A person walking at 1 m/s: ten updates a second or two give the same estimate.
    est = []
    for dt in (0.1, 0.5):
        tr = PersonTracker()
        for k in range(round(3.0 / dt) + 1):
            tr.update(np.array([[dt * k, 0.0]]), dt * k)
        est.append(float(tr.tracks[0].vel[0]))
    assert est[0] == pytest.approx(1.0, abs=0.05) and est[1] == pytest.approx(1.0, abs=0.05)


def test_state_body_predicts_to_a_later_time():
    tr = PersonTracker()
    for k in range(6):
        tr.update(np.array([[0.5 * k, 0.0]]), 0.5 * k)  # 1 m/s along +x
    now = tr.state_body(np.zeros(3))[0]
    later = tr.state_body(np.zeros(3), t=2.5 + 1.0)[0]
    assert later[0] - now[0] == pytest.approx(now[2] * 1.0)


def test_state_body_rotates_into_the_robot_frame():
    tr = PersonTracker()
    tr.update(np.array([[1.0, 2.0]]), 0.0)
    tr.update(np.array([[1.0, 2.5]]), 0.5)  # walking +y at 1 m/s (smoothed)
    s = tr.state_body(np.array([1.0, 0.0, math.pi / 2]))  # robot faces +y
    assert s.shape == (1, 4)
    assert s[0, 0] == pytest.approx(2.5) and s[0, 1] == pytest.approx(0.0, abs=1e-9)
    # moving away along the robot's x (a first estimate is damped)
    assert s[0, 2] > 0.2 and abs(s[0, 3]) < 1e-9


def free_grid():
    bev = ACM.bev
    cov = ground_coverage(ACM.camera, bev)
    return build_cost_grid(torch.ones(1, bev.nx, bev.ny) * cov, cov, ACM, CFG)


def min_gap(plan_xy: torch.Tensor, person: np.ndarray) -> float:
    t = (torch.arange(plan_xy.shape[0]) + 1) * CFG.dt
    p = torch.tensor(person[:2])[None] + torch.tensor(person[2:])[None] * t[:, None]
    return float(torch.linalg.norm(plan_xy - p.float(), dim=-1).min()) - 0.5


def test_mpc_steps_out_of_the_way_of_a_person_walking_at_it():
    grid = free_grid()
    person = np.array([3.5, 0.0, -1.2, 0.0])  # head-on, 1.2 m/s, ignoring the robot
    blind = MPPIPlanner(CFG).solve(grid, (8.0, 0.0))
    seen = MPPIPlanner(CFG).solve(grid, (8.0, 0.0), people=person[None])
    assert min_gap(blind.path, person) < 0.2  # straight at them
    assert min_gap(seen.path, person) > CFG.people_hard  # it gives way
    assert (
        seen.terms["people"]
        < MPPIPlanner(CFG).evaluate(blind.controls[None], grid, (8.0, 0.0), 0.0, 0.0, people=person[None])[3][
            "people"
        ][0]
    )


def test_people_input_is_checked():
    grid = free_grid()
    with pytest.raises(ValueError, match="people"):
        MPPIPlanner(CFG).solve(grid, (5.0, 0.0), people=np.zeros((2, 3)))
    with pytest.raises(ValueError, match="people"):
        MPPIPlanner(CFG).solve(grid, (5.0, 0.0), people=np.array([[1.0, np.nan, 0.0, 0.0]]))
    sol = MPPIPlanner(CFG).solve(grid, (5.0, 0.0), people=np.zeros((0, 4)))
    assert sol.feasible and sol.terms["people"] == 0.0


def test_person_centres_push_ground_points_on_along_the_camera_ray():
    g = np.array([[2.3, 0.0], [1.3, 1.0], [0.3, 0.0], [np.nan, 1.0], [np.inf, 0.0]])
    out = person_centres(g, camera_x=0.3, depth=0.25)
    np.testing.assert_allclose(out[0], [2.55, 0.0])  # straight ahead: 0.25 m farther
    ray = g[1] - [0.3, 0.0]
    np.testing.assert_allclose(out[1], g[1] + 0.25 * ray / np.linalg.norm(ray))
    np.testing.assert_allclose(out[2], g[2])  # at the camera: no direction, unchanged
    np.testing.assert_array_equal(out[3:], g[3:])  # not finite: as they came
    np.testing.assert_array_equal(person_centres(g, 0.3, 0.0), g)  # depth 0: unchanged
    assert person_centres(np.zeros((0, 2)), 0.3, 0.25).shape == (0, 2)


@given(
    st.lists(st.tuples(st.floats(-8, 8), st.floats(-8, 8)), min_size=1, max_size=8),
    st.floats(0.0, 1.0),
    st.floats(-0.5, 0.5),
)
@settings(max_examples=60, deadline=None)
def test_person_centres_keep_the_bearing_and_add_the_depth(points, depth, camera_x):
    g = np.array(points, float)
    out = person_centres(g, camera_x, depth)
    cam = np.array([camera_x, 0.0])
    r0, r1 = np.linalg.norm(g - cam, axis=1), np.linalg.norm(out - cam, axis=1)
    far = r0 > 1e-6
    np.testing.assert_allclose(r1[far], r0[far] + depth, atol=1e-9)
    cross = (g - cam)[:, 0] * (out - cam)[:, 1] - (g - cam)[:, 1] * (out - cam)[:, 0]
    np.testing.assert_allclose(cross[far], 0.0, atol=1e-6)  # same ray


def test_person_centres_input_is_checked():
    with pytest.raises(ValueError, match="ground_xy"):
        person_centres(np.zeros((3, 3)), 0.3, 0.25)
    for bad in (-0.1, math.nan, math.inf):
        with pytest.raises(ValueError, match="depth"):
            person_centres(np.zeros((1, 2)), 0.3, bad)


def test_traffic_marks_where_people_walk_and_fades():
    from recast_policy.runtime.people import TrafficConfig, TrafficMemory

    cfg = TrafficConfig(resolution=0.2, size=20.0, radius=0.45, min_speed=0.2, decay=10.0, saturation=0.5)
    mem = TrafficMemory(cfg)
    assert mem.traffic_at(np.zeros((1, 2)))[0] == 0.0  # before any update
    with pytest.raises(RuntimeError, match=r"TrafficMemory\.index called before the first update"):
        mem.index(np.zeros((1, 2)))
    walker = lambda x: np.array([[x, 2.1, 1.0, 0.0]])  # noqa: E731  (y = 2.1: a cell centre)
    stander = np.array([[0.1, -1.9, 0.05, 0.0]])
    for k in range(11):  # 5 s at 0.5 s: the walker goes from x = 0 to 5
        mem.update(np.vstack([walker(0.5 * k), stander]), 0.5 * k, anchor=np.zeros(2))
    # on the walked line, 0.4 m beside it (within the radius), 0.6 m beside it, where one
    # stood, behind the walker's start, off the grid
    pts = [[2.1, 2.1], [2.1, 2.5], [2.1, 2.7], [0.1, -1.9], [-1.5, 2.1], [50.0, 0.0]]
    lane = mem.traffic_at(np.array(pts))
    assert lane[0] > 0.6 and lane[1] > 0.3
    assert lane[2] == lane[3] == lane[4] == lane[5] == 0.0
    before = mem.heat.copy()
    mem.update(np.zeros((0, 4)), 5.0 + cfg.decay, anchor=np.zeros(2))
    np.testing.assert_allclose(mem.heat, before * np.exp(-1.0), rtol=1e-5)  # one decay time later
    mem.reset()
    assert mem.origin is None and float(mem.heat.sum()) == 0.0


def test_traffic_config_refuses_bad_values():
    from recast_policy.runtime.people import TrafficConfig

    for bad in ({"resolution": 0.0}, {"decay": float("nan")}, {"min_speed": -1.0}, {"radius": float("inf")}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            TrafficConfig(**bad)
