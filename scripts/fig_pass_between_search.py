"""Figure: the pass-between search (`NavigatorConfig.seek_named`) on dynanav85 outdoor 6.

Runs RECAST-MPC with and without the search for a whole episode and draws, in the world frame,
the bodies (the instructed pair in red), the segment between the pair the metric counts a
crossing of, the robot's path, the start and the goal. Without the search no pivot frame holds
both stones and the robot never passes between them; with it the judge names the one stone it
sees, the robot goes toward it, turns to look, and passes between.

    python scripts/fig_pass_between_search.py [--out docs/results/pass_between_search.png]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "scripts")]

from figures import compare_runs, draw_bodies, draw_start_goal, finish_side_by_side, frame_panel  # noqa: E402


def main(out: str, family: str = "outdoor", index: int = 6) -> Path:
    layout, fig, runs = compare_runs(family, index, "seek_named")
    ins = layout.instruction
    a, b = (layout.body_named(n) for n in ins.objects)
    for ax, seek, path, m in runs:
        draw_bodies(ax, layout, ins.objects)
        ax.plot([a.x, b.x], [a.y, b.y], "r--", lw=1, label="between the pair")
        ax.plot(path[:, 0], path[:, 1], "tab:green", lw=1.5, label="robot")
        draw_start_goal(ax, layout)
        frame_panel(ax, np.minimum(path.min(0), [a.x, a.y]) - 2.0, np.maximum(path.max(0), [a.x, a.y]) + 2.0)
        verdict = "passed between" if m["compliant"] else "never passed between"
        ax.set_title(f"{'with' if seek else 'without'} the search: {verdict}, success {m['success']}")
    axes = [r[0] for r in runs]
    return finish_side_by_side(fig, axes, f'{family} {index}: "{ins.text}"', out, dpi=100)


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default="docs/results/pass_between_search.png")
    main(p.parse_args().out)
