import importlib.util
import json
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "bench_grounding.py"


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location("bench_grounding", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses resolve annotations through sys.modules
    try:
        spec.loader.exec_module(mod)
        yield mod
    finally:
        sys.modules.pop(spec.name, None)


def test_bench_writes_the_table_and_json(bench, tmp_path, capsys):
    out = tmp_path / "b.json"
    args = bench.parse_args(
        ["--frames-per-scene", "1", "--repeats", "2", "--model-repeats", "1", "--out", str(out)]
    )
    res = bench.main(args)
    data = json.loads(out.read_text())
    assert data["frames"] == 4 == res["frames"]
    sim = data["sim"]
    assert {"sim segment + detect (target <= 2 ms)", "current frame: segment + re-detect + match"} <= set(sim)
    for r in [*sim.values(), *data["models"].values()]:
        assert 0 < r["median_ms"] <= r["max_ms"]
    assert {r["model"] for r in data["models"].values()} == {"tiny random"}
    assert "sim segment + detect" in capsys.readouterr().out


def test_bench_rejects_bad_arguments(bench):
    with pytest.raises(SystemExit):
        bench.parse_args(["--repeats", "0"])
