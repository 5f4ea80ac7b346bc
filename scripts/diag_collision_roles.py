"""Diagnostic: which kind of pedestrian each run's collisions with people are with.

    python scripts/diag_collision_roles.py RUN [RUN ...] [--against REF] [--out FILE]

RUN and REF are `scripts/eval.py` output folders or their `episodes.jsonl` files whose
collisions name the person (`person`: the index in the layout's `pedestrians`, recorded since
session 44; older records lack it and are refused). Every episode's layout is generated again
(`envs.protocol.episode_layout`), and its `meta["pedestrian_roles"]` says what each person was
made to do (`envs.scenes.common._people`):

* "crosser": walks back and forth across the robot's shortest path, started so as to reach it
  within +-1.5 s of when a robot at 0.7 m/s from t = 0 would (`_crosser`);
* "oncoming": walks the robot's shortest path the other way (`_oncoming`);
* "wanderer": walks between two free points of the scene (`_wanderer`).

Per run it counts every collision with a person, and each episode's first one, by role and by
whether the person ignores the robot, next to how many people of each role the episodes hold.
With `--against`, it also files the episodes only one of the two runs collides in under the
role of that run's first collision with a person: the people a change adds or removes
collisions with. Reads records only; runs nothing.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from pathlib import Path

from envs.protocol import EpisodeSpec, episode_layout, load_records

ROLES = ("crosser", "oncoming", "wanderer")


def layout_people(key: tuple, rec: dict, cache: dict) -> tuple[list[str], list[bool]]:
    """(roles, ignores_robot) of the episode's pedestrians, in the layout's order."""
    if key not in cache:
        spec = EpisodeSpec(
            rec["suite"], rec["offset"], rec["family"], rec["index"], rec["seed"], rec["instruction"]
        )
        layout = episode_layout(spec)
        roles = list(layout.meta.get("pedestrian_roles", ()))
        if len(roles) != len(layout.pedestrians):
            raise ValueError(
                f"{key}: the layout names {len(roles)} roles for {len(layout.pedestrians)} people"
            )
        cache[key] = (roles, [p.ignores_robot for p in layout.pedestrians])
    return cache[key]


def person_hits(rec: dict, key: tuple) -> list[dict]:
    """The record's collisions with people, in time order; each must name its person."""
    hits = [c for c in rec.get("collisions") or () if c.get("kind") == "person"]
    for c in hits:
        if "person" not in c:
            raise ValueError(
                f"{key}: a collision with a person names no `person`; rerun it with the current "
                "scripts/eval.py (records before session 44 lack it)"
            )
    return sorted(hits, key=lambda c: float(c["t"]))


def label(roles: list[str], ignores: list[bool], i: int) -> tuple[str, bool]:
    if not 0 <= i < len(roles):
        raise ValueError(f"person index {i} outside the layout's {len(roles)} pedestrians")
    return roles[i], ignores[i]


def tally(recs: dict[tuple, dict], cache: dict) -> dict:
    """Counts per role: people in the episodes, collisions, first collisions; and by ignoring."""
    people: Counter = Counter()
    people_ignoring: Counter = Counter()
    hits: Counter = Counter()
    first: Counter = Counter()
    first_ignoring: Counter = Counter()
    first_time: dict[str, list[float]] = {r: [] for r in ROLES}
    for key, rec in recs.items():
        roles, ignores = layout_people(key, rec, cache)
        people.update(roles)
        people_ignoring.update(r for r, ign in zip(roles, ignores, strict=True) if ign)
        hs = person_hits(rec, key)
        for c in hs:
            hits[label(roles, ignores, int(c["person"]))[0]] += 1
        if hs:
            role, ign = label(roles, ignores, int(hs[0]["person"]))
            first[role] += 1
            first_ignoring[role] += ign
            first_time[role].append(float(hs[0]["t"]))
    return {
        "episodes": len(recs),
        "episodes_with_a_person_collision": sum(first.values()),
        "people": {r: people[r] for r in ROLES},
        "people_ignoring": {r: people_ignoring[r] for r in ROLES},
        "collisions": {r: hits[r] for r in ROLES},
        "first_collisions": {r: first[r] for r in ROLES},
        "first_collisions_ignoring": {r: first_ignoring[r] for r in ROLES},
        "first_collision_median_t": {
            r: (sorted(ts)[len(ts) // 2] if ts else None) for r, ts in first_time.items()
        },
    }


def changed(a: dict[tuple, dict], b: dict[tuple, dict], cache: dict) -> dict:
    """Episodes both runs hold that only one collides with a person in, by that run's first
    collision's role: `only_run` (the run collides, the reference does not) and `only_ref`."""
    out: dict[str, Counter] = {"only_run": Counter(), "only_ref": Counter()}
    times: dict[str, list[tuple[str, float]]] = {"only_run": [], "only_ref": []}
    for key in sorted(set(a) & set(b)):
        ha, hb = person_hits(a[key], key), person_hits(b[key], key)
        if bool(ha) == bool(hb):
            continue
        side, rec, hs = ("only_run", a[key], ha) if ha else ("only_ref", b[key], hb)
        roles, ignores = layout_people(key, rec, cache)
        role, _ = label(roles, ignores, int(hs[0]["person"]))
        out[side][role] += 1
        times[side].append((role, float(hs[0]["t"])))
    return {
        side: {
            "by_role": {r: out[side][r] for r in ROLES},
            "first_t": sorted(times[side], key=lambda x: x[1]),
        }
        for side in out
    }


def report(name: str, t: dict) -> list[str]:
    lines = [
        f"{name}: {t['episodes_with_a_person_collision']} of {t['episodes']} episodes collide with a person",
        "| role | people (ignoring the robot) | collisions | first collisions | of them with someone "
        "ignoring the robot | median onset (s) |",
        "|---|---|---|---|---|---|",
    ]
    for r in ROLES:
        med = t["first_collision_median_t"][r]
        lines.append(
            f"| {r} | {t['people'][r]} ({t['people_ignoring'][r]}) | {t['collisions'][r]} | "
            f"{t['first_collisions'][r]} | "
            f"{t['first_collisions_ignoring'][r]} | {'-' if med is None else f'{med:.1f}'} |"
        )
    return lines


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+")
    p.add_argument("--against", default=None, help="a reference run: file the episodes only one collides in")
    p.add_argument("--out", default=None, help="write the figures as JSON here")
    args = p.parse_args(argv)
    cache: dict = {}
    result: dict = {}
    lines: list[str] = []
    ref = load_records(args.against) if args.against else None
    if ref is not None:
        result[args.against] = tally(ref, cache)
        lines += [*report(args.against, result[args.against]), ""]
    for run in args.runs:
        recs = load_records(run)
        result[run] = tally(recs, cache)
        lines += report(run, result[run])
        if ref is not None:
            ch = changed(recs, ref, cache)
            result[run]["against_reference"] = ch
            for side, what in (("only_run", "only this run"), ("only_ref", "only the reference")):
                by = ", ".join(f"{r} {ch[side]['by_role'][r]}" for r in ROLES)
                ts = ", ".join(f"{r[0]}{t:.1f}" for r, t in ch[side]["first_t"])
                lines.append(
                    f"episodes {what} collides in, by its first collision's role: {by} (onsets: {ts})"
                )
        lines.append("")
    print("\n".join(lines))
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(json.dumps(result, indent=1) + "\n")
    return result


if __name__ == "__main__":
    sys.exit(0 if main() is not None else 1)
