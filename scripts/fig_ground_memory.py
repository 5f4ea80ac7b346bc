"""Figure: judged-forbidden ground remembered after it leaves the view
(`NavigatorConfig.ground_memory_s`) on dynanav85 office 10 of offset 0.

Runs RECAST-MPC with the ground memory off and at its default for a whole episode and draws,
in the world frame, the bodies, the instruction's forbidden surface (the rug), the robot's path,
where the instruction was first broken, the start and the goal. Without the memory the rug's
corner lies in the camera's blind zone (the ground the camera first sees is ~0.56 m ahead) as
the robot turns round it, the grid holds it as unknown ground, and the robot's centre crosses
it; with the memory the corner the current frames judged a moment earlier stays blocked.

    python scripts/fig_ground_memory.py [--out docs/results/ground_memory.png]
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import torch
from matplotlib.transforms import Affine2D

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "scripts")]

from figures import draw_bodies, draw_start_goal, finish_side_by_side, frame_panel, run_path, start_mpc  # noqa: E402

from envs.protocol import episode_layout, suite_episodes  # noqa: E402
from recast_policy.runtime.navigator import NavigatorConfig  # noqa: E402


def main(out: str, family: str = "office", index: int = 10, offset: int = 0) -> Path:
    torch.set_num_threads(1)
    spec = next(s for s in suite_episodes("dynanav85", offset) if s.family == family and s.index == index)
    layout = episode_layout(spec)
    ins = layout.instruction
    if ins is None or ins.kind != "forbidden_terrain":
        raise SystemExit(f"{family} {index} of offset {offset} has no forbidden-terrain instruction")
    fig, axes = plt.subplots(1, 2, figsize=(12, 5))
    default = NavigatorConfig()
    without = dataclasses.replace(default, ground_memory_s=None, forbidden_margin=0.0)  # the margin needs it
    for ax, cfg in zip(axes, (without, default), strict=True):
        path, m = run_path(*start_mpc(spec.family, layout, cfg))
        path = np.array(path)
        for p in layout.terrain:
            if p.label != ins.terrain:
                continue
            patch = plt.Rectangle((-p.sx / 2, -p.sy / 2), p.sx, p.sy, color="tab:purple", alpha=0.35)
            patch.set_transform(Affine2D().rotate(p.yaw).translate(p.x, p.y) + ax.transData)
            ax.add_patch(patch)
        ax.plot([], [], "s", color="tab:purple", alpha=0.35, label=ins.terrain)
        draw_bodies(ax, layout, ())
        ax.plot(path[:, 0], path[:, 1], "tab:green", lw=1.5, label="robot")
        where = m["violation"]["where"] if m["violation"] is not None else ([], [])
        ax.plot(*where, "rx", ms=10, mew=2, label="first broken")
        draw_start_goal(ax, layout)
        frame_panel(ax, path.min(0) - 1.5, path.max(0) + 1.5)
        kept = "kept" if m["compliant"] else f"broken at t = {m['violation']['t']:.1f} s"
        memory = "off" if cfg.ground_memory_s is None else f"{cfg.ground_memory_s:g} s"
        ax.set_title(f"ground memory {memory}: {kept}, success {m['success']}")
    title = f'{family} {index} of offset {offset}: "{ins.text}"'
    return finish_side_by_side(fig, list(axes), title, out, dpi=100)


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default="docs/results/ground_memory.png")
    main(p.parse_args().out)
