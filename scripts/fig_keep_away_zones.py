"""Figure: a keep-away zone as one disc round the object's estimated centre (session 6) and
from the object's surface (`NavigatorConfig.keep_away_surface`), on dynanav85 hospital 1.

Runs RECAST-MPC both ways for `--steps` env steps and draws, in the world frame, the cells the
remembered zone blocks for the robot's centre, the cart, the instruction's distance for the
robot's centre (the metric's: footprint edge to the cart's footprint) and the corridor walls.

    python scripts/fig_keep_away_zones.py [--steps 45] [--out docs/results/keep_away_zones.png]
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import matplotlib
import numpy as np
import torch

matplotlib.use("Agg")
import matplotlib.pyplot as plt

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "scripts")]

import eval as _eval  # noqa: E402, F401  (registers the mpc method)
from figures import finish_side_by_side, frame_panel, start_mpc  # noqa: E402

from envs.protocol import episode_layout, suite_episodes  # noqa: E402
from envs.robot import FOOTPRINT_RADIUS  # noqa: E402
from recast_policy.runtime.navigator import NavigatorConfig  # noqa: E402


def main(steps: int, out: str) -> Path:
    torch.set_num_threads(1)
    spec = next(s for s in suite_episodes("dynanav85", 0) if s.family == "hospital" and s.index == 1)
    layout = episode_layout(spec)
    ins = layout.instruction
    cart = layout.body_named(ins.objects[0])
    hx, hy = cart.size[0] / 2, cart.size[1] / 2
    y_wall = min(abs(b.y) for b in layout.bodies if b.label == "wall" and b.size[1] < 0.3 and abs(b.y) > 0.5)
    gx, gy = np.meshgrid(
        np.arange(cart.x - 4.5, cart.x + 3.5, 0.05), np.arange(-2.0, 2.0, 0.05), indexing="ij"
    )
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.6))
    for ax, surface in zip(axes, (False, True), strict=True):
        env, method, obs, info = start_mpc(spec.family, layout, NavigatorConfig(keep_away_surface=surface))
        for _ in range(steps):
            obs, _, _, _, info = env.step(method.act(obs, info))
        env.close()
        nav = method.nav
        inside = np.zeros(gx.shape, bool)
        for xy, r in nav._zone_discs():
            inside |= np.hypot(gx - xy[0], gy - xy[1]) <= r
        ax.scatter(gx[inside], gy[inside], s=1.5, c="0.6", marker="s", linewidths=0, label="zone")
        corner = (cart.x - hx, cart.y - hy)
        ax.add_patch(plt.Rectangle(corner, 2 * hx, 2 * hy, color="tab:blue", label="cart"))
        d = ins.distance + FOOTPRINT_RADIUS
        th = np.linspace(0.0, 2.0 * math.pi, 200)
        bx = cart.x + np.clip(10 * np.cos(th), -hx, hx) + d * np.cos(th)
        by = cart.y + np.clip(10 * np.sin(th), -hy, hy) + d * np.sin(th)
        ax.plot(bx, by, "tab:red", lw=1.5, label=f"{ins.distance} m (robot centre)")
        if surface and nav._zone_points:
            pts = np.concatenate(nav._zone_points)
            ax.scatter(pts[:, 0], pts[:, 1], s=8, c="k", label="surface points")
        pose = nav._decide_pose
        ax.plot(pose[0], pose[1], "g^", ms=9, label="robot")
        for y in (y_wall, -y_wall):
            ax.axhline(y, c="k", lw=2)
        frame_panel(ax, (cart.x - 4.5, -2.0), (cart.x + 3.5, 2.0))
        ax.set_title("one disc (session 6)" if not surface else "from the object's surface")
    return finish_side_by_side(
        fig, axes, f'hospital 1: "{ins.text}", the remembered zone after {steps * 0.1:.1f} s', out, dpi=110
    )


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", type=int, default=45)
    p.add_argument("--out", default="docs/results/keep_away_zones.png")
    a = p.parse_args()
    main(a.steps, a.out)
