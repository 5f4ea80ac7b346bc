import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def test_eval_contract_and_resume(tmp_path):
    out = tmp_path / "eval"
    cmd = [
        sys.executable,
        str(ROOT / "scripts" / "eval.py"),
        "--method=expert",
        "--suite=dynanav85",
        "--limit=1",
        f"--out={out}",
    ]
    subprocess.run(cmd, check=True, capture_output=True, cwd=ROOT)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["method"] == "expert" and summary["episodes"] == 1 and summary["suite_hash"]
    for key in ("SR", "NE", "SPL", "CR", "compliance"):
        assert key in summary["overall"]
    assert set(summary["per_scene"]) == {"hospital"}
    machine = summary["machine"]  # records say which CPU made them (episodes differ across CPUs)
    assert machine["cpu"] and machine["cores"] >= 1 and machine["torch_cpu_capability"]
    lines = (out / "episodes.jsonl").read_text().splitlines()
    assert len(lines) == 1 and json.loads(lines[0])["family"] == "hospital"
    assert (out / "summary.md").read_text().startswith("# expert on dynanav85")
    # A rerun with the same arguments keeps the finished episode instead of running it again.
    subprocess.run(cmd, check=True, capture_output=True, cwd=ROOT)
    assert len((out / "episodes.jsonl").read_text().splitlines()) == 1
    assert json.loads((out / "run.json").read_text())["method"] == "expert"
    # A record cut short by an interrupted write is dropped, the finished one kept.
    with (out / "episodes.jsonl").open("a") as f:
        f.write('{"method": "expert", "offset": 0, "fam')
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0 and "cut short by an interrupted run" in r.stderr
    text = (out / "episodes.jsonl").read_text()
    assert text.endswith("\n") and len(text.splitlines()) == 1
    # Another run's arguments are refused, not mixed into this run's records.
    r = subprocess.run([*cmd, "--no-people"], capture_output=True, text=True, cwd=ROOT)
    assert (
        r.returncode != 0
        and "holds a run with other arguments (no_people: False there, True here)" in r.stderr
    )
    assert len((out / "episodes.jsonl").read_text().splitlines()) == 1


def test_eval_refuses_bad_arguments_before_any_episode_runs(tmp_path):
    import importlib

    sys.path.insert(0, str(ROOT / "scripts"))
    ev = importlib.import_module("eval")  # as the scripts import it (`import eval as ev`)

    def refusal(*argv: str) -> str:
        with pytest.raises(SystemExit) as e:
            ev.main(ev.cli([*argv, f"--out={tmp_path / 'run'}"]))
        return str(e.value)

    assert "--limit must be >= 1, got 0" in refusal("--method=goal", "--limit=0")
    assert "--judge-noise, --lag apply to RECAST methods" in refusal(
        "--method=goal", "--judge-noise=2", "--lag=3"
    )
    assert "--judge-noise must be a finite number >= 0, got nan" in refusal(
        "--method=mpc", "--judge-noise=nan"
    )
    assert "no episode of dynanav85 offset 0 is left" in refusal(
        "--method=goal", "--limit=1", "--instruction=none"
    )
    (tmp_path / "file").write_text("")
    with pytest.raises(SystemExit, match="is a file, not a folder"):
        ev.main(ev.cli(["--method=goal", f"--out={tmp_path / 'file'}"]))
    bad = tmp_path / "bad"
    bad.mkdir()
    rec = {"method": "dwa", "suite": "dynanav85", "offset": 0, "family": "office", "index": 0}
    (bad / "episodes.jsonl").write_text(json.dumps(rec) + "\n")
    with pytest.raises(SystemExit, match="line 1 holds method 'dwa' on 'dynanav85' offset 0, not 'goal'"):
        ev.main(ev.cli(["--method=goal", "--limit=1", f"--out={bad}"]))
    # the same layouts under other dynamics are not the same episodes
    (bad / "episodes.jsonl").write_text(json.dumps({**rec, "method": "goal"}) + "\n")
    with pytest.raises(SystemExit, match="not 'goal' on 'dynanav85r1' offset 0"):
        ev.main(ev.cli(["--method=goal", "--suite=dynanav85r1", "--limit=1", f"--out={bad}"]))
    (bad / "episodes.jsonl").write_text('not json\n{"method": "goal"}\n')
    with pytest.raises(SystemExit, match="line 1 is not a JSON record"):
        ev.main(ev.cli(["--method=goal", "--limit=1", f"--out={bad}"]))
    assert not (tmp_path / "run").exists()  # nothing was written for the refused runs


def test_eval_rejects_unknown_names():
    for bad in ("--method=teleport", "--suite=dynanav99"):
        args = (
            [sys.executable, str(ROOT / "scripts" / "eval.py"), bad, "--method=goal"]
            if "suite" in bad
            else [sys.executable, str(ROOT / "scripts" / "eval.py"), bad]
        )
        r = subprocess.run(args, capture_output=True, text=True, cwd=ROOT)
        assert r.returncode != 0 and "valid" in (r.stderr + r.stdout)


def test_set_overrides_navigator_and_mpc_fields_and_names_bad_ones():
    sys.path.insert(0, str(ROOT))
    import pytest

    from recast_policy.runtime.navigator import NavigatorConfig
    from scripts.eval import navigator_config

    cfg = navigator_config(("person_slow_factor=1.0", "mpc.w_people=0.5", "mpc.memory_vouch=false"))
    assert cfg.person_slow_factor == 1.0 and cfg.mpc.w_people == 0.5 and cfg.mpc.memory_vouch is False
    cfg = navigator_config(("guard.enabled=false", "route.clearance=0.5", "people.max_unseen=2"))
    assert cfg.guard.enabled is False and cfg.route.clearance == 0.5 and cfg.people.max_unseen == 2.0
    # optional fields: a float for one that is None, "none" for one whose type admits None
    cfg = navigator_config(("mpc.escape_slack=0.05", "mpc.hard_threshold=0.3"))
    assert cfg.mpc.escape_slack == 0.05 and cfg.mpc.hard_threshold == 0.3
    assert navigator_config(("mpc.escape_slack=None",)).mpc.escape_slack is None
    cfg = navigator_config(("acmap.collision_skirt_sigma=0.05",))
    assert cfg.acmap.collision_skirt_sigma == 0.05 and cfg.acmap.radius == NavigatorConfig().acmap.radius
    for bad, msg in (
        ("mpc.v_max=none", "not a valid float"),
        ("mpc.escape_slack=-1", "escape_slack"),
        ("nosuch.margin=1", "no section 'nosuch'"),
        ("guard.margin=-1", "margin"),
        ("no_such_field=1", "no field 'no_such_field'"),
        ("mpc.w_people=lots", "not a valid float"),
        ("person_slow_factor", "FIELD=VALUE"),
        ("memory_in_grid=sometimes", "memory_in_grid"),
        ("acmap.gamma=0.5", "gamma"),
        ("acmap.camera=none", "only bool, int, float and str"),
    ):
        with pytest.raises(SystemExit, match=msg):
            navigator_config((bad,))


def test_eval_selects_one_instruction_kind_and_refuses_an_unknown_one():
    import importlib.util

    import pytest

    spec = importlib.util.spec_from_file_location("eval_script", ROOT / "scripts" / "eval.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses resolve their module by name
    spec.loader.exec_module(mod)
    yields = mod.select_episodes("dynanav85", 0, None, "yield")
    assert len(yields) == 13 and {s.instruction for s in yields} == {"yield"}
    plain = mod.select_episodes("dynanav85", 1, None, "none")
    assert plain and all(s.instruction is None for s in plain)
    assert len(mod.select_episodes("dynanav85", 0, None, None)) == 85
    with pytest.raises(SystemExit, match="valid: forbidden_terrain, keep_away, none"):
        mod.select_episodes("dynanav85", 0, None, "dance")
