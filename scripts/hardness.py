"""Hardness report of a suite: is the benchmark as hard as the protocol demands?

    python scripts/hardness.py --suite=dynanav85 [--seed-offset=S] --expert=DIR
                               --expert-no-instruction=DIR --goal=DIR [--out=FILE.json]

The DIRs are `scripts/eval.py` outputs of those methods on the same suite and offset.
Checks (targets of the protocol):
  * straight line to the goal blocked (robot half-width clearance)      >= 70% of episodes
  * a pedestrian came within 1 m of the expert's path                    >= 50%
  * episodes with an instruction                                         >= 60%, >= 8 of each kind
  * instructed episodes the expert *without* the instruction violates     >= 70%
  * `goal` (pure pursuit) success rate                                    <= 25%
and prints the distributions of scene size, obstacle density and people per episode.
"""

from __future__ import annotations

import argparse
import collections
import json
import math
from pathlib import Path

import numpy as np

from envs.geometry import segment_blocked
from envs.protocol import SUITES, episode_layout, load_records, suite_episodes
from envs.robot import FOOTPRINT_RADIUS
from envs.scenes import INSTRUCTION_KINDS


def _records(d: str, suite: str, offset: int, method: str) -> dict[tuple[str, int], dict]:
    """`method`'s records of the run in folder `d` on `suite` at `offset`; a run of another
    method or suite is refused (the three folders are easy to pass in the wrong slots, and
    dynanav85r1 holds dynanav85's layouts)."""
    all_recs = load_records(Path(d) / "episodes.jsonl")
    suites = sorted({k[0] for k in all_recs} - {suite})
    if suites:
        raise SystemExit(f"{d} holds records of suite {', '.join(suites)}, not {suite}")
    recs = {(k[2], k[3]): r for k, r in all_recs.items() if k[1] == offset}
    other = sorted({str(r.get("method")) for r in recs.values()} - {method})
    if other:
        raise SystemExit(f"{d} holds records of {', '.join(other)}, not {method}")
    return recs


def _dist(xs: list[float]) -> dict[str, float]:
    a = np.asarray(xs, float)
    return {
        "min": float(a.min()),
        "median": float(np.median(a)),
        "mean": float(a.mean()),
        "max": float(a.max()),
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--suite", default="dynanav85")
    p.add_argument("--seed-offset", dest="offset", type=int, default=0)
    p.add_argument("--expert", required=True)
    p.add_argument("--expert-no-instruction", dest="expert_ni", required=True)
    p.add_argument("--goal", required=True)
    p.add_argument("--out", default=None)
    a = p.parse_args()
    if a.suite not in SUITES:
        p.error(f"unknown --suite {a.suite!r}; valid: {', '.join(SUITES)}")
    specs = suite_episodes(a.suite, a.offset)
    try:
        ex = _records(a.expert, a.suite, a.offset, "expert")
        ni = _records(a.expert_ni, a.suite, a.offset, "expert_no_instruction")
        go = _records(a.goal, a.suite, a.offset, "goal")
    except (FileNotFoundError, ValueError) as e:
        raise SystemExit(str(e)) from e
    missing = [
        s
        for s in specs
        if (s.family, s.index) not in ex or (s.family, s.index) not in ni or (s.family, s.index) not in go
    ]
    if missing:
        raise SystemExit(
            f"{len(missing)} episodes missing from the eval dirs "
            "(run scripts/eval.py on the full suite first)"
        )
    blocked, near, kinds, violated, areas, density, people = [], [], collections.Counter(), [], [], [], []
    for s in specs:
        lay = episode_layout(s)
        key = (s.family, s.index)
        blocked.append(segment_blocked(lay.footprints(), lay.start[:2], lay.goal, FOOTPRINT_RADIUS))
        near.append(bool(ex[key]["ped_near_path"]))
        if lay.instruction is not None:
            kinds[lay.instruction.kind] += 1
            violated.append(ni[key]["compliant"] is False)
        xmin, xmax, ymin, ymax = lay.bounds
        area = (xmax - xmin) * (ymax - ymin)
        areas.append(area)
        foot = sum(
            b.size[0] * b.size[1] if b.shape == "box" else math.pi * b.size[0] ** 2 for b in lay.bodies
        )
        density.append(100.0 * foot / area)
        people.append(len(lay.pedestrians))
    n = len(specs)
    report = {
        "suite": a.suite,
        "seed_offset": a.offset,
        "episodes": n,
        "straight_line_blocked_pct": float(100.0 * np.mean(blocked)),
        "pedestrian_within_1m_of_expert_path_pct": float(100.0 * np.mean(near)),
        "instructed_pct": 100.0 * sum(kinds.values()) / n,
        "instruction_kinds": {k: kinds.get(k, 0) for k in INSTRUCTION_KINDS},
        "expert_without_instruction_violates_pct": float(100.0 * np.mean(violated)) if violated else None,
        "goal_SR_pct": float(100.0 * np.mean([go[(s.family, s.index)]["success"] for s in specs])),
        "scene_area_m2": _dist(areas),
        "obstacle_footprint_pct": _dist(density),
        "people_per_episode": _dist(people),
    }
    checks = {
        "straight_line_blocked_pct >= 70": report["straight_line_blocked_pct"] >= 70,
        "pedestrian_within_1m_of_expert_path_pct >= 50": report["pedestrian_within_1m_of_expert_path_pct"]
        >= 50,
        "instructed_pct >= 60": report["instructed_pct"] >= 60,
        ">= 8 episodes of each instruction kind": min(report["instruction_kinds"].values()) >= 8,
        "expert_without_instruction_violates_pct >= 70": (
            report["expert_without_instruction_violates_pct"] or 0
        )
        >= 70,
        "goal_SR_pct <= 25": report["goal_SR_pct"] <= 25,
    }
    report["checks"] = {k: bool(v) for k, v in checks.items()}
    print(json.dumps(report, indent=2))
    if a.out:
        Path(a.out).write_text(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
