import json
import sys
from pathlib import Path

import numpy as np
import pytest
from floors import open_floor

from envs.layout import Pedestrian
from envs.protocol import EpisodeSpec, suite_episodes

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))

import diag_standoff as mod  # noqa: E402


def test_a_standoff_needs_a_near_still_robot_aware_walker_whose_waypoint_the_robot_holds():
    robot = np.array([0.0, 0.0])
    base = dict(
        people_xy=[[1.0, 0.0]],
        people_vel=[[0.05, 0.0]],
        targets_xy=[[0.3, 0.0]],
        sees_robot=[True],
        walking=[True],
    )
    assert mod.standoff_mask(robot_xy=robot, **base).tolist() == [True]
    for key, value in (
        ("people_xy", [[2.5, 0.0]]),  # too far to be waiting on the robot
        ("people_vel", [[0.5, 0.0]]),  # walking, not standing
        ("targets_xy", [[-3.0, 0.0]]),  # their waypoint is free: nothing holds them
        ("sees_robot", [False]),  # they ignore the robot: it cannot hold them up
        ("walking", [False]),  # not yet appeared, or done
    ):
        assert mod.standoff_mask(robot_xy=robot, **{**base, key: value}).tolist() == [False], key
    assert mod.standoff_mask(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2)), [], [], robot).shape == (
        0,
    )


def test_the_summary_counts_failed_episodes_by_their_standoff():
    recs = [
        {"success": False, "standoff_s": 12.0, "robot_still_s": 30.0, "time": 50.0},
        {"success": False, "standoff_s": 3.0, "robot_still_s": 10.0, "time": 50.0},
        {"success": True, "standoff_s": 11.0, "robot_still_s": 5.0, "time": 20.0},
    ]
    s = mod.summarize(recs)
    assert s["episodes"] == 3 and s["failed"] == 2
    assert s["failed_with_standoff_over_2s"] == 2 and s["failed_with_standoff_over_10s"] == 1
    assert s["succeeded_with_standoff_over_10s"] == 1 and s["standoff_s_total"] == 26.0
    assert s["robot_still_share_of_failed_time_pct"] == 40.0
    assert mod.summarize([])["robot_still_share_of_failed_time_pct"] is None


def test_episodes_are_selected_by_family_and_index_and_a_bad_list_is_refused():
    specs = suite_episodes("dynanav85", 0)
    got = mod.select_episodes(specs, None, "hospital:3,office:0")
    assert sorted((s.family, s.index) for s in got) == [("hospital", 3), ("office", 0)]
    assert {s.family for s in mod.select_episodes(specs, "outdoor", None)} == {"outdoor"}
    with pytest.raises(SystemExit, match="FAMILY:INDEX"):
        mod.select_episodes(specs, None, "hospital-3")


@pytest.mark.parametrize("ignores", [False, True])
def test_a_walker_heading_for_the_robots_spot_waits_on_it_unless_it_ignores_the_robot(ignores):
    # Their last waypoint lies 0.3 m ahead of the robot's start, where the robot waits for its
    # first answer: one who sees the robot is held off about a metre away, one who ignores it
    # walks on into it.
    walker = Pedestrian(((3.0, 0.0), (0.3, 0.0)), speed=1.0, ignores_robot=ignores)
    layout = open_floor(goal=(9.0, 0.0), pedestrians=(walker,))
    rec = mod.standoff_of(EpisodeSpec("test", 0, "office", 0, 0, None), layout=layout, max_seconds=6.0)
    assert rec["time"] == pytest.approx(6.0) and not rec["success"]
    assert 0.0 <= rec["robot_still_s"] <= rec["time"]
    if ignores:
        assert rec["standoff_s"] == 0.0 and rec["first_standoff_t"] is None
    else:
        assert rec["standoff_s"] > 0.0 and 1.0 <= rec["first_standoff_t"] <= 6.0
    json.dumps(rec)  # plain data


def test_a_resumed_folder_of_another_suite_or_offset_is_refused(tmp_path):
    specs = suite_episodes("dynanav85r1", 0, limit=4)[:1]

    def job(spec):
        return {"family": spec.family, "index": spec.index, "offset": spec.offset}

    recs = mod.run_resumable(specs, job, tmp_path, 1, "t")
    assert recs == [{"suite": "dynanav85r1", **job(specs[0])}]
    assert mod.run_resumable(specs, job, tmp_path, 1, "t") == recs  # resumed: nothing rerun
    old = {"family": specs[0].family, "index": specs[0].index, "offset": 0}  # no suite: dynanav85's
    (tmp_path / "episodes.jsonl").write_text(json.dumps(old) + "\n")
    with pytest.raises(SystemExit, match="line 1 is an episode of dynanav85 offset 0, not of this run"):
        mod.run_resumable(specs, job, tmp_path, 1, "t")
