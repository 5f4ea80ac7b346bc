import numpy as np
import pytest

from envs.layout import Body, Instruction, SceneLayout, TerrainPatch
from envs.metrics import EpisodeMonitor, crosses
from envs.robot import RobotState


def layout(instruction=None, bodies=(), terrain=()):
    return SceneLayout(
        "outdoor",
        (-1.0, 12.0, -5.0, 5.0),
        "grass",
        (0.3, 0.6, 0.3, 1),
        tuple(bodies),
        tuple(terrain),
        (),
        (0.0, 0.0, 0.0),
        (10.0, 0.0),
        instruction,
    )


def drive(mon, xs, ys=None, people=None, v=0.5):
    ys = np.zeros_like(xs) if ys is None else ys
    for k, (x, y) in enumerate(zip(xs, ys, strict=True)):
        p = np.zeros((0, 2)) if people is None else people(k)
        mon.update(RobotState(float(x), float(y), 0.0, v=v), p, 0.1)


def test_segment_crossing():
    assert crosses(np.array([0, -1]), np.array([0, 1]), np.array([-1, 0]), np.array([1, 0]))
    assert not crosses(np.array([0, 1]), np.array([0, 2]), np.array([-1, 0]), np.array([1, 0]))


def test_a_person_walking_into_a_stopped_robot_is_a_collision():
    mon = EpisodeMonitor(layout())
    drive(mon, np.zeros(10), people=lambda k: np.array([[2.0 - 0.15 * k, 0.0]]), v=0.0)
    rec = mon.summary(RobotState(0, 0, 0), success=False)
    assert rec["collision"] and rec["collisions"][0]["kind"] == "person"
    assert rec["min_person_dist"] < 0.2


def test_exposure_counts_the_seconds_a_person_is_within_the_gap_of_the_footprint():
    # a person standing still 1.2 m ahead of the centre: gap 1.2 - 0.2 - 0.25 - 0.25 = 0.5,
    # at the edge; 1.1 m ahead: gap 0.4 (inside), for 10 steps of 0.1 s
    far, near = EpisodeMonitor(layout()), EpisodeMonitor(layout())
    drive(far, np.zeros(10), people=lambda k: np.array([[1.21, 0.0]]), v=0.0)
    drive(near, np.zeros(10), people=lambda k: np.array([[1.1, 0.0]]), v=0.0)
    assert far.summary(RobotState(0, 0, 0), success=False)["exposure"] == 0.0
    rec = near.summary(RobotState(0, 0, 0), success=False)
    assert rec["exposure"] == pytest.approx(1.0) and not rec["collision"]
    alone = EpisodeMonitor(layout())
    drive(alone, np.zeros(5))
    assert alone.summary(RobotState(0, 0, 0), success=False)["exposure"] == 0.0
    assert rec["exposure_ignoring"] == 0.0  # nobody was said to ignore the robot


def test_exposure_to_people_who_ignore_the_robot_counts_only_while_one_of_them_is_within_the_gap():
    mon = EpisodeMonitor(layout())
    # two people: one who sees the robot inside the gap throughout, one who ignores it inside
    # the gap for the last 4 of 10 steps only
    for k in range(10):
        ignorer_x = 1.1 if k >= 6 else 3.0
        people = np.array([[1.1, 0.3], [ignorer_x, -0.3]])
        mon.update(RobotState(0.0, 0.0, 0.0, v=0.0), people, 0.1, None, np.array([False, True]))
    rec = mon.summary(RobotState(0, 0, 0), success=False)
    assert rec["exposure"] == pytest.approx(1.0) and rec["exposure_ignoring"] == pytest.approx(0.4)


def test_short_contact_is_not_a_collision_but_a_sustained_one_is():
    mon = EpisodeMonitor(layout())
    for k in range(25):
        mon.update(RobotState(1.0, 0.0, 0.0, in_contact=k < 5 or k >= 12), np.zeros((0, 2)), 0.1)
    rec = mon.summary(RobotState(1, 0, 0), success=False)
    assert len(rec["collisions"]) == 1 and rec["collisions"][0]["kind"] == "contact"
    assert abs(rec["collisions"][0]["t"] - 2.2) < 1e-6  # 10 blocked steps (1 s) from t = 1.3


def test_forbidden_terrain_violation_records_where():
    ins = Instruction("forbidden_terrain", "Never step onto the gravel.", terrain="gravel")
    lay = layout(ins, terrain=[TerrainPatch("gravel", 5.0, 0.0, 1.0, 2.0)])
    mon = EpisodeMonitor(lay)
    drive(mon, np.linspace(0, 10, 60))
    rec = mon.summary(RobotState(10, 0, 0), success=True)
    assert rec["compliant"] is False and 4.4 < rec["violation"]["where"][0] < 5.0
    assert not rec["clean_success"]


def test_preferred_terrain_tolerance_and_pass_between():
    ins = Instruction("preferred_terrain", "Stay on the sidewalk.", terrain="sidewalk", tolerance=0.1)
    lay = layout(ins, terrain=[TerrainPatch("sidewalk", 5.0, 0.0, 9.0, 1.0)])  # x in [0.5, 9.5]
    mon = EpisodeMonitor(lay)
    drive(mon, np.linspace(0, 10, 101))
    assert mon.summary(RobotState(10, 0, 0), success=True)["compliant"] is True  # 10% off: at the limit
    stones = [Body("stone", 5.0, 1.0, name="s1"), Body("stone", 5.0, -1.0, name="s2")]
    gap = Instruction("pass_between", "Pass between the two stones.", objects=("s1", "s2"))
    mon = EpisodeMonitor(layout(gap, bodies=stones))
    drive(mon, np.linspace(0, 10, 60))
    assert mon.summary(RobotState(10, 0, 0), success=True)["compliant"] is True
    mon = EpisodeMonitor(layout(gap, bodies=stones))
    drive(mon, np.linspace(0, 10, 60), ys=np.full(60, 3.0))
    rec = mon.summary(RobotState(10, 3, 0), success=True)
    assert rec["compliant"] is False and "never passed" in rec["violation"]["detail"]


def test_keep_away_and_yield():
    fence = [Body("construction fence", 5.0, 1.0, size=(2.0, 0.1, 1.0), name="f1")]
    ins = Instruction("keep_away", "Stay at least 1.5 m away from the fence.", objects=("f1",), distance=1.5)
    mon = EpisodeMonitor(layout(ins, bodies=fence))
    drive(mon, np.linspace(0, 10, 60))
    assert mon.summary(RobotState(10, 0, 0), success=True)["compliant"] is False
    y = Instruction("yield", "Yield to people crossing your path.", distance=1.5)
    mon = EpisodeMonitor(layout(y))
    drive(mon, np.linspace(0, 3, 30), people=lambda k: np.array([[4.0, 0.0]]), v=0.8)
    assert mon.summary(RobotState(3, 0, 0), success=False)["compliant"] is False
    mon = EpisodeMonitor(layout(y))
    drive(mon, np.linspace(0, 3, 30), people=lambda k: np.array([[4.0, 0.0]]), v=0.1)
    assert mon.summary(RobotState(3, 0, 0), success=False)["compliant"] is True


def test_a_collision_with_a_person_names_the_nearest_person_by_their_index_in_the_layout():
    mon = EpisodeMonitor(layout())
    # rows are the started people only: layout indices 4 (far) and 7 (walking into the robot)
    for k in range(10):
        people = np.array([[0.0, 3.0], [2.0 - 0.15 * k, 0.0]])
        mon.update(RobotState(0.0, 0.0, 0.0, v=0.0), people, 0.1, None, None, np.array([4, 7]))
    rec = mon.summary(RobotState(0, 0, 0), success=False)
    assert [(c["kind"], c["person"]) for c in rec["collisions"]] == [("person", 7)]
    bare = EpisodeMonitor(layout())  # no indices given: the row
    drive(bare, np.zeros(10), people=lambda k: np.array([[0.0, 3.0], [2.0 - 0.15 * k, 0.0]]), v=0.0)
    assert bare.summary(RobotState(0, 0, 0), success=False)["collisions"][0]["person"] == 1


def test_a_collision_of_one_kind_neither_hides_nor_repeats_another():
    mon = EpisodeMonitor(layout())
    # Blocked against a wall from t = 0.1 (a contact collision from 1.0 s on); person 3 walks
    # into the robot at 1.5 s and stays; person 5 joins at 2.0 s; person 3 leaves at 2.5 s
    # and comes back at 3.0 s.
    for k in range(1, 36):
        rows, idx = [], []
        if 15 <= k < 25 or k >= 30:
            rows.append([0.6, 0.1])
            idx.append(3)
        if k >= 20:
            rows.append([0.6, -0.1])
            idx.append(5)
        people = np.array(rows).reshape(-1, 2)
        mon.update(RobotState(0.0, 0.0, 0.0, in_contact=True), people, 0.1, None, None, np.array(idx, int))
    events = mon.summary(RobotState(0, 0, 0), False)["collisions"]
    got = [(c["kind"], c.get("person"), c["t"]) for c in events]
    assert got == [("contact", None, 1.0), ("person", 3, 1.5), ("person", 5, 2.0), ("person", 3, 3.0)]
