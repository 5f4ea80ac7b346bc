"""Figure: the probe for a hidden pass-between partner (`NavigatorConfig.seek_probe`) on
dynanav85 warehouse 1 of offset 7.

Runs RECAST-MPC with and without the probe for a whole episode and draws, in the world frame,
the bodies (the instructed pair in red), the segment between the pair the metric counts a
crossing of, the robot's path, the start and the goal. The judge names the one box it sees; the
look-around turn short of it cannot see its partner, hidden from that spot by a rack's end. Without the probe
the robot goes on past the seen box's far side; with it the route goes toward the arc of the
ring round the seen box that the memory never observed, the partner comes into view, the gate
is set and the robot passes between. (Not every probe pays: in warehouse 14 of offset 8 it
finds the partner too, but the episode then runs out of time 1.9 m from the goal.)

    python scripts/fig_pass_between_probe.py [--out docs/results/pass_between_probe.png]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "scripts")]

from figures import compare_runs, draw_pair_runs, finish_side_by_side  # noqa: E402


def main(out: str, family: str = "warehouse", index: int = 1, offset: int = 7) -> Path:
    layout, fig, runs = compare_runs(family, index, "seek_probe", offset=offset)
    ins = layout.instruction
    axes = draw_pair_runs(layout, runs, "the probe")
    title = f'{family} {index} of offset {offset}: "{ins.text}"'
    return finish_side_by_side(fig, axes, title, out, dpi=100)


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default="docs/results/pass_between_probe.png")
    main(p.parse_args().out)
