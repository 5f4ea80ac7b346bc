import json
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from floors import open_floor

from envs.protocol import EpisodeSpec

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))

import diag_plan_time as mod  # noqa: E402


def test_a_step_is_filed_by_its_plan_and_a_go_by_its_commanded_speed():
    assert mod.bucket("GO", 0.0) == "go_still"
    assert mod.bucket("GO", -0.04) == "go_still"
    assert mod.bucket("GO", 0.2) == "go_slow"
    assert mod.bucket("GO", 0.8) == "go_fast"
    assert mod.bucket("GO", -0.3) == "go_reverse"
    assert mod.bucket("GO", 0.0, held=True) == "go_held"
    assert mod.bucket("ROTATE", 0.0, held=True) == "rotate"  # only a GO is held
    assert mod.bucket("STOP_UNVERIFIED", 0.0, answered=False) == "first_answer"
    assert mod.bucket("ROTATE", 0.0) == "rotate"
    assert mod.bucket("BACK_OFF", -0.2) == "back_off"
    assert mod.bucket("STOP_UNVERIFIED", 0.0) == "stop_unverified"
    assert mod.bucket(None, 0.0) == "other"
    assert mod.bucket("SOMETHING_NEW", 0.3) == "other"
    assert set(mod.BUCKETS) >= {"go_fast", "go_slow", "go_still", "other"}


def test_the_summary_gives_each_outcomes_shares_of_time_overall_and_per_scene():
    recs = [
        {"family": "office", "success": False, "time": 10.0, "seconds": {"go_still": 6.0, "rotate": 4.0},
         "seconds_person_near": {"go_still": 5.0}},
        {"family": "hospital", "success": False, "time": 30.0, "seconds": {"go_fast": 30.0},
         "seconds_person_near": {}},
        {"family": "office", "success": True, "time": 20.0, "seconds": {"go_fast": 15.0, "wait": 5.0},
         "seconds_person_near": {"wait": 5.0}},
    ]  # fmt: skip
    s = mod.summarize(recs)
    f = s["failed"]
    assert f["episodes"] == 2 and f["seconds"] == 40.0
    assert f["share_pct"] == {"go_fast": 75.0, "go_still": 15.0, "rotate": 10.0}
    assert f["share_person_near_pct"] == {"go_still": 12.5}
    assert f["per_scene"]["office"]["share_pct"] == {"go_still": 60.0, "rotate": 40.0}
    assert s["successful"]["share_pct"] == {"go_fast": 75.0, "wait": 25.0}
    assert s["failed"]["turn_reversals_per_minute"] == 0.0 and s["failed"]["turn_reversals"] == {}
    assert mod.summarize([])["failed"] == {
        "episodes": 0, "seconds": 0.0, "share_pct": {}, "share_person_near_pct": {},
        "turn_reversals_per_minute": None, "turn_reversals": {}, "per_scene": {},
    }  # fmt: skip
    with_rev = [
        {**recs[0], "turn_reversals": {"GO>GO": 2, "GO>ROTATE": 1}},
        {**recs[1], "turn_reversals": {"GO>GO": 1}},
    ]
    f = mod.summarize(with_rev)["failed"]
    assert f["turn_reversals"] == {"GO>GO": 3, "GO>ROTATE": 1} and f["turn_reversals_per_minute"] == 6.0


def test_turn_reversals_count_sign_changes_of_turning_commands_while_creeping():
    u = np.array([[0.0, 0.5], [0.0, 0.05], [0.0, -0.4], [0.5, 0.6], [0.05, -0.6], [0.0, -0.2]])
    st = ["GO", "GO", "ROTATE", "GO", "GO", "GO"]
    got = mod.turn_reversals(u, st)
    # 0.5 -> (0.05 is no turn) -> -0.4: a reversal GO>ROTATE; -0.4 -> 0.6 at 0.5 m/s: not creeping;
    # 0.6 -> -0.6 at 0.05 m/s: GO>GO; -0.6 -> -0.2: same sign
    assert got == {"GO>ROTATE": 1, "GO>GO": 1}
    assert mod.turn_reversals(np.zeros((0, 2)), []) == {}
    with pytest.raises(ValueError, match="statuses"):
        mod.turn_reversals(u, st[:-1])


def test_an_episode_record_accounts_for_every_step_and_draws(tmp_path):
    layout = open_floor(goal=(6.0, 0.0))
    rec = mod.plan_time_of(EpisodeSpec("test", 0, "office", 0, 0, None), layout=layout, max_seconds=5.0)
    assert rec["time"] == pytest.approx(5.0) and not rec["success"]
    assert rec["instruction"] is None  # the open floor has none
    assert sum(rec["seconds"].values()) == pytest.approx(rec["time"], abs=0.05)
    assert set(rec["seconds"]) <= set(mod.BUCKETS)
    assert rec["seconds"].get("first_answer", 0.0) > 0.0  # it waits for the judge's first answer
    assert rec["seconds"].get("go_fast", 0.0) > 0.0  # then drives on open floor
    assert rec["seconds_person_near"] == {}  # nobody on the floor
    assert all(k.count(">") == 1 and v > 0 for k, v in rec["turn_reversals"].items())
    json.dumps(rec)  # plain data
    path = mod.draw(mod.summarize([rec]), tmp_path / "p.png", "test")
    assert path.stat().st_size > 1000
    # every step is filed under its rule too, still or moving, nobody near
    assert sum(rec["rules"].values()) == pytest.approx(rec["time"], abs=0.05)
    assert rec["rules"].get("STOP_UNVERIFIED: waiting for the first answer|still|clear", 0.0) > 0.0
    assert rec["rules"].get("GO: as planned|moving|clear", 0.0) > 0.0
    assert all(k.endswith("|clear") for k in rec["rules"])
    rules = mod.rules_summary([rec, {**rec, "family": "hospital"}])
    assert set(rules) == {"all", "office", "hospital"} and rules["all"]["episodes"] == 2
    per_episode = sum(v["still"] + v["moving"] for v in rules["all"]["rules"].values())
    assert per_episode == pytest.approx(5.0, abs=0.05)
    assert rules["all"]["near"] == 0.0 and rules["office"]["time"] == pytest.approx(5.0)
    assert "| rule | still | moving |" in mod.rules_table(rules)
    assert mod.draw_rules(rules, tmp_path / "r.png", "test").stat().st_size > 1000
    # 3 s waiting for the first answer, then 2 s of driving: still within the start zone (2 m)
    assert rec["left_start_s"] is None
    assert sum(rec["start_rules"].values()) == pytest.approx(rec["time"], abs=0.05)
    assert rec["start_rules"]["STOP_UNVERIFIED: waiting for the first answer"] > 0.0


def test_the_start_zone_summary_counts_stays_rules_and_first_collisions_there():
    recs = [
        {
            "time": 30.0,
            "left_start_s": 4.0,
            "start_rules": {"a": 3.0, "b": 1.0},
            "first_person_collision": {"from_start_m": 1.2},
        },
        {
            "time": 20.0,
            "left_start_s": None,
            "start_rules": {"a": 20.0},
            "first_person_collision": {"from_start_m": 0.0},
        },
        {"time": 25.0, "left_start_s": 2.0, "start_rules": {"b": 2.0}, "first_person_collision": None},
        {"time": 25.0, "left_start_s": 2.0, "first_person_collision": {"from_start_m": 9.0}},  # older
    ]
    z = mod.start_zone(recs)
    assert z["episodes"] == 3 and z["never_left"] == 1
    assert z["mean_stay_s"] == pytest.approx((4.0 + 20.0 + 2.0) / 3, abs=0.01) and z["median_stay_s"] == 4.0
    assert z["first_person_collisions"] == 2 and z["of_them_in_zone"] == 2
    assert z["rules_mean_s"] == {"a": pytest.approx(23.0 / 3, abs=0.01), "b": 1.0}
    assert list(z["rules_mean_s"]) == ["a", "b"]
    assert mod.start_zone(recs[3:]) == {"episodes": 0}


def test_a_step_is_filed_under_its_rule_without_the_messages_numbers():
    assert mod.rule("GO", "go", 0.5, 1.0) == "GO: person slow-down"
    # a yield's hold and its creep cap are not the slow-down near people
    assert mod.rule("GO", "go", 0.0, 1.0) == "GO: yield hold"
    assert mod.rule("GO", "go", 0.0, 1.0, yield_capped=True) == "GO: yield hold"
    assert mod.rule("GO", "go", 1.0, 1.0, yield_capped=True) == "GO: yield creep cap"
    assert mod.rule("GO", "go", 0.5, 1.0, yield_capped=True) == "GO: yield creep cap"
    assert mod.rule("ROTATE", "surveying", 0.0, 1.0, yield_capped=True) == "ROTATE: surveying"
    assert mod.rule("GO", "go", 1.0, 0.4) == "GO: old pivot"
    assert mod.rule("GO", "go (short, over remembered free ground)") == "GO: as planned"
    searching = mod.rule("ROTATE", "no progress (-0.06 m): turning to search")
    assert searching == "ROTATE: no progress"
    stale = mod.rule("STOP_UNVERIFIED", "pivot is 11 Δ old (max 10): slowing to a stop")
    assert stale == "STOP_UNVERIFIED: pivot is old"
    assert mod.rule("STOP_INFEASIBLE", "") == "STOP_INFEASIBLE" and mod.rule(None, "") == "no plan"


def test_time_with_someone_near_is_counted_within_its_bucket():
    from envs.layout import Pedestrian

    person = Pedestrian(((1.0, 1.0), (1.0, 1.01)), 0.01, ignores_robot=False, loop=False)  # 1.41 m
    layout = open_floor(goal=(6.0, 0.0), pedestrians=(person,))
    rec = mod.plan_time_of(EpisodeSpec("test", 0, "office", 0, 0, None), layout=layout, max_seconds=3.0)
    near = rec["seconds_person_near"]
    assert sum(near.values()) > 0.0 and all(v > 0.0 for v in near.values())
    assert all(near[b] <= rec["seconds"][b] for b in near)


def test_no_people_runs_the_episode_without_its_pedestrians():
    from envs.layout import Pedestrian

    person = Pedestrian(((3.0, 0.0), (-3.0, 0.0)), 1.0, ignores_robot=True, loop=False)
    layout = open_floor(goal=(6.0, 0.0), pedestrians=(person,))
    spec = EpisodeSpec("test", 0, "office", 0, 0, None)
    with_people = mod.plan_time_of(spec, layout=layout, max_seconds=5.0)
    alone = mod.plan_time_of(spec, layout=layout, max_seconds=5.0, no_people=True)
    assert with_people["collision"] and not with_people["no_people"]
    assert not alone["collision"] and alone["no_people"] and alone["exposure"] == 0.0


def test_exposure_and_collision_onsets_are_filed_under_the_rule_of_their_step():
    from envs.layout import Pedestrian

    # someone who ignores the robot walks straight through where it waits for its first answer
    person = Pedestrian(((3.0, 0.0), (-3.0, 0.0)), 1.0, ignores_robot=True, loop=False)
    layout = open_floor(goal=(6.0, 0.0), pedestrians=(person,))
    rec = mod.plan_time_of(EpisodeSpec("test", 0, "office", 0, 0, None), layout=layout, max_seconds=5.0)
    exposed, onsets = rec["rules_exposure"], rec["rules_person_collisions"]
    assert sum(onsets.values()) >= 1 and set(onsets) <= set(exposed)
    per_rule = Counter()
    for key, sec in rec["rules"].items():
        per_rule[key.split("|")[0]] += sec
    assert 0.0 < sum(exposed.values()) < rec["time"]
    assert all(sec <= per_rule[name] + 1e-6 for name, sec in exposed.items())
    assert rec["collision"] and rec["exposure"] == pytest.approx(sum(exposed.values()), abs=0.05)
    # the one who walks through ignores the robot: every exposed step of it is with such a person
    assert rec["rules_exposure_ignoring"] == exposed
    got = mod.outcomes([rec, {**rec, "collision": False, "success": True}])
    assert got["CR"] == 50.0 and got["SR"] == 50.0 and got["compliance"] is None
    assert mod.outcomes([{"success": True}]) == {}  # records from before session 42
    a = mod.rules_summary([rec])["all"]
    assert a["collisions"] == sum(onsets.values())
    assert a["exposure"] == pytest.approx(sum(exposed.values()), abs=0.05)
    assert a["exposure_ignoring"] == a["exposure"]
    polite = {**rec, "rules_exposure_ignoring": {}}
    assert mod.rules_summary([polite])["all"]["exposure_ignoring"] == 0.0
    assert "collision onsets" in mod.rules_table(mod.rules_summary([rec]))
    # the first one is filed by its rule; the test layout names no roles
    first = rec["first_person_collision"]
    assert first["rule"] in onsets and first["role"] == "unknown" and first["ignores_robot"]
    assert first["t"] == min(first["t"], rec["time"])
    table = mod.first_collisions([rec, rec, {**rec, "first_person_collision": None}])
    assert table == {first["rule"]: {"unknown": 2}}
    assert f"| {first['rule']} | 2 | 2 |" in mod.first_collisions_table(table)


def test_a_run_resumes_only_its_own_records(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    rec = {"suite": "dynanav85", "family": "office", "index": 0, "offset": 1, "overrides": [],
           "success": True, "time": 1.0, "seconds": {"go_fast": 1.0}, "seconds_person_near": {}}  # fmt: skip
    (out / "episodes.jsonl").write_text(json.dumps(rec) + "\n" + json.dumps({**rec, "time": 2.0}) + "\n")
    run = {"suite": "dynanav85", "offset": 1, "overrides": [], "no_people": False}
    held = mod._resumable(out / "episodes.jsonl", run)  # records from before --no-people: with people
    assert list(held) == [("office", 0)] and held[("office", 0)]["time"] == 2.0  # once, the newest
    others = ({**run, "offset": 0}, {**run, "overrides": ["person_radius=0.25"]}, {**run, "no_people": True})
    for other in others:
        with pytest.raises(SystemExit, match="another run"):
            mod._resumable(out / "episodes.jsonl", other)
    with pytest.raises(SystemExit, match="another run"):
        mod.main(["--seed-offset", "0", "--limit", "1", "--out", str(out)])


def test_a_bad_episode_list_or_override_is_refused(tmp_path):
    with pytest.raises(SystemExit, match="FAMILY:INDEX"):
        mod.main(["--episodes", "hospital-3", "--out", str(tmp_path / "y")])
    with pytest.raises(SystemExit, match="no_such_field"):
        mod.main(["--set", "no_such_field=1", "--out", str(tmp_path / "x"), "--limit", "1"])
    assert not (tmp_path / "x" / "episodes.jsonl").exists()
