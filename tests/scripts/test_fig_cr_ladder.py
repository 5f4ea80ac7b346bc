import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))

import fig_cr_ladder as mod  # noqa: E402


def _write(path: Path, outcomes: list[tuple[bool, bool]]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    lines = [
        json.dumps(
            {"suite": "dynanav85", "offset": 0, "family": "office", "index": i, "success": s, "collision": c}
        )
        for i, (s, c) in enumerate(outcomes)
    ]
    path.write_text("\n".join(lines) + "\n")


def test_a_rung_reads_its_records_cr_and_wilson_interval_and_a_missing_one_is_named(tmp_path):
    _write(tmp_path / "a" / "run.episodes.jsonl", [(True, True), (True, False), (False, True), (True, False)])
    row = mod.rung_row(mod.Rung("a rung", "a group", "a/run.episodes.jsonl"), root=tmp_path)
    assert row["episodes"] == 4 and row["CR"] == 50.0 and row["SR"] == 75.0
    assert 0.0 < row["lo"] < 50.0 < row["hi"] < 100.0
    with pytest.raises(FileNotFoundError, match="rung 'gone'"):
        mod.rung_row(mod.Rung("gone", "g", "b/none.episodes.jsonl"), root=tmp_path)
    (tmp_path / "c").mkdir()
    (tmp_path / "c" / "empty.episodes.jsonl").write_text("")
    with pytest.raises(ValueError, match="holds no episode"):
        mod.rung_row(mod.Rung("empty", "g", "c/empty.episodes.jsonl"), root=tmp_path)
    text = mod.table([row], dwa=40.0)
    assert "| a group | a rung | 4 | 75.0 | 50.0 |" in text and "`dwa`: CR 40.0 %" in text
    out = mod.draw([row, {**row, "group": "other", "label": "b"}], tmp_path / "f.png", dwa=40.0)
    assert out.exists() and out.stat().st_size > 1000


def test_every_rung_of_the_figure_has_its_record_in_the_repository():
    for rung in mod.RUNGS:
        assert (mod.RESULTS / rung.record).exists(), rung.record
    assert (mod.RESULTS / mod.DWA).exists()
