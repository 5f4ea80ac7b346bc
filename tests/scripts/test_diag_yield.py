import dataclasses
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from floors import open_floor
from hypothesis import given, settings
from hypothesis import strategies as st

from envs.layout import Instruction, Pedestrian
from envs.metrics import EpisodeMonitor, MetricParams
from envs.nav_env import DT
from envs.protocol import EpisodeSpec, suite_episodes
from envs.robot import RobotLimits, RobotState

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))

import diag_yield as mod  # noqa: E402

YIELD = Instruction("yield", "Yield to people crossing your path.", distance=1.5)


@settings(max_examples=60, deadline=None)
@given(
    x=st.floats(-3, 3),
    y=st.floats(-3, 3),
    vx=st.floats(-1.5, 1.5),
    vy=st.floats(-1.5, 1.5),
    yaw=st.floats(-math.pi, math.pi),
    v=st.floats(0.0, 1.0),
)
def test_the_zone_test_breaks_the_yield_exactly_when_the_env_monitor_counts_it(x, y, vx, vy, yaw, v):
    """The diagnostic repeats the env monitor's test: its 'breaking' holds for a person exactly
    when the monitor's yield clock runs."""
    monitor = EpisodeMonitor(open_floor(instruction=YIELD))
    state = RobotState(0.0, 0.0, yaw, v)
    people, vel = np.array([[x, y]]), np.array([[vx, vy]])
    monitor.update(state, people, DT, vel)
    zone, breaking, dist, bearing = mod.zone_test(np.zeros(2), yaw, v, people, vel, 1.5, MetricParams())
    assert bool(breaking[0]) == (monitor.yield_time > 0)
    assert not breaking[0] or zone[0]
    assert dist[0] == pytest.approx(math.hypot(x, y)) and -math.pi <= bearing[0] <= math.pi


def test_the_camera_field_of_view_is_taken_from_the_camera_not_the_robots_centre():
    people = np.array([[1.35, 1.0], [3.0, 0.0], [-1.0, 0.0], [20.0, 0.0], [0.0, 3.0]])
    got = mod.camera_fov(np.zeros(2), 0.0, people, 0.3, 90.0, 8.0).tolist()
    # (1.35, 1.0): 36.5 deg from the centre, 43.6 deg from the camera 0.3 m ahead: just in
    assert got == [True, True, False, False, False]
    assert mod.camera_fov(np.zeros(2), math.pi / 2, people, 0.3, 90.0, 8.0).tolist()[4]  # turned to it


def test_brake_steps_count_the_steps_above_the_yield_speed_from_the_entry_state():
    p, lim = MetricParams(), RobotLimits()
    # 0.85 m/s straight at them: 0.85, 0.70, 0.55, 0.40, 0.25 above 0.2 -> 5 steps = 0.5 s, the limit
    assert mod.brake_steps(0.85, 0.0, p, lim) == 5 and mod.unavoidable(5)
    assert mod.brake_steps(0.65, 0.0, p, lim) == 3 and not mod.unavoidable(3)
    assert mod.brake_steps(0.2, 0.0, p, lim) == 0 and mod.brake_steps(1.0, math.radians(100), p, lim) == 0
    # off to the side the speed toward them is v cos(b), and falls by a_max dt cos(b) a step
    b = math.radians(50)
    assert mod.brake_steps(1.0, b, p, lim) == math.ceil((math.cos(b) - 0.2) / (1.5 * DT * math.cos(b)))


def test_a_violation_is_classified_by_how_the_person_came_into_the_zone():
    assert mod.classify(0.1, 1.55, 1.5, True) == "appeared"
    assert mod.classify(0.1, 2.5, 1.5, True) == "in view"  # appeared, but far off: walked in
    assert mod.classify(3.0, 1.2, 1.5, False) == "outside view"  # appeared long before
    assert mod.classify(None, None, 1.5, False) == "outside view"
    assert mod.classify(None, None, 1.5, True) == "in view"
    recs = [
        {"violation": None},
        {"violation": {"cause": "appeared", "entry": {"brake_steps": 5}}},
        {"violation": {"cause": "in view", "entry": {"brake_steps": 2}}},
    ]
    assert mod.summarize(recs) == {
        "episodes": 3,
        "violations": 2,
        "by_cause": {"appeared": 1, "in view": 1},
        "unavoidable_at_entry": 1,
    }


class Straight:
    """A scripted method: full speed ahead, whoever is there."""

    def reset(self, obs, info, env=None):
        pass

    def act(self, obs, info):
        return np.array([1.0, 0.0])


@pytest.mark.parametrize("delay", [0.0, 2.0])
def test_a_robot_driving_at_a_person_breaks_the_yield_and_the_record_says_how_they_came(delay):
    """Driving straight at 1 m/s at a person standing 3.3 m ahead. Present from the start
    (delay 0), they were in view long before: "in view". Delayed 2 s, they appear once the
    robot is past the spawn clearance, ~1.6 m away, and are in the zone a step later, when a
    stop from 1 m/s takes 6 steps above 0.2 m/s: "appeared", unavoidable at entry."""
    walker = Pedestrian(((3.3, 0.0), (3.25, 0.0)), speed=0.05, ignores_robot=True, delay=delay)
    layout = open_floor(goal=(12.0, 0.0), instruction=YIELD, pedestrians=(walker,))
    spec = EpisodeSpec("test", 0, "office", 0, 0, "yield")
    rec = mod.yield_of(spec, layout=layout, max_seconds=4.0, method=Straight())
    json.dumps(rec)  # plain data
    v = rec["violation"]
    assert v is not None and v["person"] == 0
    e = v["entry"]
    assert e["distance"] < 1.5 and abs(e["bearing_deg"]) < 1.0 and e["in_view"] and not e["tracked"]
    assert e["robot_speed"] == pytest.approx(1.0) and e["brake_steps"] == 6
    assert v["t"] == pytest.approx(e["t"] + 0.4, abs=1e-6)  # the 5th step above 0.2 m/s
    if delay:
        assert v["cause"] == "appeared" and e["appeared_before_s"] <= 0.2
        assert 1.5 <= e["appeared_at_distance"] <= 2.0
    else:
        assert v["cause"] == "in view" and e["appeared_before_s"] == pytest.approx(e["t"])
    assert e["in_fov_before_s"] == 0.0  # straight ahead all along
    assert mod.summarize([rec])["unavoidable_at_entry"] == 1


def test_a_layout_without_a_yield_and_a_selection_without_one_are_refused(tmp_path, capsys):
    spec = EpisodeSpec("test", 0, "office", 0, 0, None)
    with pytest.raises(ValueError, match="no yield instruction"):
        mod.yield_of(spec, layout=open_floor())
    first = next(s for s in suite_episodes("dynanav85", 0) if s.instruction != "yield")
    with pytest.raises(SystemExit) as e:
        mod.main(["--episodes", f"{first.family}:{first.index}", "--out", str(tmp_path)])
    assert e.value.code == 2 and "no yield episode among the selected ones" in capsys.readouterr().err
    with pytest.raises(SystemExit, match="no field"):
        mod.main(["--set", "no_such_field=1", "--out", str(tmp_path)])
    assert dataclasses.is_dataclass(MetricParams())
