import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))

import fig_exposure as mod  # noqa: E402


def _write(path: Path, episodes: list[dict]) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    lines = [
        json.dumps({"suite": "dynanav85", "offset": 0, "family": "office", "index": i, **e})
        for i, e in enumerate(episodes)
    ]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_a_run_point_counts_cr_exposure_and_collisions_per_exposed_second(tmp_path):
    hit = {"kind": "person", "t": 1.0}
    p = _write(
        tmp_path / "mpc.episodes.jsonl",
        [
            {"collision": True, "collisions": [hit, hit, {"kind": "contact"}], "exposure": 6.0},
            {"collision": False, "collisions": [], "exposure": 2.0},
        ],
    )
    got = mod.run_point(p)
    assert got["run"] == "mpc" and got["episodes"] == 2 and got["offsets"] == [0]
    assert got["CR"] == 50.0 and got["exposure"] == 4.0
    assert got["person_collisions"] == 2 and got["per_exposed_second"] == 0.25  # 2 in 8 s
    assert got["exposure_ignoring"] is None  # records from before session 42
    r = _write(
        tmp_path / "new.episodes.jsonl", [{"collision": False, "exposure": 3.0, "exposure_ignoring": 1.0}]
    )
    assert mod.run_point(r)["exposure_ignoring"] == 1.0
    assert "| new | 0 | 1 | 3.00 | 1.00 | 0.0 |" in mod.table([mod.run_point(r)])
    # diag_plan_time's records count the onsets per rule instead
    onsets = {"GO: as planned": 3}
    q = _write(
        tmp_path / "d" / "episodes.jsonl",
        [{"collision": True, "exposure": 1.0, "rules_person_collisions": onsets}],
    )
    assert mod.run_point(q)["person_collisions"] == 3 and mod.run_point(q)["run"] == "d"


def test_a_run_without_exposure_is_refused_by_name(tmp_path):
    p = _write(tmp_path / "old.episodes.jsonl", [{"collision": True, "collisions": []}])
    with pytest.raises(ValueError, match=r"old\.episodes\.jsonl: 1 of 1 episodes carry no exposure"):
        mod.run_point(p)
    # and so is it through the command line, before any figure is drawn
    with pytest.raises(ValueError, match="carry no exposure"):
        mod.main([str(p), "--out", str(tmp_path / "fig.png")])
    assert not (tmp_path / "fig.png").exists()


def test_the_figure_the_table_and_the_numbers_are_written(tmp_path):
    a = _write(
        tmp_path / "expert_cv.episodes.jsonl", [{"collision": False, "collisions": [], "exposure": 1.0}]
    )
    b = _write(tmp_path / "mpc.episodes.jsonl", [{"collision": True, "collisions": [{"kind": "person"}],
                                                 "exposure": 5.0}])  # fmt: skip
    out = tmp_path / "fig" / "exposure.png"
    points = mod.main([str(a), str(b), "--out", str(out)])
    assert [p["run"] for p in points] == ["expert_cv", "mpc"]
    assert out.stat().st_size > 1000
    md = out.with_suffix(".md").read_text()
    assert md.index("| expert_cv |") < md.index("| mpc |")  # by exposure
    assert json.loads(out.with_suffix(".json").read_text())[1]["CR"] == 100.0
    assert mod.family("expert_cv_camera_map")[0].startswith("privileged") and mod.family("dwa")[0] == "dwa"
    assert mod.family("mpc_slow_yield_only")[0].startswith("RECAST")


def test_the_expert_line_is_fitted_over_the_expert_runs_only():
    pts = [
        {"run": "expert_cv", "exposure": 1.0, "CR": 20.0},
        {"run": "expert_cv_slow", "exposure": 3.0, "CR": 40.0},
        {"run": "mpc", "exposure": 8.0, "CR": 0.0},
    ]
    a, b = mod.expert_line(pts)
    assert a == pytest.approx(10.0) and b == pytest.approx(10.0)
    assert mod.expert_line(pts[:1] + pts[2:]) is None
    pts = [
        {**p, "offsets": [0], "episodes": 1, "person_collisions": 0, "per_exposed_second": 0.0} for p in pts
    ]
    assert "on that line CR 25 % sits at 1.50 s" in mod.table(pts)


def test_the_default_runs_are_whole_offsets_with_exposure(tmp_path):
    ep = {"collision": False, "collisions": [], "exposure": 1.0}
    d = tmp_path / "docs" / "results" / "dynanav85_epyc"
    _write(d / "whole.episodes.jsonl", [ep] * 3)
    _write(d / "one_kind.episodes.jsonl", [ep] * 2)  # a run kept to one instruction kind
    _write(d / "old.episodes.jsonl", [{"collision": False, "collisions": []}] * 3)
    (d / "other.episodes.jsonl").write_text('{"t": 1.0}\n')  # not an episode record
    assert [p.name for p in mod.default_runs(tmp_path, episodes=3)] == ["whole.episodes.jsonl"]


def test_collision_counts_of_two_event_rules_are_told_apart_and_never_summed(tmp_path):
    hit = {"kind": "person", "t": 1.0}
    old = _write(tmp_path / "old.episodes.jsonl", [{"collision": True, "collisions": [hit], "exposure": 2.0}])
    new = _write(
        tmp_path / "new.episodes.jsonl",
        [{"collision": True, "collisions": [hit, hit], "exposure": 2.0, "collision_events": 2}],
    )
    points = [mod.run_point(old), mod.run_point(new)]
    assert [p["collision_events"] for p in points] == [1, 2]
    lines = mod.table(points).splitlines()
    rows = {line.split("|")[1].strip(): line for line in lines if line.startswith("| ")}
    assert "| 2* | 1.0* |" in rows["new"] and "| 1 | 0.5 |" in rows["old"]
    assert "counted one event per person" in mod.table(points)
    mixed = _write(
        tmp_path / "mixed.episodes.jsonl",
        [
            {"collision": True, "collisions": [hit], "exposure": 2.0},
            {"collision": True, "collisions": [hit], "exposure": 2.0, "collision_events": 2},
        ],
    )
    with pytest.raises(ValueError, match=r"two collision-event rules \(\[1, 2\]\)"):
        mod.run_point(mixed)
