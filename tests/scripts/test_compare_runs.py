import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))

import compare_runs  # noqa: E402


def _write(
    path: Path,
    outcomes: list[tuple[bool, bool, bool | None]],
    suite: str = "dynanav85",
    digest: str | None = None,
) -> None:
    path.mkdir(parents=True, exist_ok=True)
    keys = ("success", "collision", "compliant")
    lines = []
    for i, values in enumerate(outcomes):
        rec = {
            "suite": suite,
            "offset": 0,
            "family": "office",
            "index": i,
            **dict(zip(keys, values, strict=True)),
        }
        if digest is not None:
            rec["layout_digest"] = f"{digest}{i}"
        rec["instruction"] = None if values[2] is None else "yield"
        lines.append(json.dumps(rec))
    (path / "episodes.jsonl").write_text("\n".join(lines) + "\n")


def test_the_paired_report_counts_flips_and_names_the_changed_episodes(tmp_path):
    a = [(True, True, True), (False, True, None), (True, False, False), (True, False, None)]
    _write(tmp_path / "a", a)
    _write(tmp_path / "b", [(True, True, True), (True, False, None), (False, False, True)])
    report = compare_runs.main([str(tmp_path / "a"), str(tmp_path / "b" / "episodes.jsonl")])
    assert report.startswith("3 paired episodes.")  # office 3 is only in run a
    sr = next(line for line in report.splitlines() if line.startswith("| SR |"))
    # SR: both 1, A only 1 (office 2), B only 1 (office 1): p = 1.
    assert sr.split("|")[5:8] == [" 1 ", " 1 ", " 1.000 "]
    comp = next(line for line in report.splitlines() if line.startswith("| compliance |"))
    assert comp.split("|")[2] == " 2 "  # the two instructed episodes
    assert "- office 1 (offset 0, none): SR False -> True; CR True -> False" in report
    assert "office 0 " not in report.split("Changed episodes")[1]


def test_the_collision_rate_is_also_compared_on_the_episodes_both_runs_completed(tmp_path):
    # Run a fails often and collides only where it succeeds; b succeeds everywhere.
    a = [(True, True, None), (False, False, None), (False, False, None), (True, False, None)]
    b = [(True, True, None), (True, True, None), (True, True, None), (True, True, None)]
    _write(tmp_path / "a", a)
    _write(tmp_path / "b", b)
    for path, times in (
        (tmp_path / "a", (10.0, 60.0, 60.0, 20.0)),
        (tmp_path / "b", (30.0, 30.0, 30.0, 50.0)),
    ):
        lines = (path / "episodes.jsonl").read_text().splitlines()
        recs = [
            {**json.loads(line), "time": t, "path_length": 2 * t}
            for line, t in zip(lines, times, strict=True)
        ]
        (path / "episodes.jsonl").write_text("".join(json.dumps(r) + "\n" for r in recs))
    report = compare_runs.main([str(tmp_path / "a"), str(tmp_path / "b")])
    assert "On the 2 episodes both runs completed:" in report  # office 0 and office 3
    part = report.split("both runs completed:")[1]
    row_a = next(line for line in part.splitlines() if line.startswith("| A |")).split("|")
    row_b = next(line for line in part.splitlines() if line.startswith("| B |")).split("|")
    assert [row_a[2], row_a[4], row_a[5]] == [" 50.0 ", " 15.0 ", " 30.0 "]
    assert [row_b[2], row_b[4], row_b[5]] == [" 100.0 ", " 40.0 ", " 80.0 "]
    assert "CR: A only 0, B only 1, McNemar p 1.000." in part
    _write(tmp_path / "c", [(False, False, None)] * 4)
    none = compare_runs.main([str(tmp_path / "a"), str(tmp_path / "c")])
    assert "On the 0 episodes both runs completed:" in none and "median time" not in none


def test_bad_inputs_get_errors_that_name_the_problem(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"no episodes\.jsonl"):
        compare_runs.load(str(tmp_path / "missing"))
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "episodes.jsonl").write_text('{"suite": "dynanav85"}\n')
    with pytest.raises(ValueError, match="line 1 is not an episode record"):
        compare_runs.load(str(tmp_path / "bad"))
    rec = {"suite": "dynanav85", "offset": 0, "family": "office", "index": 3}
    (tmp_path / "bad" / "episodes.jsonl").write_text(
        json.dumps({**rec, "method": "goal"}) + "\n" + json.dumps({**rec, "method": "dwa"}) + "\n"
    )
    with pytest.raises(ValueError, match="line 2: office 3 of offset 0 again, by method 'dwa' after 'goal'"):
        compare_runs.load(str(tmp_path / "bad"))
    _write(tmp_path / "a", [(True, False, None)])
    (tmp_path / "c").mkdir()
    (tmp_path / "c" / "episodes.jsonl").write_text(
        json.dumps({"suite": "other", "offset": 0, "family": "office", "index": 0, "success": True}) + "\n"
    )
    r = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "compare_runs.py"), str(tmp_path / "a"), str(tmp_path / "c")],
        capture_output=True, text=True, cwd=ROOT,
    )  # fmt: skip
    assert r.returncode != 0 and "share no episode" in r.stderr


def test_the_report_splits_cr_exposure_and_time_by_instruction(tmp_path):
    _write(tmp_path / "a", [(True, True, True), (True, False, None), (True, True, False)])
    _write(tmp_path / "b", [(True, False, True), (True, False, None), (True, True, True)])
    for path, exposure in ((tmp_path / "a", (4.0, 1.0, 3.0)), (tmp_path / "b", (1.0, 1.0, 2.0))):
        lines = (path / "episodes.jsonl").read_text().splitlines()
        recs = [
            {**json.loads(line), "exposure": e, "time": 10.0} for line, e in zip(lines, exposure, strict=True)
        ]
        (path / "episodes.jsonl").write_text("\n".join(json.dumps(r) for r in recs) + "\n")
    report = compare_runs.main([str(tmp_path / "a"), str(tmp_path / "b")])
    rows = {
        line.split("|")[1].strip(): line.split("|")[2:-1]
        for line in report.splitlines()
        if line.startswith("| ")
    }
    # yield: office 0 and 2; CR A 100 (both collide), B 50; exposure A 3.5, B 1.5
    assert [c.strip() for c in rows["yield"]] == ["2", "100.0", "50.0", "3.5", "1.5", "10.0", "10.0"]
    assert [c.strip() for c in rows["none"]][:3] == ["1", "0.0", "0.0"]
    assert [c.strip() for c in rows["all"]][:5] == ["3", "66.7", "33.3", "2.7", "1.3"]
    assert "mean -1.33 s, median -1.00 s; lower in B on 2, higher on 0." in report
    # office 0 holds 3 of the 4 s of difference, office 2 the other 1
    assert "The 3 largest exposure differences (A - B) hold 100 % of the total:" in report
    gaps = report.split("largest exposure differences")[1].splitlines()[2:]
    assert gaps[0].startswith("- office 0 (offset 0, yield): 4.0 s against 1.0 s")


def test_records_without_exposure_show_a_dash(tmp_path):
    _write(tmp_path / "a", [(True, True, None)])
    _write(tmp_path / "b", [(True, False, None)])
    report = compare_runs.main([str(tmp_path / "a"), str(tmp_path / "b")])
    row = next(line for line in report.splitlines() if line.startswith("| all |"))
    assert [c.strip() for c in row.split("|")[2:-1]] == ["1", "100.0", "0.0", "-", "-", "-", "-"]
    assert "Exposure, B - A" not in report


def test_the_instruction_kind_comes_from_whichever_record_carries_it(tmp_path):
    _write(tmp_path / "b", [(True, True, True), (True, False, None)])
    lines = [json.loads(line) for line in (tmp_path / "b" / "episodes.jsonl").read_text().splitlines()]
    (tmp_path / "a").mkdir()
    bare = [{k: v for k, v in r.items() if k != "instruction"} for r in lines]  # an old diag record
    (tmp_path / "a" / "episodes.jsonl").write_text("\n".join(json.dumps(r) for r in bare) + "\n")
    report = compare_runs.main([str(tmp_path / "a"), str(tmp_path / "b")])
    assert "| yield | 1 |" in report and "| none | 1 |" in report


def test_a_changed_collision_names_when_the_first_collision_with_a_person_began():
    def rec(i, hits):
        return {"suite": "s", "offset": 0, "family": "office", "index": i, "success": True,
                "collision": bool(hits), "compliant": None, "collisions": hits}  # fmt: skip

    person = {"t": 9.5, "kind": "person", "where": [0.0, 0.0]}
    contact = {"t": 2.0, "kind": "contact", "where": [0.0, 0.0]}
    a = {("s", 0, "office", i): rec(i, []) for i in range(3)}
    a[("s", 0, "office", 3)] = rec(3, [{**person, "t": 4.0}])
    b = {
        ("s", 0, "office", 0): rec(0, [{**person, "t": 12.0}, {**person, "t": 1.5}]),
        ("s", 0, "office", 1): rec(1, [contact]),
        ("s", 0, "office", 2): rec(2, [person]),
        ("s", 0, "office", 3): rec(3, []),
    }
    assert compare_runs.first_person_hit(b[("s", 0, "office", 0)]) == 1.5
    assert compare_runs.first_person_hit(b[("s", 0, "office", 1)]) is None  # a contact, no person
    assert compare_runs.first_person_hit({"collision": True}) is None  # diag_plan_time's records
    report = compare_runs.compare(a, b)
    assert "- office 0 (offset 0, none): CR False -> True (first with a person at 1.5 s)" in report
    assert "- office 1 (offset 0, none): CR False -> True\n" in report
    assert "- office 3 (offset 0, none): CR True -> False (first with a person at 4.0 s)" in report
    assert "in the 3 episodes only B collides in (2 with a person; median 5.5 s): 1.5, 9.5 s." in report
    assert "in the 1 episodes only A collides in (1 with a person; median 4.0 s): 4.0 s." in report


def test_a_suite_drawing_anothers_layouts_pairs_with_it_layout_by_layout(tmp_path):
    _write(tmp_path / "a", [(True, True, None), (True, False, None)], digest="d")
    _write(tmp_path / "b", [(True, False, None), (True, False, None)], suite="dynanav85r1", digest="d")
    report = compare_runs.main([str(tmp_path / "a"), str(tmp_path / "b")])
    assert report.startswith("2 paired episodes. Suites: A dynanav85, B dynanav85r1.")
    assert "office 0 (offset 0, none): CR True -> False" in report
    both = tmp_path / "both" / "episodes.jsonl"
    both.parent.mkdir()
    both.write_text(
        (tmp_path / "a" / "episodes.jsonl").read_text() + (tmp_path / "b" / "episodes.jsonl").read_text()
    )
    with pytest.raises(ValueError, match=r"office 0 of offset 0 under two suites \(dynanav85, dynanav85r1\)"):
        compare_runs.load(both)
    _write(tmp_path / "c", [(True, False, None)], suite="dynanav85r1", digest="other")
    assert "The layout digests differ on 1 " in compare_runs.main([str(tmp_path / "a"), str(tmp_path / "c")])
    assert "digests differ" not in report
