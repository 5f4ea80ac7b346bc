import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))

import compare_runs  # noqa: E402


def _write(path: Path, outcomes: list[tuple[bool, bool, bool | None]]) -> None:
    path.mkdir(parents=True, exist_ok=True)
    keys = ("success", "collision", "compliant")
    lines = []
    for i, values in enumerate(outcomes):
        rec = {
            "suite": "dynanav85",
            "offset": 0,
            "family": "office",
            "index": i,
            **dict(zip(keys, values, strict=True)),
        }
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


def test_bad_inputs_get_errors_that_name_the_problem(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"no episodes\.jsonl"):
        compare_runs.load(str(tmp_path / "missing"))
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "episodes.jsonl").write_text('{"suite": "dynanav85"}\n')
    with pytest.raises(ValueError, match="line 1 is not an episode record"):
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
