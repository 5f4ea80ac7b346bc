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

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "scripts")]

from figures import compare_runs, draw_pair_runs, finish_side_by_side  # noqa: E402


def main(out: str, family: str = "outdoor", index: int = 6) -> Path:
    layout, fig, runs = compare_runs(family, index, "seek_named")
    ins = layout.instruction
    axes = draw_pair_runs(layout, runs, "the search")
    return finish_side_by_side(fig, axes, f'{family} {index}: "{ins.text}"', out, dpi=100)


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default="docs/results/pass_between_search.png")
    main(p.parse_args().out)
