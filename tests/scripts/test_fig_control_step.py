import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))

import fig_control_step as MOD  # noqa: E402


def run(**ms):
    return {"stages": {k: {"median_ms": v} for k, v in ms.items()}}


STAGES = dict(scheduler=0.1, current_maps=5.0, grid=5.0, route=8.0, people=0.2, plan=9.0)


def test_runs_are_read_per_commit_in_order_and_drawn(tmp_path):
    record = {
        "runs": {"aaa": [run(**STAGES, **{MOD.STEP: 30.0})], "bbb": [run(**STAGES, **{MOD.STEP: 26.0})] * 2}
    }
    runs = MOD.load_runs(record)
    assert [lab for lab, _ in runs] == ["aaa\nrun 1", "bbb\nrun 1", "bbb\nrun 2"]
    assert runs[1][1][MOD.STEP] == 26.0 and runs[0][1]["route"] == 8.0
    out = MOD.draw(record, tmp_path / "f.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_record_without_runs_or_with_a_missing_stage_is_named():
    with pytest.raises(ValueError, match="runs"):
        MOD.load_runs({"stages": {}})
    with pytest.raises(ValueError, match="route"):
        MOD.load_runs({"runs": {"aaa": [run(scheduler=0.1, **{MOD.STEP: 1.0})]}})
