"""Figure: collision rate against exposure, one point per evaluated run.

    python scripts/fig_exposure.py [RUN ...] [--out docs/results/exposure.png]

A RUN is an `scripts/eval.py` (or diagnostic) output folder or its episodes.jsonl; with none,
every record of a whole offset (85 episodes) under `docs/results/dynanav85_epyc*/` whose
episodes all carry `exposure` (the
seconds with a person's body within `envs.metrics.EXPOSURE_GAP`, 0.5 m, of the robot's
footprint; records from session 40 on) is read. For each run it gives the episodes, the mean
exposure, CR (episodes with any collision, as `eval.py` counts it), the collisions with people
and their rate per exposed second, and draws CR against mean exposure, the privileged expert's
rungs, RECAST-MPC's runs and the baselines in their own colours. The table goes to the same
path with `.md`, the numbers to `.json`.

Why (session 42): per exposed second, the privileged expert's planner and RECAST-MPC collide
with people at about the same rate (0.19-0.29 collisions per second across the expert's rungs
and RECAST-MPC's variants), so where a run sits on this figure says how much of its CR comes
from the time it spends near people rather than from how it behaves there.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from envs.metrics import EXPOSURE_GAP
from envs.protocol import load_records

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_GLOB = "docs/results/dynanav85_epyc*/*.episodes.jsonl"
FAMILIES = (
    ("expert", "privileged expert (rungs)", "#2471a3"),
    ("dwa", "dwa", "#d35400"),
    ("goal", "goal", "#7f8c8d"),
    ("", "RECAST-MPC (defaults and variants)", "#c0392b"),
)
"""(name prefix, legend label, colour); the empty prefix takes every other run."""


def person_collisions(rec: dict) -> int:
    """Collisions with people of one episode record: its `collisions` list (eval.py), else the
    onsets per rule (`scripts/diag_plan_time.py`)."""
    if isinstance(rec.get("collisions"), list):
        return sum(c.get("kind") == "person" for c in rec["collisions"])
    return int(sum(rec.get("rules_person_collisions", {}).values()))


def run_point(path: Path, name: str | None = None) -> dict:
    """The figure's numbers for one run; ValueError if an episode lacks its exposure."""
    recs = list(load_records(path).values())
    if not recs:
        raise ValueError(f"{path} holds no episode")
    missing = sum(r.get("exposure") is None for r in recs)
    if missing:
        raise ValueError(
            f"{path}: {missing} of {len(recs)} episodes carry no exposure (made before session 40)"
        )
    exposure = np.array([float(r["exposure"]) for r in recs])
    hits = np.array([person_collisions(r) for r in recs])
    rules = {int(r.get("collision_events", 1)) for r in recs}
    if len(rules) > 1:
        raise ValueError(
            f"{path}: records of two collision-event rules ({sorted(rules)}): their counts do not add"
        )
    label = (
        name or path.name.removesuffix(".episodes.jsonl").removesuffix("episodes.jsonl") or path.parent.name
    )
    offsets = sorted({int(r["offset"]) for r in recs})
    return {
        "run": label,
        "where": str(path),
        "offsets": offsets,
        "episodes": len(recs),
        "exposure": round(float(exposure.mean()), 2),
        "exposure_ignoring": (
            round(float(np.mean([float(r["exposure_ignoring"]) for r in recs])), 2)
            if all(r.get("exposure_ignoring") is not None for r in recs)
            else None
        ),
        "CR": round(100.0 * float(np.mean([bool(r.get("collision")) for r in recs])), 1),
        "person_collisions": int(hits.sum()),
        "collision_events": rules.pop(),
        "per_exposed_second": round(float(hits.sum() / exposure.sum()), 3) if exposure.sum() > 0 else None,
    }


def default_runs(root: Path = ROOT, episodes: int = 85) -> list[Path]:
    """Every record under `DEFAULT_GLOB` of a whole offset (`episodes` of them: a run kept to
    one instruction kind, `eval.py --instruction`, would not be comparable) whose episodes all
    carry their exposure; files of another shape, such as `diag_collisions`' per-collision
    lines, are passed over."""
    out = []
    for p in sorted(root.glob(DEFAULT_GLOB)):
        try:
            recs = load_records(p).values()
        except ValueError:
            continue
        if len(recs) == episodes and all(r.get("exposure") is not None for r in recs):
            out.append(p)
    return out


def family(run: str) -> tuple[str, str]:
    """(legend label, colour) of a run by its name."""
    for prefix, label, colour in FAMILIES:
        if run.startswith(prefix):
            return label, colour
    raise AssertionError("the empty prefix matches every run")


def table(points: list[dict]) -> str:
    """Markdown: one row per run, by mean exposure."""
    lines = [
        f"Exposure: seconds per episode with a person's body within {EXPOSURE_GAP:g} m of the footprint.",
        "",
        "| run | offsets | episodes | mean exposure (s) | of it to people who ignore the robot (s) | CR "
        "| collisions with people | per exposed second |",
        "|---|---|---|---|---|---|---|---|",
    ]
    line = expert_line(points)
    if line is not None:
        a, b = line
        lines[1:1] = [
            "",
            f"Over the privileged expert's runs, CR = {a:.1f} + {b:.1f} x mean exposure (least squares); "
            f"on that line CR 25 % sits at {(25.0 - a) / b:.2f} s."
            if b > 0
            else "",
        ]
    for p in sorted(points, key=lambda p: p["exposure"]):
        offs = ",".join(str(o) for o in p["offsets"])
        ign = "-" if p.get("exposure_ignoring") is None else f"{p['exposure_ignoring']:.2f}"
        star = "*" if p.get("collision_events", 1) >= 2 else ""
        lines.append(
            f"| {p['run']} | {offs} | {p['episodes']} | {p['exposure']:.2f} | {ign} | {p['CR']:.1f} | "
            f"{p['person_collisions']}{star} | {p['per_exposed_second']}{star} |"
        )
    if any(p.get("collision_events", 1) >= 2 for p in points):
        lines += [
            "",
            "\\* counted one event per person as each comes within the margin (`envs.metrics."
            "COLLISION_EVENTS` 2, records since session 55); the others under rule 1, which counts fewer.",
        ]
    return "\n".join(lines) + "\n"


def expert_line(points: list[dict]) -> tuple[float, float] | None:
    """Least-squares CR = a + b * exposure over the privileged expert's runs (None with fewer
    than two): the collision rate the expert's planner shows for each second spent near
    people, the reference line of the figure."""
    xs = [p["exposure"] for p in points if p["run"].startswith("expert")]
    ys = [p["CR"] for p in points if p["run"].startswith("expert")]
    if len(set(xs)) < 2:
        return None
    b, a = np.polyfit(np.array(xs), np.array(ys), 1)
    return float(a), float(b)


def draw(points: list[dict], path: Path, label_runs: tuple[str, ...] = ()) -> Path:
    """CR against mean exposure, coloured by family; `label_runs` are named on the figure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 5.5))
    seen = set()
    for p in points:
        name, colour = family(p["run"])
        ax.scatter(p["exposure"], p["CR"], color=colour, s=28, label=None if name in seen else name)
        seen.add(name)
        if p["run"] in label_runs:
            offs = ",".join(str(o) for o in p["offsets"])
            ax.annotate(f"{p['run']} (o{offs})", (p["exposure"], p["CR"]), fontsize=7, xytext=(4, -3),
                        textcoords="offset points")  # fmt: skip
    line = expert_line(points)
    if line is not None:
        a, b = line
        xs = np.linspace(0.0, max(p["exposure"] for p in points) * 1.05, 50)
        ax.plot(xs, np.clip(a + b * xs, 0, 100), color="#2471a3", lw=0.8, ls="--",
                label=f"expert's rungs: CR = {a:.1f} + {b:.1f} x exposure")  # fmt: skip
    ax.set_xlabel(f"mean exposure, s per episode (a person within {EXPOSURE_GAP:g} m of the footprint)")
    ax.set_ylabel("CR, % of episodes with a collision")
    ax.set_xlim(left=0)
    ax.set_ylim(0, 100)
    ax.axhline(25.0, color="k", lw=0.8, ls=":")
    ax.text(0.1, 26.0, "issue 5's CR target (25 %)", fontsize=7)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    ax.set_title("Collision rate follows the time spent near people")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


LABELLED = ("mpc", "expert_cv", "expert_cv_camera_map", "expert_cv_camera_map_slow",
            "expert_cv_camera_map_slow_near", "dwa")  # fmt: skip
"""Runs the default figure names."""


def main(argv: list[str] | None = None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument(
        "runs", nargs="*", help="eval output folders or episodes.jsonl files (default: the records)"
    )
    ap.add_argument("--out", default=str(ROOT / "docs/results/exposure.png"), help="the figure's path")
    args = ap.parse_args(argv)
    paths = [Path(r) for r in args.runs] or default_runs()
    if not paths:
        raise ValueError("no run carries exposure records")
    points = [run_point(p) for p in paths]
    out = Path(args.out)
    draw(points, out, LABELLED)
    out.with_suffix(".md").write_text(table(points))
    out.with_suffix(".json").write_text(json.dumps(points, indent=2) + "\n")
    print(f"wrote {out} and its .md / .json ({len(points)} runs)")
    return points


if __name__ == "__main__":
    try:
        main()
    except (FileNotFoundError, ValueError) as e:
        sys.exit(str(e))
