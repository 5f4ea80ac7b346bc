"""Environment speed: env steps per second on one core, 224x224 render included.

    python scripts/bench_env.py [--suite dynanav85] [--limit 85] [--steps 150]

For each episode of the suite, steps the environment `--steps` times under the `goal`
method's commands (the method's own time is not counted) and reports, over episodes, the
median steps/s and the 5th percentile (the 95th percentile of per-step cost), overall and per
scene. Targets: median >= 60, 5th percentile >= 40. Run it alone: another busy core skews it.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from tqdm import tqdm

from envs.methods import make_method
from envs.protocol import SUITES, episode_env, episode_layout, suite_episodes


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--suite", default="dynanav85")
    p.add_argument("--limit", type=int, default=None)
    p.add_argument("--steps", type=int, default=150)
    p.add_argument("--json", default=None)
    a = p.parse_args()
    if a.steps < 1 or (a.limit is not None and a.limit < 1):
        p.error(f"--steps and --limit must be >= 1, got {a.steps} and {a.limit}")
    if a.suite not in SUITES:
        p.error(f"unknown --suite {a.suite!r}; valid: {', '.join(SUITES)}")
    rates: dict[str, list[float]] = {}
    for spec in tqdm(suite_episodes(a.suite, 0, a.limit), desc="bench env"):
        env = episode_env(spec)
        obs, info = env.reset(options={"layout": episode_layout(spec)})
        method = make_method("goal")
        method.reset(obs, info)
        spent, n = 0.0, 0
        for _ in range(a.steps):
            act = method.act(obs, info)
            t0 = time.perf_counter()
            obs, _, term, trunc, info = env.step(act)
            spent += time.perf_counter() - t0
            n += 1
            if term or trunc:
                break
        env.close()
        rates.setdefault(spec.family, []).append(n / spent)
    allr = [r for v in rates.values() for r in v]
    out = {
        f: {"median": float(np.median(v)), "p5": float(np.percentile(v, 5)), "episodes": len(v)}
        for f, v in rates.items()
    }
    out["overall"] = {
        "median": float(np.median(allr)),
        "p5": float(np.percentile(allr, 5)),
        "episodes": len(allr),
    }
    for k, v in out.items():
        print(
            f"{k:<10s} median {v['median']:6.1f} steps/s   5th percentile {v['p5']:6.1f} steps/s "
            f"  ({v['episodes']} episodes)"
        )
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=2)


if __name__ == "__main__":
    main()
