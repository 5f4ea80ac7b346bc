"""Shared parts of the world-frame comparison figures (`fig_*.py` scripts): importing it selects
matplotlib's file backend and registers the mpc method (`scripts/eval.py`)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import eval as _eval  # noqa: F401  (registers the mpc method)
import matplotlib.pyplot as plt
from matplotlib.transforms import Affine2D

from envs.nav_env import RecastNavEnv
from envs.protocol import episode_layout, make_method, suite_episodes


def finish_side_by_side(fig: plt.Figure, axes, title: str, out: str, dpi: int) -> Path:
    """Label a row of world-frame panels (x, y in metres; the legend beside the last one),
    title the figure and save it to `out` (parents created)."""
    axes[0].set_ylabel("y (m)")
    axes[-1].legend(loc="center left", bbox_to_anchor=(1.02, 0.5), fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    print(f"wrote {path}")
    return path


def start_mpc(family: str, layout, config) -> tuple[RecastNavEnv, object, dict, dict]:
    """A fresh environment of `family` reset to `layout` and RECAST-MPC at `config` reset on it."""
    env = RecastNavEnv(family)
    method = make_method("mpc", config=config)
    obs, info = env.reset(options={"layout": layout})
    method.reset(obs, info, None)
    return env, method, obs, info


def draw_bodies(ax: plt.Axes, layout, highlight: tuple[str, ...]) -> None:
    """The layout's static bodies in the world frame, those named in `highlight` in red."""
    for b in layout.bodies:
        color = "tab:red" if b.name in highlight else "0.55"
        if b.shape == "box":
            patch = plt.Rectangle((-b.size[0] / 2, -b.size[1] / 2), b.size[0], b.size[1], color=color)
            patch.set_transform(Affine2D().rotate(b.yaw).translate(b.x, b.y) + ax.transData)
        else:
            patch = plt.Circle((b.x, b.y), b.size[0], color=color)
        ax.add_patch(patch)


def draw_start_goal(ax: plt.Axes, layout) -> None:
    """The episode's start (black dot) and goal (yellow star)."""
    ax.plot(*layout.start[:2], "ko", ms=6, label="start")
    ax.plot(*layout.goal, "y*", ms=14, mec="k", label="goal")


def frame_panel(ax: plt.Axes, lo, hi) -> None:
    """A world-frame panel over [lo, hi] (x, y), metres, at equal scale."""
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")


def run_path(env, method, obs: dict, info: dict) -> tuple[list[tuple[float, float]], dict]:
    """Drive `method` to the episode's end: the robot's (x, y) path and the episode metrics."""
    path, done = [(env.state.x, env.state.y)], False
    while not done:
        obs, _, term, trunc, info = env.step(method.act(obs, info))
        path.append((env.state.x, env.state.y))
        done = term or trunc
    env.close()
    return path, info["episode_metrics"]


def compare_runs(
    family: str, index: int, switch: str, offset: int = 0
) -> tuple[object, plt.Figure, list[tuple]]:
    """The suite's episode `family` `index` (offset 0: the frozen suite) run to its end by
    RECAST-MPC with the `NavigatorConfig` flag `switch` off and on (one torch thread, as the
    benchmark runs): its layout, a row of two panels and, per panel, (axes, flag, path (T, 2),
    episode metrics)."""
    import numpy as np
    import torch

    from recast_policy.runtime.navigator import NavigatorConfig

    torch.set_num_threads(1)
    spec = next(s for s in suite_episodes("dynanav85", offset) if s.family == family and s.index == index)
    layout = episode_layout(spec)
    fig, axes = plt.subplots(1, 2, figsize=(12, 5))
    runs = []
    for ax, on in zip(axes, (False, True), strict=True):
        path, m = run_path(*start_mpc(spec.family, layout, NavigatorConfig(**{switch: on})))
        runs.append((ax, on, np.array(path), m))
    return layout, fig, runs


def draw_pair_runs(layout, runs: list[tuple], what: str) -> list[plt.Axes]:
    """Each panel of `compare_runs` on a pass-between episode: the bodies (the instructed pair
    in red), the segment between the pair the metric counts a crossing of, the robot's path,
    the start and the goal, titled with or without `what` and the episode's verdict; the axes."""
    import numpy as np

    ins = layout.instruction
    a, b = (layout.body_named(n) for n in ins.objects)
    for ax, on, path, m in runs:
        draw_bodies(ax, layout, ins.objects)
        ax.plot([a.x, b.x], [a.y, b.y], "r--", lw=1, label="between the pair")
        ax.plot(path[:, 0], path[:, 1], "tab:green", lw=1.5, label="robot")
        draw_start_goal(ax, layout)
        frame_panel(ax, np.minimum(path.min(0), [a.x, a.y]) - 2.0, np.maximum(path.max(0), [a.x, a.y]) + 2.0)
        verdict = "passed between" if m["compliant"] else "never passed between"
        ax.set_title(f"{'with' if on else 'without'} {what}: {verdict}, success {m['success']}")
    return [r[0] for r in runs]
