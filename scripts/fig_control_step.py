"""Figure: the control step's per-stage split, one stacked bar per `bench_control.py` run, from
an A/B record (`docs/results/bench_control_session12.json`: runs grouped by commit), with the
issue's 30 ms target.

Each bar stacks the stages' medians (the stages run one after another, but the median of a sum
is not the sum of medians, so a bar's height can differ from the run's control-step median,
which is marked on it).

    python scripts/fig_control_step.py [--record docs/results/bench_control_session12.json]
                                       [--out docs/results/bench_control_session12.png]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

STAGES = ("scheduler", "current_maps", "grid", "route", "people", "plan")
STEP = "control step (target <= 30 ms)"
TARGET_MS = 30.0


def load_runs(record: dict) -> list[tuple[str, dict[str, float]]]:
    """(label, stage -> median ms) per run of an A/B record, in the record's order."""
    runs = record.get("runs")
    if not isinstance(runs, dict) or not runs:
        raise ValueError("the record has no 'runs' grouped by commit")
    out = []
    for commit, group in runs.items():
        for k, run in enumerate(group, 1):
            stages = run.get("stages", {})
            missing = [s for s in (*STAGES, STEP) if s not in stages]
            if missing:
                raise ValueError(f"run {k} of {commit} lacks the stages {missing}")
            out.append((f"{commit}\nrun {k}", {s: float(stages[s]["median_ms"]) for s in (*STAGES, STEP)}))
    return out


def draw(record: dict, out: Path, title: str = "one control step, median ms per stage") -> Path:
    runs = load_runs(record)
    fig, ax = plt.subplots(figsize=(1.3 * len(runs) + 2.5, 4.2))
    xs = range(len(runs))
    bottom = [0.0] * len(runs)
    colours = plt.get_cmap("tab10")
    for i, stage in enumerate(STAGES):
        h = [r[stage] for _, r in runs]
        ax.bar(xs, h, bottom=bottom, color=colours(i), label=stage, width=0.6)
        bottom = [b + v for b, v in zip(bottom, h, strict=True)]
    ax.scatter(xs, [r[STEP] for _, r in runs], marker="_", s=600, color="black", label="control step median")
    ax.axhline(TARGET_MS, color="red", ls="--", lw=1, label=f"target {TARGET_MS:g} ms")
    ax.set_xticks(list(xs), [lab for lab, _ in runs], fontsize=8)
    ax.set_ylabel("ms")
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--record", default="docs/results/bench_control_session12.json")
    p.add_argument("--out", default="docs/results/bench_control_session12.png")
    a = p.parse_args()
    path = Path(a.record)
    if not path.is_file():
        raise SystemExit(f"no record at {path} (write one with scripts/bench_control.py)")
    print(f"wrote {draw(json.loads(path.read_text()), Path(a.out))}")


if __name__ == "__main__":
    main()
