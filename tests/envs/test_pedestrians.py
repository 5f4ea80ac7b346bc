import dataclasses
import math

import numpy as np

from envs.layout import Body, Pedestrian, SceneLayout
from envs.pedestrians import PEDESTRIAN_RADIUS, Crowd


def corridor() -> SceneLayout:
    walls = (
        Body("wall", 5.0, 1.5, 0.0, "box", (12.0, 0.2, 2.0)),
        Body("wall", 5.0, -1.5, 0.0, "box", (12.0, 0.2, 2.0)),
    )
    people = (
        Pedestrian(((0.0, 0.3), (10.0, 0.3)), 1.2, False),
        Pedestrian(((10.0, -0.2), (0.0, -0.2)), 1.0, True),
    )
    return SceneLayout(
        "hospital", (-1, 11, -2, 2), "tile", (1, 1, 1, 1), walls, (), people, (0, 0, 0), (10, 0)
    )


def test_people_walk_their_routes_past_each_other_without_entering_walls():
    lay = corridor()
    crowd = Crowd(lay.pedestrians, lay.footprints())
    fp = lay.footprints()
    min_gap = np.inf
    for _ in range(120):
        crowd.step(0.1, np.array([-50.0, 0.0]), np.zeros(2))
        assert (fp.sdf(crowd.pos) > 0.0).all()
        min_gap = min(min_gap, float(np.linalg.norm(crowd.pos[0] - crowd.pos[1])) - 2 * PEDESTRIAN_RADIUS)
    assert min_gap > 0.0  # they passed without overlapping
    assert crowd.pos[0, 0] > 5.0 or crowd.direction[0] == -1  # made progress along the route


def test_robot_is_avoided_only_by_people_who_see_it():
    lay = corridor()
    robot = np.array([5.0, 0.0])
    crowd = Crowd(lay.pedestrians, lay.footprints())
    closest = np.full(2, np.inf)
    for _ in range(100):
        crowd.step(0.1, robot, np.zeros(2))
        closest = np.minimum(closest, np.linalg.norm(crowd.pos - robot, axis=1))
    assert closest[0] > closest[1]  # the one who sees the robot keeps farther away


def test_prediction_is_exact_for_people_ignoring_a_still_robot():
    lay = corridor()
    crowd = Crowd(lay.pedestrians, lay.footprints())
    robot = np.array([-50.0, 0.0])
    pred = crowd.predict(15, 0.1, robot)
    for k in range(15):
        crowd.step(0.1, robot, np.zeros(2))
        assert np.allclose(pred[k], crowd.pos)


def test_people_who_see_the_robot_keep_clear_of_its_whole_footprint():
    from envs.robot import FOOTPRINT_RADIUS, footprint_centres

    # Head-on at the robot's nose (its footprint reaches 0.45 m ahead of its centre) and
    # side-on at its flank: the person who sees it keeps out of the metric's 0.2 m margin.
    for yaw in (math.pi, math.pi / 2):
        people = (Pedestrian(((0.0, 0.0), (10.0, 0.0)), 1.3, ignores_robot=False),)
        lay = dataclasses.replace(corridor(), pedestrians=people)
        crowd = Crowd(lay.pedestrians, lay.footprints())
        robot = np.array([5.0, 0.3])
        discs = footprint_centres(robot[0], robot[1], yaw)
        gap = np.inf
        for _ in range(120):
            crowd.step(0.1, robot, np.zeros(2), yaw)
            d = np.linalg.norm(discs - crowd.pos[0], axis=1).min() - FOOTPRINT_RADIUS - PEDESTRIAN_RADIUS
            gap = min(gap, float(d))
        assert gap > 0.2, (yaw, gap)


def test_a_delayed_person_does_not_appear_on_top_of_the_robot():
    people = (Pedestrian(((5.0, 0.0), (9.0, 0.0)), 1.0, ignores_robot=True, delay=0.5),)
    lay = dataclasses.replace(corridor(), pedestrians=people)
    crowd = Crowd(lay.pedestrians, lay.footprints())
    assert not crowd.started[0]
    for _ in range(20):  # the robot stands on the spawn point past the delay
        crowd.step(0.1, np.array([5.3, 0.0]), np.zeros(2), 0.0)
    assert not crowd.started[0] and np.allclose(crowd.pos[0], (5.0, 0.0))
    crowd.step(0.1, np.array([1.0, 0.0]), np.zeros(2), 0.0)  # the robot has moved away
    assert crowd.started[0]


def _walker_and_waiting(delay: float) -> tuple[Pedestrian, ...]:
    # a walker along y = 0 and a person who appears at (5, 0.3), on the walker's line, after `delay`
    return (
        Pedestrian(((0.0, 0.0), (10.0, 0.0)), 1.0, True, loop=False),
        Pedestrian(((5.0, 0.3), (5.0, 3.0)), 1.0, True, delay=delay, loop=False),
    )


def test_revision_1_people_not_yet_there_push_nobody_and_revision_0_keeps_the_frozen_defect():
    from envs.geometry import Footprints
    from envs.pedestrians import SocialForceParams

    far = np.array([-50.0, 0.0])
    alone = Crowd(_walker_and_waiting(0.0)[:1], Footprints.empty())
    for _ in range(60):
        alone.step(0.1, far, np.zeros(2))
    runs = {}
    for rev in (0, 1):
        crowd = Crowd(_walker_and_waiting(100.0), Footprints.empty(), SocialForceParams(revision=rev))
        for _ in range(60):
            crowd.step(0.1, far, np.zeros(2))
        assert not crowd.started[1]  # still waiting, invisible
        runs[rev] = crowd.pos[0].copy()
    assert np.allclose(runs[1], alone.pos[0])  # the waiting person is not there for anyone
    assert abs(runs[0][1] - alone.pos[0][1]) > 0.05  # the frozen dynamics: pushed off its line


def test_revision_1_a_delayed_person_waits_until_nobody_stands_on_its_spawn():
    from envs.geometry import Footprints
    from envs.pedestrians import SocialForceParams

    specs = (
        Pedestrian(((5.0, 0.0),), 1.0, True),  # stands on the spawn for good (a one-point route)
        Pedestrian(((5.0, 0.2), (5.0, 3.0)), 1.0, True, delay=0.5, loop=False),
    )
    for rev, appears in ((0, True), (1, False)):
        crowd = Crowd(specs, Footprints.empty(), SocialForceParams(revision=rev))
        for _ in range(20):
            crowd.step(0.1, np.array([-50.0, 0.0]), np.zeros(2))
        assert bool(crowd.started[1]) is appears
    free = Crowd(specs[1:], Footprints.empty(), SocialForceParams(revision=1))
    for _ in range(20):
        free.step(0.1, np.array([-50.0, 0.0]), np.zeros(2))
    assert free.started[0]  # with nobody on the spawn it appears at its delay


def test_a_bad_revision_is_refused():
    import pytest

    from envs.pedestrians import SocialForceParams

    with pytest.raises(ValueError, match="revision must be 0 or 1"):
        SocialForceParams(revision=2)


def test_revision_1_two_people_due_together_on_one_spot_appear_one_after_the_other():
    from envs.geometry import Footprints
    from envs.pedestrians import SocialForceParams

    specs = tuple(Pedestrian(((5.0, 0.0), (5.0, 5.0)), 1.0, True, delay=0.25, loop=False) for _ in range(2))
    crowd = Crowd(specs, Footprints.empty(), SocialForceParams(revision=1))
    started = []
    for _ in range(20):
        crowd.step(0.1, np.array([-50.0, 0.0]), np.zeros(2))
        started.append(crowd.started.copy())
    first = next(k for k, s in enumerate(started) if s.any())
    assert started[first].tolist() == [True, False]  # the first in index order, alone
    assert started[-1].all()  # the second once the first has walked off the spot
    assert np.linalg.norm(crowd.pos[0] - crowd.pos[1]) > 2 * PEDESTRIAN_RADIUS
