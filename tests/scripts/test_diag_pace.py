import json

import pytest
from script_module import load_script

from envs.protocol import suite_episodes


def _module():
    return load_script("diag_pace")


def test_activities_name_the_status_and_the_rule_without_numbers():
    mod = _module()
    assert mod.activity("GO", "go", 0.5, 1.0) == "GO: person slow-down"
    assert mod.activity("GO", "go", 1.0, 0.4) == "GO: old pivot"
    assert mod.activity("GO", "go", 1.0, 1.0) == "GO: as planned"
    searching = mod.activity("ROTATE", "no progress (-0.06 m): turning to search", 1.0, 1.0)
    assert searching == "ROTATE: no progress"
    assert (
        mod.activity("ROTATE", "route bearing outside the field of view", 1.0, 1.0)
        == "ROTATE: route bearing outside the field of view"
    )
    assert mod.activity("STOP_INFEASIBLE", "", 1.0, 1.0) == "STOP_INFEASIBLE"
    assert mod.activity(None, "", 1.0, 1.0) == "no plan"


def test_an_episode_files_every_step_and_the_summary_adds_up():
    mod = _module()
    spec = suite_episodes("dynanav85", 0)[0]
    rec = mod.pace_of(spec, max_seconds=4.0)
    assert rec["time"] == pytest.approx(4.0)
    assert sum(rec["seconds"].values()) == pytest.approx(4.0, abs=0.05)
    # the robot waits for the judge's first answer before it moves
    assert (
        rec["seconds"].get("STOP_UNVERIFIED: waiting for the first answer|still|clear", 0)
        + rec["seconds"].get("STOP_UNVERIFIED: waiting for the first answer|still|near", 0)
        >= 0.9
    )
    other = dict(rec, family="office", index=7, collision=True, success=False)
    s = mod.summarize([rec, other])
    assert set(s) == {"overall", rec["family"], "office"} and s["overall"]["episodes"] == 2
    acts = s["overall"]["activities"]
    assert sum(r["still"] + r["moving"] for r in acts.values()) == pytest.approx(4.0, abs=0.05)
    assert s["overall"]["CR_people"] == 50.0 and s["office"]["CR_people"] == 100.0
    assert "| activity | still | moving |" in mod.table(s)


def test_main_keeps_finished_episodes_and_refuses_a_folder_of_another_run(tmp_path, monkeypatch):
    mod = _module()
    calls = []
    pace_of = mod.pace_of

    def short(spec, overrides=()):
        calls.append(spec.index)
        return pace_of(spec, overrides, max_seconds=1.0)

    monkeypatch.setattr(mod, "pace_of", short)
    out = tmp_path / "pace"
    s = mod.main(["--limit=1", f"--out={out}"])
    assert s["overall"]["episodes"] == 1 and (out / "pace.png").stat().st_size > 0
    again = mod.main(["--limit=1", f"--out={out}"])  # resumes: nothing left to run
    assert calls == [0] and again["overall"] == s["overall"]
    assert len((out / "episodes.jsonl").read_text().splitlines()) == 1
    assert json.loads((out / "run.json").read_text())["set"] == []
    with pytest.raises(SystemExit):
        mod.main(["--limit=1", "--set", "person_slow_factor=1.0", f"--out={out}"])
    with pytest.raises(SystemExit):
        mod.main(["--limit=1", "--set", "no_such_field=1", f"--out={tmp_path / 'other'}"])
