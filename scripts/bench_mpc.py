"""Median latency of the training-free navigator's planning stages with one torch thread.

On the synthetic scene (pivot map with all four components, current map, SE(2) odometry
between them, a depth image with a wall-like obstacle) at the default sizes (240x200 BEV,
MPPI N = 192 x 3 iterations, H = 10, 5 substeps): the depth obstacle layer of the current
frame, the cost grid (pivot carried by odometry, overwritten by the current map), the MPC
solve, the full planning step (MPC + veto + rules) and one controller tick. Target: cost
grid + planning step + controller <= 15 ms median (the control step's MPC budget).

    python scripts/bench_mpc.py [--repeats 200] [--out outputs/bench_mpc.json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
from collections.abc import Callable
from dataclasses import asdict, dataclass

import torch

from recast_policy.acmap import ACMapConfig, build_frame_maps, pixel_centres, pixel_to_ground, project_points
from recast_policy.acmap.synthetic import synthetic_scene
from recast_policy.planning import (
    MPCConfig,
    TrainingFreePlanner,
    WaypointController,
    build_cost_grid,
    depth_obstacles,
)
from recast_policy.utils import timing

TARGET_MS = 15.0


@dataclass
class Args:
    repeats: int = 200
    out: str = "outputs/bench_mpc.json"
    samples: int | None = None
    iterations: int | None = None


def scene_depth(cfg: ACMapConfig) -> torch.Tensor:
    """(1, H, W) metric depth of flat ground with a wall 4 m ahead over part of the image."""
    cam = cfg.camera
    xy, valid = pixel_to_ground(pixel_centres(cam, torch.float64), cam)
    _, z = project_points(torch.cat([xy, torch.zeros_like(xy[..., :1])], -1), cam)
    depth = torch.where(valid, z, torch.full_like(z, 100.0))
    depth[:, 140:200] = depth[:, 140:200].clamp(max=4.0)  # a vertical surface 4 m out
    return depth.to(torch.float32)[None]


def timings(fn: Callable[[], object], repeats: int) -> list[float]:
    return timing.time_ms(fn, repeats, warmup=10)


def main(args: Args) -> dict:
    torch.set_num_threads(1)
    acm = ACMapConfig.preset("sim")
    cfg = MPCConfig()
    if args.samples is not None:
        cfg = MPCConfig(num_samples=args.samples)
    if args.iterations is not None:
        cfg = MPCConfig(num_samples=cfg.num_samples, iterations=args.iterations)
    sc = synthetic_scene(acm)
    pivot = build_frame_maps(
        sc.probs, sc.label_scores, sc.objects, acm, zone_scores=sc.zone_scores, gaps=sc.gaps
    )
    cur = build_frame_maps(sc.probs, sc.label_scores, sc.objects, acm)
    odom = torch.tensor([[0.6, 0.05, 0.04]])  # current pose in the pivot frame
    depth = scene_depth(acm)
    obst_pv = depth_obstacles(depth, acm, cfg)
    goal = sc.goal[0]
    planner, ctrl = TrainingFreePlanner(cfg, acm), WaypointController(cfg)

    def obstacles() -> torch.Tensor:
        return depth_obstacles(depth, acm, cfg)

    obst_cur = obstacles()

    def grid(obstacles_cur: torch.Tensor | None = obst_cur):
        return build_cost_grid(
            cur.score, cur.coverage, acm, cfg, score_pv=pivot.score, coverage_pv=pivot.coverage,
            pose_pv_cur=odom, obstacles_cur=obstacles_cur, obstacles_pv=obst_pv,
        )  # fmt: skip

    g = grid()
    plan = planner.plan(g, goal, 0.6, 0.0)
    pose = torch.tensor([0.1, 0.0, 0.01])

    def step() -> None:
        p = planner.plan(grid(), goal, 0.6, 0.0)
        ctrl.command(p, pose, 0.1, 0.6, 0.0)

    def step_with_depth() -> None:
        p = planner.plan(grid(obstacles()), goal, 0.6, 0.0)
        ctrl.command(p, pose, 0.1, 0.6, 0.0)

    stages: dict[str, Callable[[], object]] = {
        "depth obstacles (current frame)": obstacles,
        "cost grid (carry pivot + merge)": grid,
        "MPC solve (MPPI)": lambda: planner.mpc.solve(g, goal, 0.6, 0.0),
        "plan (MPC + veto + rules)": lambda: planner.plan(g, goal, 0.6, 0.0),
        "controller tick": lambda: ctrl.command(plan, pose, 0.1, 0.6, 0.0),
        "grid + plan + controller (target <= 15 ms)": step,
        "depth + grid + plan + controller": step_with_depth,
    }
    raw = {name: timings(fn, args.repeats) for name, fn in stages.items()}
    medians = {name: statistics.median(t) for name, t in raw.items()}
    p90 = {name: statistics.quantiles(t, n=10)[-1] for name, t in raw.items()}
    print(
        f"planning stage latencies, median (p90) of {args.repeats}, 1 thread, torch {torch.__version__}, "
        f"N = {cfg.num_samples} x {cfg.iterations} iterations; plan status {plan.status.name}"
    )
    for name in stages:
        print(f"  {name:<45s} {medians[name]:7.3f} ms  ({p90[name]:6.3f})")
    result = {
        "median_ms": medians,
        "p90_ms": p90,
        "target_ms": TARGET_MS,
        "meets_target": medians["grid + plan + controller (target <= 15 ms)"] <= TARGET_MS,
        "repeats": args.repeats,
        "threads": torch.get_num_threads(),
        "torch": torch.__version__,
        "machine": {
            "processor": platform.processor(),
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
        },
        "mpc_config": asdict(cfg),
        "plan_status": plan.status.name,
    }
    if args.out:
        os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
        with open(args.out, "w") as f:
            json.dump(result, f, indent=2)
    return result


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--repeats", type=int, default=Args.repeats)
    p.add_argument("--out", default=Args.out, help="JSON file for the figures ('' to skip)")
    p.add_argument("--samples", type=int, default=None, help="override MPCConfig.num_samples")
    p.add_argument("--iterations", type=int, default=None, help="override MPCConfig.iterations")
    a = p.parse_args()
    if a.repeats < 2:
        p.error(f"--repeats must be >= 2 (the p90 needs two timings), got {a.repeats}")
    for flag, v in (("--samples", a.samples), ("--iterations", a.iterations)):
        if v is not None and v < 1:
            p.error(f"{flag} must be >= 1, got {v}")
    main(Args(**vars(a)))
