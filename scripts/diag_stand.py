"""Diagnostic: how often the people walk into a robot that never moves.

    python scripts/diag_stand.py --method=stand --suite=dynanav85 --workers=2 \\
        --out=outputs/eval/stand [every other scripts/eval.py flag]
    python scripts/diag_stand.py --summarise outputs/eval/stand [--at 20 33.3]

`stand` (`StandMethod`) commands (0, 0) at every step, so the robot stays at its start pose
until the timeout. Its collisions are the ones the scene's people make on their own: those who
ignore the robot walk through it, and those who see it step round. The summary gives, for each
time T, the share of episodes whose first collision with a person begins before T: what a
robot that waited at its start for T seconds would collide in, with no planner to blame. A
navigator's collision rate below it needs evasion, not caution.

Measured on dynanav85 (session 45, `docs/results/dynanav85_avx512*/stand.*`,
`stand_by_time.json`), on the six offsets with a `dwa` record: offsets 0 / 1 / 2 / 3 / 8 / 9
give CR 45.9 / 43.5 / 38.8 / 41.2 / 36.5 / 37.6 (before 20 s: 38.8 / 40.0 / 34.1 / 38.8 /
29.4 / 34.1; one first collision in 510 episodes begins after 33 s), about `dwa`'s 44.7 /
50.6 / 47.1 / 42.4 / 36.5 / 44.7 (paired, p 0.21-1.0). At offset 0, 25 of
the 39 first collisions are with people walking the robot's shortest path the other way, whose
routes end within 2 m of its start (`envs.scenes.common._oncoming`), and 36 with people who
ignore the robot.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import eval as ev

AT = (10.0, 20.0, 30.0, 40.0)
"""Default times (s) the summary reads the collision rate at."""


class StandMethod:
    """Never moves: (v, w) = (0, 0) at every step."""

    name = "stand"
    privileged = False

    def reset(self, obs: dict, info: dict, env: object = None) -> None:
        pass

    def act(self, obs: dict, info: dict) -> np.ndarray:
        return np.zeros(2, np.float32)


def first_person_collision(record: dict) -> float | None:
    """Seconds into the episode at which its first collision with a person began, or None."""
    times = [float(c["t"]) for c in record.get("collisions", []) if c.get("kind") == "person"]
    return min(times) if times else None


def collision_rate_by_time(records: list[dict], at: tuple[float, ...]) -> dict[float, float]:
    """Per time T in `at`, the % of `records` whose first collision with a person began before
    T (episodes shorter than T count as they ended)."""
    if not records:
        raise ValueError("no episode records")
    if any(t <= 0 for t in at):
        raise ValueError(f"times must be > 0, got {at}")
    first = [first_person_collision(r) for r in records]
    return {t: round(100.0 * sum(f is not None and f < t for f in first) / len(records), 1) for t in at}


def summarise(path: Path, at: tuple[float, ...]) -> dict:
    """The summary of a run folder (or its `episodes.jsonl`): collision rate by time, per
    scene and overall."""
    f = path / "episodes.jsonl" if path.is_dir() else path
    if not f.is_file():
        raise SystemExit(f"no episode records at {f}")
    records = [json.loads(line) for line in f.read_text().splitlines() if line.strip()]
    if not records:
        raise SystemExit(f"{f} holds no episode records")
    scenes = sorted({r["family"] for r in records})
    out = {
        "run": str(path),
        "episodes": len(records),
        "at_s": list(at),
        "overall": collision_rate_by_time(records, at),
        "per_scene": {
            s: collision_rate_by_time([r for r in records if r["family"] == s], at) for s in scenes
        },
    }
    head = " | ".join(f"before {t:g} s" for t in at)
    print(f"{path}: % of {len(records)} episodes with a collision with a person begun before T\n")
    print(f"| scene | {head} |\n|---|{'---|' * len(at)}")
    for name, row in [*out["per_scene"].items(), ("all", out["overall"])]:
        print(f"| {name} | " + " | ".join(f"{row[t]:.1f}" for t in at) + " |")
    return out


def main(argv: list[str] | None = None) -> dict:
    argv = sys.argv[1:] if argv is None else argv
    if "--summarise" in argv:
        fmt = argparse.RawDescriptionHelpFormatter
        ap = argparse.ArgumentParser(description=__doc__, formatter_class=fmt)
        ap.add_argument("--summarise", type=Path, required=True, metavar="RUN")
        ap.add_argument("--at", type=float, nargs="+", default=list(AT))
        ap.add_argument("--out", type=Path, default=None)
        args = ap.parse_args(argv)
        if any(t <= 0 for t in args.at):
            ap.error("--at times must be > 0")
        result = summarise(args.summarise, tuple(args.at))
        if args.out is not None:
            args.out.write_text(json.dumps(result, indent=2) + "\n")
        return result
    ev.METHODS["stand"] = StandMethod
    return ev.main(ev.cli(argv, description=__doc__))


if __name__ == "__main__":
    main()
