"""Control-step latency of the training-free navigator, measured through the runtime.

Runs RECAST-MPC (the benchmark configuration: oracle judge with default noise, latency 2-6 Δ,
simulator grounding, default MPC) with ONE torch thread on the first `--steps` env steps of
a few `dynanav85` episodes and reports, per Δ decision, the median of each stage recorded by
the navigator: the scheduler tick, the current-frame refresh (re-detection, matching,
segmentation, M^T/M^C, M_score,cur), the MPC grid (pivot carried + depth obstacles), the
route memory (record + Dijkstra + field), the person tracker, the plan (MPPI + veto + rules)
and the whole decision less the pivot-map build (the control step), plus the pivot-map build
that runs when a new answer arrives. The env's own time is excluded, and so are the decisions
of the survey turn (`NavigatorConfig.survey`: no MPC runs while the robot turns on the spot).

    python scripts/bench_control.py [--episodes 8] [--steps 300] [--out outputs/bench_control.json]
                                    [--instruction keep_away]

`--instruction` restricts it to the first episodes with that instruction kind (the cost of a
stage that only such episodes pay, e.g. the keep-away zones).
"""

from __future__ import annotations

import argparse
import json
import logging
import statistics
from dataclasses import dataclass
from pathlib import Path

import torch
from tqdm import tqdm

from envs.protocol import episode_env, episode_layout, suite_episodes
from recast_policy.perception import frame_from_env
from recast_policy.runtime.method import RecastMPCMethod
from recast_policy.utils.machine import machine_info

log = logging.getLogger("bench_control")


@dataclass
class Args:
    episodes: int = 8
    steps: int = 300
    out: str = "outputs/bench_control.json"
    instruction: str | None = None
    """Only episodes with this instruction kind (e.g. keep_away), the first `episodes` of them."""


def main(args: Args) -> dict:
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    logging.getLogger("recast_policy").setLevel(logging.WARNING)
    torch.set_num_threads(1)
    stages: dict[str, list[float]] = {}
    if args.instruction is None:
        specs = suite_episodes("dynanav85", 0, limit=args.episodes)
    else:
        specs = [
            s
            for s in suite_episodes("dynanav85", 0)
            if (ins := episode_layout(s).instruction) is not None and ins.kind == args.instruction
        ][: args.episodes]
        if not specs:
            raise SystemExit(f"no dynanav85 episode has the instruction kind {args.instruction!r}")
    for spec in tqdm(specs, desc="bench_control"):
        env = episode_env(spec)
        method = RecastMPCMethod()
        obs, info = env.reset(options={"layout": episode_layout(spec)})
        method.reset(obs, info)
        for _ in range(args.steps):
            last = method.nav.record
            action = method.nav.act(frame_from_env(obs, info))
            rec = method.nav.record
            if rec is not last and "plan" in rec.timings_ms:
                t = rec.timings_ms
                # Everything of the decision except the pivot-map build (once per answer).
                step = t["total"] - t.get("pivot_maps", 0.0)
                stages.setdefault("control step (target <= 30 ms)", []).append(step)
                for k in ("scheduler", "current_maps", "grid", "route", "people", "plan", "pivot_maps"):
                    if k in t:
                        stages.setdefault(k, []).append(t[k])
            obs, _, term, trunc, info = env.step(action)
            if term or trunc:
                break
        env.close()
    result = {
        k: {"median_ms": statistics.median(v), "p90_ms": sorted(v)[int(0.9 * (len(v) - 1))], "n": len(v)}
        for k, v in stages.items()
    }
    for k, v in result.items():
        log.info("%-32s median %6.2f ms   p90 %6.2f ms   (n=%d)", k, v["median_ms"], v["p90_ms"], v["n"])
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"threads": 1, "machine": machine_info(), "stages": result}, indent=2))
    log.info("wrote %s", out)
    return result


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--episodes", type=int, default=Args.episodes)
    p.add_argument("--steps", type=int, default=Args.steps)
    p.add_argument("--out", default=Args.out)
    p.add_argument("--instruction", default=None, help="only episodes with this instruction kind")
    a = p.parse_args()
    if a.episodes < 1 or a.steps < 1:
        p.error(f"--episodes and --steps must be >= 1, got {a.episodes} and {a.steps}")
    main(Args(**vars(a)))
