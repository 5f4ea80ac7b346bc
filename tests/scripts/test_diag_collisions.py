import importlib.util
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from floors import open_floor

from envs.layout import Pedestrian
from envs.protocol import EpisodeSpec

ROOT = Path(__file__).resolve().parents[2]


def _module():
    sys.path.insert(0, str(ROOT / "scripts"))
    spec = importlib.util.spec_from_file_location("diag_collisions", ROOT / "scripts" / "diag_collisions.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_people_are_described_in_the_robots_frame_with_the_cameras_view():
    mod = _module()
    # Robot facing +y (yaw 90 degrees); a person 2 m to its world +y is straight ahead.
    d = mod.describe(np.array([0.0, 2.0]), np.array([0.0, -1.0]), math.pi / 2, 0.2, 90.0)
    assert d["xy"] == pytest.approx([2.0, 0.0]) and d["v"] == pytest.approx([-1.0, 0.0])
    assert d["in_view"] and d["bearing_deg"] == pytest.approx(0.0)
    # 1 m to its world -x is on its left, outside a 90-degree view.
    d = mod.describe(np.array([-1.0, 0.0]), np.zeros(2), math.pi / 2, 0.2, 90.0)
    assert d["xy"] == pytest.approx([0.0, 1.0]) and not d["in_view"]
    assert d["bearing_deg"] == pytest.approx(math.degrees(math.atan2(1.0, -0.2)), abs=0.1)


def test_the_summary_shares_count_what_the_robot_knew():
    mod = _module()
    before = lambda view, tracked: {"in_view": view, "tracked": tracked}  # noqa: E731
    recs = [
        {
            "ignores_robot": True,
            "robot_speed": 0.0,
            "before_1s": before(True, True),
            "before_0.5s": before(True, False),
        },
        {"ignores_robot": False, "robot_speed": 0.5, "before_1s": before(False, False)},
    ]
    s = mod.summarize(recs, episodes=3)
    assert s["collisions"] == 2 and s["episodes"] == 3
    assert s["episodes_with_collision"] == 2 and s["episodes_unseen_untracked_1s"] == 1
    assert s["cr_floor_unseen_pct"] == pytest.approx(33.3)
    # Two collisions of one episode, one of them unseen: one episode each way.
    same = [{**r, "family": "office", "index": 4} for r in recs]
    s = mod.summarize(same, episodes=3)
    assert s["episodes_with_collision"] == 1 and s["episodes_unseen_untracked_1s"] == 1
    assert s["in_view_1s_before_pct"] == 50.0 and s["tracked_1s_before_pct"] == 50.0
    assert s["robot_below_0.1_m_s_pct"] == 50.0 and s["person_ignores_robot_pct"] == 50.0
    assert s["tracked_0.5s_before_pct"] == 0.0 and s["in_view_2s_before_pct"] is None


def test_a_walker_who_ignores_the_robot_is_recorded_with_its_history(tmp_path):
    mod = _module()
    walker = Pedestrian(((4.0, 0.0), (-2.0, 0.0)), speed=1.2, ignores_robot=True)
    layout = open_floor(goal=(9.0, 0.0), pedestrians=(walker,))
    spec = EpisodeSpec("test", 0, "office", 0, 0, None)
    recs = mod.collisions_of(spec, layout=layout, max_seconds=8.0)
    assert recs, "a head-on walker who ignores the robot meets it within 8 s"
    r = recs[0]
    assert r["family"] == "office" and r["ignores_robot"] and 0 < r["t"] <= 8.0
    for key in ("before_0.5s", "before_1s"):
        assert key in r, key  # the walker was 1.2 m and more away 1 s before: on record
        assert set(r[key]) >= {"xy", "v", "bearing_deg", "in_view", "tracked", "status"}
    mod.figure(recs, tmp_path / "c.png", 90.0, 0.2)
    assert (tmp_path / "c.png").stat().st_size > 1000
    json.dumps(recs)  # plain data


def test_the_summary_counts_each_episodes_first_collision_by_the_plan_before_it():
    mod = _module()

    def rec(index: int, t: float, status: str, speed: float) -> dict:
        before = {"in_view": True, "tracked": True, "status": status}
        return {"family": "office", "index": index, "t": t, "ignores_robot": True, "robot_speed": speed,
                "before_0.5s": before, "before_1s": before}  # fmt: skip

    # Episode 1: a ROTATE collision at 3 s comes first, the GO one at 9 s does not count.
    recs = [rec(1, 9.0, "GO", 0.8), rec(1, 3.0, "ROTATE", 0.0), rec(2, 5.0, "GO", 0.05)]
    s = mod.summarize(recs, episodes=4)
    assert s["first_collision_status_0.5s"] == {"ROTATE": 1, "GO": 1}
    assert s["first_collision_robot_below_0.1_m_s"] == 2


def test_the_planner_is_handed_the_true_people_on_request(tmp_path, capsys):
    mod = _module()
    spec = EpisodeSpec("test", 0, "office", 0, 0, None)
    with pytest.raises(ValueError, match="people must be one of"):
        mod.collisions_of(spec, layout=open_floor(goal=(9.0, 0.0)), people="oracle")
    # A walker from behind, who reaches the robot while it still waits for the first answer:
    # never in the camera's view, so no track holds them; the truth does.
    walker = Pedestrian(((-2.5, 0.0), (8.0, 0.0)), speed=1.2, ignores_robot=True)
    layout = open_floor(goal=(9.0, 0.0), pedestrians=(walker,))
    tracked = {}
    for people in mod.PEOPLE:
        recs = mod.collisions_of(spec, layout=layout, max_seconds=3.0, people=people)
        assert recs and "before_0.5s" in recs[0], people
        tracked[people] = recs[0]["before_0.5s"]["tracked"]
        assert not recs[0]["before_0.5s"]["in_view"]
    assert tracked == {"tracker": False, "true": True}
    with pytest.raises(SystemExit) as e:
        mod.main(["--people=oracle", f"--out={tmp_path}"])
    assert e.value.code == 2 and "--people: invalid choice: 'oracle'" in capsys.readouterr().err


def test_a_rerun_refuses_an_out_dir_of_another_run(tmp_path, capsys):
    mod = _module()
    (tmp_path / "episodes.jsonl").write_text(
        json.dumps({"family": "office", "index": 0, "collisions": 0}) + "\n"
    )
    (tmp_path / "run.json").write_text(
        json.dumps({"suite": "dynanav85", "seed_offset": 0, "people": "tracker"})
    )
    with pytest.raises(SystemExit) as e:
        mod.main(["--people=true", "--limit=1", f"--out={tmp_path}"])
    assert e.value.code == 2 and "holds a run of" in capsys.readouterr().err
