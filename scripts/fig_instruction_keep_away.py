"""Figure: keeping away from an instructed class before any verdict on it
(`NavigatorConfig.instruction_keep_away`) on dynanav85 warehouse 11.

Runs RECAST-MPC with and without the judge's instruction-level keep-away classes for a whole
episode and draws, in the world frame, the bodies (the instructed forklift in red), the band
within the instruction's distance of it, the robot's path, where the instruction was first
broken, the start and the goal. Without it the forklift comes into view between two answers
and the robot drives to within the distance before the verdict arrives; with it the first
current frame that shows a forklift gives it its zone.

    python scripts/fig_instruction_keep_away.py [--out docs/results/instruction_keep_away.png]
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "scripts")]

from figures import compare_runs, draw_bodies, draw_start_goal, finish_side_by_side, frame_panel  # noqa: E402

from envs.robot import FOOTPRINT_RADIUS  # noqa: E402


def main(out: str, family: str = "warehouse", index: int = 11) -> Path:
    layout, fig, runs = compare_runs(family, index, "instruction_keep_away")
    ins = layout.instruction
    named = dataclasses.replace(layout, bodies=tuple(layout.body_named(n) for n in ins.objects)).footprints()
    for ax, on, path, m in runs:
        lo, hi = path.min(0) - 2.0, path.max(0) + 2.0
        xs, ys = np.meshgrid(np.linspace(lo[0], hi[0], 300), np.linspace(lo[1], hi[1], 300))
        sdf = named.sdf(np.stack([xs.ravel(), ys.ravel()], 1)).reshape(xs.shape)
        # The robot's centre this close to the object puts its footprint within the distance.
        band = [0.0, ins.distance + FOOTPRINT_RADIUS]
        ax.contourf(xs, ys, sdf, levels=band, colors=["tab:red"], alpha=0.15)
        draw_bodies(ax, layout, ins.objects)
        ax.plot(path[:, 0], path[:, 1], "tab:green", lw=1.5, label="robot")
        where = m["violation"]["where"] if m["violation"] is not None else ([], [])
        ax.plot(*where, "rx", ms=10, mew=2, label="first broken")
        draw_start_goal(ax, layout)
        frame_panel(ax, lo, hi)
        kept = "kept" if m["compliant"] else f"broken at t = {m['violation']['t']:.1f} s"
        ax.set_title(f"{'with' if on else 'without'} the instruction's class: {kept}, success {m['success']}")
    title = f'{family} {index}: "{ins.text}" (shaded: centre within {ins.distance} m + the footprint radius)'
    return finish_side_by_side(fig, [r[0] for r in runs], title, out, dpi=100)


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default="docs/results/instruction_keep_away.png")
    main(p.parse_args().out)
