"""Diagnostic: how long RECAST-MPC's route memory finds no route, and what walls it in.

    python scripts/diag_route.py --suite=dynanav85 [--seed-offset=S] [--limit=N] \\
        [--workers=W] --out=outputs/diag/route

Runs RECAST-MPC at its defaults (the oracle judge at noise x1, lag 2-6 Δ, as `scripts/eval.py
--method=mpc`) and, per Δ decision after the first answer, notes whether the route memory
(`recast_policy.planning.route`) gave a route. With none, the planner aims at the goal's
bearing, often into a wall. At the first decision of each outage that has lasted
`PROBE_AFTER` seconds, it asks the memory again with one thing relaxed at a time, without
changing it:

* `semantic`: the cells the map's score blocked (M_score,cur below tau: forbidden ground, a
  far door smoothed below tau, the ring of a person's M^C hole left behind) counted as never
  seen;
* `near_robot`: every cell within `NEAR` m of the robot passable (walled in close by).

Measured at session 10's defaults on the frozen dynanav85, offset 0 (session 11;
docs/results/dynanav85/diag_route.*): 14 of 85 episodes have an outage, 11 of them one of
5 s or more, and all 11 failed (of the 26 failures); 8 of the 11 are yield episodes. Every
one of the 16 probes opened a route by forgetting the score's blocks, 12 by freeing the
robot's surroundings. Under a yield instruction people's M^C holes take the instruction's
distance (1.5 m: the score stays below tau out to about 2 m) while the memory keeps out only
`RouteConfig.person_clearance` (1 m) round each person, so a ring of blocked ground outlives
the people round the robot. Keeping each person's whole hole out of the memory ended the
outages of hospital 2 and warehouse 12 (32 and 51 s to none) but, over the suite, lowered
compliance to 79.7 against 90.6 (8 episodes lost, 1 won, p = 0.039) with SR 67.1; it was
not adopted.

Writes DIR/episodes.jsonl (one line per episode, appended as episodes finish; a rerun skips
the episodes it lists) and DIR/summary.json.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import multiprocessing as mp
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parent))
import eval as ev  # noqa: F401  (registers the mpc method)

from envs.layout import SceneLayout
from envs.protocol import SUITES, EpisodeSpec, episode_env, episode_layout, suite_episodes
from recast_policy.planning.route import BLOCKED, UNKNOWN, RouteMemory

PROBE_AFTER = 3.0
"""Seconds an outage lasts before the memory is probed (once per outage)."""
NEAR = 1.2
"""Metres round the robot made passable by the `near_robot` probe."""
LONG = 5.0
"""Seconds: an outage this long counts as long in the summary."""


def stretches(no_route: Sequence[bool], dt: float) -> tuple[float, float, int]:
    """(total seconds without a route, longest stretch's seconds, number of stretches) of a
    per-decision flag sequence, `dt` seconds per decision."""
    total = longest = run = count = 0
    for flag in no_route:
        if flag:
            total, run = total + 1, run + 1
            count += run == 1
            longest = max(longest, run)
        else:
            run = 0
    return total * dt, longest * dt, count


def probe(memory: RouteMemory, pose: np.ndarray, goal: np.ndarray) -> dict[str, bool]:
    """Which single relaxation gives a route (module docstring); the memory is left as it was."""
    state = memory.state
    out = {}
    try:
        memory.state = np.where(memory.semantic & (state == BLOCKED), UNKNOWN, state).astype(state.dtype)
        out["semantic"] = memory.route(pose, goal) is not None
    finally:
        memory.state = state
    cfg = memory.cfg
    try:
        memory.cfg = dataclasses.replace(cfg, free_radius=max(cfg.free_radius, NEAR))
        out["near_robot"] = memory.route(pose, goal) is not None
    finally:
        memory.cfg = cfg
    return out


def outages_of(
    spec: EpisodeSpec, layout: SceneLayout | None = None, max_seconds: float | None = None
) -> dict:
    """Run one episode (the suite's layout of `spec`, or `layout`; to its end, or at most
    `max_seconds`) and describe its route outages."""
    import torch

    from envs.nav_env import DT  # DT: env seconds per step
    from recast_policy.runtime.method import RecastMPCMethod

    torch.set_num_threads(1)
    layout = layout or episode_layout(spec)
    env = episode_env(spec)
    method = RecastMPCMethod()
    obs, info = env.reset(options={"layout": layout})
    method.reset(obs, info)
    nav = method.nav
    assert nav is not None
    every = nav.cfg.steps_per_delta  # env steps per Δ decision
    delta = every * nav.cfg.env_dt
    flags: list[bool] = []
    probes: list[dict] = []
    steps, done, run = 0, False, 0
    while not done and (max_seconds is None or steps * DT < max_seconds):
        action = method.act(obs, info)
        obs, _, term, trunc, info = env.step(action)
        steps += 1
        done = term or trunc
        if steps % every or nav.pivot is None or nav.memory is None or nav.record is None:
            continue
        flag = nav.record.route is None
        flags.append(flag)
        run = run + 1 if flag else 0
        if run == round(PROBE_AFTER / delta):
            s = env.state
            pose = np.array([s.x, s.y, s.yaw])
            goal = np.asarray(layout.goal, float)
            probes.append({"t": round(steps * DT, 1), **probe(nav.memory, pose, goal)})
    env.close()
    total, longest, count = stretches(flags, delta)
    return {
        "suite": spec.suite,
        "offset": spec.offset,
        "family": spec.family,
        "index": spec.index,
        "instruction": spec.instruction,
        "success": bool(info.get("success", False)),
        "no_route_s": total,
        "longest_s": longest,
        "outages": count,
        "probes": probes,
    }


def summarize(records: Sequence[dict]) -> dict:
    """Counts over episodes: with an outage, with a long one, how many of those failed, and
    which probe opened a route."""
    long = [r for r in records if r["longest_s"] >= LONG]
    probes = [p for r in records for p in r["probes"]]
    return {
        "episodes": len(records),
        "with_outage": sum(r["outages"] > 0 for r in records),
        f"with_outage_ge_{LONG:g}s": len(long),
        "long_outage_failed": sum(not r["success"] for r in long),
        "failed": sum(not r["success"] for r in records),
        "long_outage_by_instruction": {
            k: sum((r["instruction"] or "none") == k for r in long)
            for k in sorted({r["instruction"] or "none" for r in long})
        },
        "probes": len(probes),
        "probe_opened_by_semantic": sum(p["semantic"] for p in probes),
        "probe_opened_by_near_robot": sum(p["near_robot"] for p in probes),
    }


def _work(spec: EpisodeSpec) -> dict:
    return outages_of(spec)


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--suite", default="dynanav85", choices=sorted(SUITES))
    ap.add_argument("--seed-offset", type=int, default=0)
    ap.add_argument("--limit", type=int, default=None)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--out", default="outputs/diag/route")
    a = ap.parse_args(argv)
    if a.workers < 1:
        raise SystemExit(f"--workers must be >= 1, got {a.workers}")
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "episodes.jsonl"
    lines = path.read_text().splitlines() if path.exists() else []
    done = [json.loads(line) for line in lines if line.strip()]
    for n, r in enumerate(done, 1):
        if (r.get("suite"), r.get("offset")) != (a.suite, a.seed_offset):
            raise SystemExit(
                f"{path}: record {n} is an episode of {r.get('suite')} offset {r.get('offset')}, "
                f"not {a.suite} offset {a.seed_offset}: use another --out"
            )
    seen = {(r["family"], r["index"]) for r in done}
    todo = [s for s in suite_episodes(a.suite, a.seed_offset, a.limit) if (s.family, s.index) not in seen]
    with path.open("a") as f:
        if a.workers == 1:
            results = map(_work, todo)
            pool = None
        else:
            pool = mp.get_context("spawn").Pool(a.workers)
            results = pool.imap_unordered(_work, todo)
        try:
            for rec in tqdm(results, total=len(todo), desc="diag_route"):
                f.write(json.dumps(rec) + "\n")
                f.flush()
                done.append(rec)
        finally:
            if pool is not None:
                pool.close()
                pool.join()
    summary = summarize(done)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(json.dumps(summary, indent=2))
    return summary


if __name__ == "__main__":
    main()
