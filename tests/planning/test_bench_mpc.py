import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_bench_mpc_writes_its_figures(tmp_path):
    out = tmp_path / "bench.json"
    cmd = [sys.executable, str(ROOT / "scripts" / "bench_mpc.py"), "--repeats=3", f"--out={out}"]
    proc = subprocess.run(cmd, check=True, capture_output=True, text=True, cwd=ROOT)
    res = json.loads(out.read_text())
    assert res["threads"] == 1 and res["repeats"] == 3 and res["plan_status"] == "GO"
    stages = res["median_ms"]
    assert "grid + plan + controller (target <= 15 ms)" in stages and "MPC solve (MPPI)" in stages
    assert all(v > 0 for v in stages.values()) and set(res["p90_ms"]) == set(stages)
    assert res["mpc_config"]["num_samples"] == 192
    assert "MPC solve" in proc.stdout
