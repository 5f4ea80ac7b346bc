"""Tune the `dwa` baseline's weights on a seed offset disjoint from the evaluation's.

    python scripts/tune_dwa.py [--seed-offset 1000] [--limit 8] [--workers 2]
                               [--velocity command|odometry] [--window SECONDS]

A small grid over (alpha, beta, gamma) of `DWAParams`; the best success rate wins (ties: the
lower collision rate). The chosen weights are then written into `DWAParams`' defaults (or, for
`--velocity odometry --window 0.1`, into `dwa_fox`'s) by hand, with the run that chose them
cited there, so evaluation never tunes on its own episodes.
"""

from __future__ import annotations

import argparse
import itertools
import json
import multiprocessing as mp

import numpy as np
from tqdm import tqdm

from envs.methods.dwa import VELOCITY_SOURCES, DWAParams
from envs.protocol import run_episode, suite_episodes


def _run(job):
    spec, kw = job
    return run_episode(spec, "dwa", method_kwargs=kw)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seed-offset", type=int, default=1000)
    p.add_argument("--limit", type=int, default=8)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--velocity", choices=VELOCITY_SOURCES, default="command", help="DWAParams.velocity")
    p.add_argument("--window", type=float, default=0.5, help="DWAParams.window, seconds")
    p.add_argument("--out", default="outputs/tune_dwa.json")
    a = p.parse_args()
    if a.seed_offset == 0:
        raise SystemExit("tune on an offset other than the evaluation's (0)")
    try:
        DWAParams(velocity=a.velocity, window=a.window)
    except ValueError as err:
        raise SystemExit(str(err)) from None
    specs = suite_episodes("dynanav85", a.seed_offset, a.limit)
    grid = [
        dict(alpha=al, beta=be, gamma=ga, velocity=a.velocity, window=a.window)
        for al, be, ga in itertools.product((0.6, 1.2), (0.3, 0.8), (0.1, 0.4))
    ]
    jobs = [(s, kw) for kw in grid for s in specs]
    with mp.get_context("fork").Pool(a.workers) as pool:
        recs = list(tqdm(pool.imap(_run, jobs), total=len(jobs), desc="tune dwa"))
    rows = []
    for i, kw in enumerate(grid):
        rs = recs[i * len(specs) : (i + 1) * len(specs)]
        rows.append(
            {
                **kw,
                "SR": 100 * np.mean([r["success"] for r in rs]),
                "CR": 100 * np.mean([r["collision"] for r in rs]),
            }
        )
    rows.sort(key=lambda r: (-r["SR"], r["CR"]))
    for r in rows:
        print(r)
    with open(a.out, "w") as f:
        json.dump(
            {
                "seed_offset": a.seed_offset,
                "limit": a.limit,
                "velocity": a.velocity,
                "window": a.window,
                "results": rows,
            },
            f,
            indent=2,
        )


if __name__ == "__main__":
    main()
