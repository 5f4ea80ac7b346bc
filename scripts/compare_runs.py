"""Compare two evaluation runs on the same episodes, paired (`envs.stats`).

    python scripts/compare_runs.py A B [--out FILE]

A and B are `scripts/eval.py` output folders or their `episodes.jsonl` files. Episodes are
paired by (suite, offset, family, index), a suite that draws another's layouts
(`envs.protocol.SUITE_LAYOUTS`: dynanav85r1) standing for that suite, so the same layout under
two dynamics pairs too; only episodes both runs hold count. For success,
collision and compliance (instructed episodes only) it prints how many episodes each run alone
got, the exact McNemar p-value of the difference and the rates with their 95 % Wilson
intervals, then every episode whose outcome changed. A p-value well above 0.05 says the two
runs differ by no more than the churn of flipped episodes would give by chance.

It also compares the collision rate on the episodes *both* runs completed, with each run's
median time and path length there. A run's CR counts every episode, so a method that fails
often can score a lower CR partly because a robot stuck against a wall meets fewer people
(session 35, `dwa` on dynanav85 offsets 1, 3, 8 and 9: CR 39.6 % over its 212 failures,
50.0 % over its 128 successes); on episodes both completed, both crossed the same scene
from start to goal.

Per instruction kind it gives both runs' CR, mean exposure and mean time, and over all
episodes the paired exposure difference (`_by_instruction`). A changed collision outcome names
the time of that episode's first collision with a person, and the report ends with those times
for the episodes only one run collides in: whether a change acts at once (a collision while the
robot waits at the start) or through the meetings it moves later on.
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

from envs.protocol import SUITE_LAYOUTS, load_records
from envs.stats import paired_count, wilson_interval

OUTCOMES = (("success", "SR"), ("collision", "CR"), ("compliant", "compliance"))


def load(path: str | Path) -> dict[tuple, dict]:
    """A run's records (`load_records`) by (layout suite, offset, family, index): a suite that
    draws another suite's layouts is keyed as that suite, so their episodes pair. A file holding
    one layout under two suites is refused."""
    out: dict[tuple, dict] = {}
    for (suite, *rest), rec in load_records(path).items():
        key = (SUITE_LAYOUTS.get(suite, suite), *rest)
        if key in out:
            raise ValueError(
                f"{path}: {rest[1]} {rest[2]} of offset {rest[0]} under two suites "
                f"({out[key]['suite']}, {suite}): a file of two runs"
            )
        out[key] = rec
    return out


def _interval(k: int, n: int) -> str:
    lo, hi = wilson_interval(k, n)
    return f"[{100 * lo:.1f}, {100 * hi:.1f}]"


def compare(a: dict[tuple, dict], b: dict[tuple, dict]) -> str:
    """The markdown report of runs a and b (records by key, `load`)."""
    keys = sorted(set(a) & set(b))
    if not keys:
        raise ValueError("compare_runs: the two runs share no episode")
    suites = [sorted({str(run[k].get("suite")) for k in keys}) for run in (a, b)]
    digests = [(a[k].get("layout_digest"), b[k].get("layout_digest")) for k in keys]
    other = sum(da is not None and db is not None and da != db for da, db in digests)
    lines = [
        f"{len(keys)} paired episodes."
        + ("" if suites[0] == suites[1] else f" Suites: A {', '.join(suites[0])}, B {', '.join(suites[1])}.")
        + (
            f" The layout digests differ on {other} (records made before session 13 hashed the"
            " layouts' floats at full precision; otherwise the layouts differ)."
            if other
            else ""
        ),
        "",
        "| outcome | episodes | A | B | A only | B only | McNemar p | A 95 % | B 95 % |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for field, name in OUTCOMES:
        ks = [k for k in keys if a[k].get(field) is not None and b[k].get(field) is not None]
        pc = paired_count([a[k][field] for k in ks], [b[k][field] for k in ks])
        n = pc.n
        if n == 0:
            continue
        ka, kb = pc.both + pc.a_only, pc.both + pc.b_only
        lines.append(
            f"| {name} | {n} | {100 * ka / n:.1f} | {100 * kb / n:.1f} | {pc.a_only} | {pc.b_only} | "
            f"{pc.p_value:.3f} | {_interval(ka, n)} | {_interval(kb, n)} |"
        )
    lines += _both_completed(a, b, keys)
    lines += _by_instruction(a, b, keys)
    lines += ["", "Changed episodes (A -> B):", ""]
    for k in keys:
        diffs = []
        for field, name in OUTCOMES:
            if a[k].get(field) == b[k].get(field):
                continue
            diff = f"{name} {a[k].get(field)} -> {b[k].get(field)}"
            hit = first_person_hit(b[k] if b[k].get(field) else a[k]) if field == "collision" else None
            diffs.append(diff if hit is None else f"{diff} (first with a person at {hit:.1f} s)")
        if diffs:
            ins = _kind(a, b, k)
            lines.append(f"- {k[2]} {k[3]} (offset {k[1]}, {ins}): " + "; ".join(diffs))
    lines += _new_hit_times(a, b, keys)
    return "\n".join(lines) + "\n"


def first_person_hit(rec: dict) -> float | None:
    """Seconds into the episode of the record's first collision with a person (None: none, or
    a record without the collision list, as `scripts/diag_plan_time.py` writes)."""
    times = [float(c["t"]) for c in rec.get("collisions") or () if c.get("kind") == "person" and "t" in c]
    return min(times) if times else None


def _new_hit_times(a: dict[tuple, dict], b: dict[tuple, dict], keys: list[tuple]) -> list[str]:
    """Report lines: when each run's own collisions with people begin, in the episodes only
    that run collides in (whether a change acts at once or through later meetings)."""
    lines = []
    for name, run, other in (("A", a, b), ("B", b, a)):
        only = [k for k in keys if run[k].get("collision") and other[k].get("collision") is False]
        times = sorted(t for t in (first_person_hit(run[k]) for k in only) if t is not None)
        if times:
            lines += [
                "",
                f"First collision with a person in the {len(only)} episodes only {name} collides in "
                f"({len(times)} with a person; median {statistics.median(times):.1f} s): "
                + ", ".join(f"{t:.1f}" for t in times)
                + " s.",
            ]
    return lines


def _kind(a: dict[tuple, dict], b: dict[tuple, dict], k: tuple) -> str:
    """The instruction kind of episode k ("none" without one), from whichever record carries
    the field (`scripts/diag_plan_time.py` records before session 42 do not)."""
    for run in (a, b):
        if "instruction" in run[k]:
            return run[k]["instruction"] or "none"
    return "none"


def _median(values: list[float]) -> str:
    return f"{statistics.median(values):.1f}" if values else "-"


def _both_completed(a: dict[tuple, dict], b: dict[tuple, dict], keys: list[tuple]) -> list[str]:
    """Report lines: CR (paired) and median time and path length on the episodes both runs
    completed."""
    both = [k for k in keys if a[k].get("success") is True and b[k].get("success") is True]
    lines = ["", f"On the {len(both)} episodes both runs completed:", ""]
    if not both:
        return lines
    pc = paired_count(
        [bool(a[k].get("collision")) for k in both], [bool(b[k].get("collision")) for k in both]
    )
    ka, kb, n = pc.both + pc.a_only, pc.both + pc.b_only, pc.n
    lines += [
        "| run | CR | CR 95 % | median time (s) | median path (m) |",
        "|---|---|---|---|---|",
    ]
    for name, run, k in (("A", a, ka), ("B", b, kb)):
        times = [float(run[e]["time"]) for e in both if run[e].get("time") is not None]
        paths = [float(run[e]["path_length"]) for e in both if run[e].get("path_length") is not None]
        lines.append(
            f"| {name} | {100 * k / n:.1f} | {_interval(k, n)} | {_median(times)} | {_median(paths)} |"
        )
    lines += ["", f"CR: A only {pc.a_only}, B only {pc.b_only}, McNemar p {pc.p_value:.3f}."]
    return lines


def _mean(values: list[float]) -> str:
    return f"{statistics.fmean(values):.1f}" if values else "-"


def _by_instruction(a: dict[tuple, dict], b: dict[tuple, dict], keys: list[tuple]) -> list[str]:
    """Report lines: CR, mean exposure (s with a person within `envs.metrics.EXPOSURE_GAP` of
    the footprint; "-" for records made before it) and mean time per instruction kind, and
    the paired exposure difference over all episodes. The privileged expert's planner and
    RECAST-MPC collide with people at about the same rate per exposed second (session 42,
    `scripts/fig_exposure.py`, `docs/results/exposure.md`: 0.19-0.29 for every planner but
    `dwa`), so the exposure says where a run's collisions come from."""
    kinds = sorted({_kind(a, b, k) for k in keys})
    lines = [
        "",
        "By instruction (CR %, mean exposure s, mean time s):",
        "",
        "| instruction | episodes | A CR | B CR | A exposure | B exposure | A time | B time |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for kind in [*kinds, "all"]:
        ks = [k for k in keys if kind == "all" or _kind(a, b, k) == kind]
        row = [kind, str(len(ks))]
        for field, fmt in (("collision", None), ("exposure", _mean), ("time", _mean)):
            for run in (a, b):
                if fmt is None:
                    row.append(f"{100 * sum(bool(run[k].get(field)) for k in ks) / len(ks):.1f}")
                else:
                    vals = [float(run[k][field]) for k in ks if run[k].get(field) is not None]
                    row.append(fmt(vals) if len(vals) == len(ks) else "-")
        lines.append("| " + " | ".join(row) + " |")
    pair = [
        float(b[k]["exposure"]) - float(a[k]["exposure"])
        for k in keys
        if a[k].get("exposure") is not None and b[k].get("exposure") is not None
    ]
    if pair:
        lower = sum(d < 0 for d in pair)
        higher = sum(d > 0 for d in pair)
        lines += [
            "",
            f"Exposure, B - A, over {len(pair)} episodes: mean {statistics.fmean(pair):+.2f} s, "
            f"median {statistics.median(pair):+.2f} s; lower in B on {lower}, higher on {higher}.",
        ]
        lines += _largest_exposure_gaps(a, b, keys)
    return lines


def _largest_exposure_gaps(
    a: dict[tuple, dict], b: dict[tuple, dict], keys: list[tuple], top: int = 10
) -> list[str]:
    """Report lines: the `top` episodes whose exposure differs most (A - B, the larger first)
    and their share of the whole difference."""
    ks = [k for k in keys if a[k].get("exposure") is not None and b[k].get("exposure") is not None]
    gap = {k: float(a[k]["exposure"]) - float(b[k]["exposure"]) for k in ks}
    total = sum(gap.values())
    ranked = sorted(ks, key=lambda k: -abs(gap[k]))[:top]
    if not ranked or total == 0:
        return []
    share = sum(gap[k] for k in ranked) / total
    lines = [
        "",
        f"The {len(ranked)} largest exposure differences (A - B) hold {100 * share:.0f} % of the total:",
        "",
    ]
    for k in ranked:
        ins = _kind(a, b, k)
        ta, tb = (float(run[k].get("time") or 0.0) for run in (a, b))
        lines.append(
            f"- {k[2]} {k[3]} (offset {k[1]}, {ins}): {float(a[k]['exposure']):.1f} s against "
            f"{float(b[k]['exposure']):.1f} s, time {ta:.1f} s against {tb:.1f} s"
        )
    return lines


def main(argv: list[str] | None = None) -> str:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("a", help="run A: an eval.py output folder or its episodes.jsonl")
    ap.add_argument("b", help="run B, the same")
    ap.add_argument("--out", help="also write the report to this file")
    args = ap.parse_args(argv)
    if args.out and Path(args.out).is_dir():
        ap.error(f"--out {args.out} is a folder; give a file path")
    report = compare(load(args.a), load(args.b))
    if args.out:
        Path(args.out).write_text(report)
    return report


if __name__ == "__main__":
    try:
        sys.stdout.write(main())
    except (OSError, ValueError) as e:
        sys.exit(str(e))
