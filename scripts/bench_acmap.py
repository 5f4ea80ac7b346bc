"""Median latency of each AC map stage with one thread (issue: foundation, Eq. 1-8).

Measures, on the synthetic scene at the default sizes (224x224 maps, 240x200 BEV, K = 10,
H = 10): the pivot build, and the current-frame path that runs every control step
(M^T and M^C from given grounding outputs, composition, BEV rasterisation, M_score) plus
scoring K candidates. Target: current rebuild + scoring <= 5 ms median.

    python scripts/bench_acmap.py [--repeats 300] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from dataclasses import dataclass

import torch

from recast_policy.acmap import (
    ACMapConfig,
    build_frame_maps,
    collision_map_bev,
    collision_map_image,
    compose_input,
    rasterize_ground,
    score_map,
    terrain_map,
)
from recast_policy.acmap.synthetic import synthetic_scene
from recast_policy.selection import select_mode
from recast_policy.utils import timing


@dataclass
class Args:
    repeats: int = 300
    json: str | None = None


def fan_candidates(k: int, h: int) -> torch.Tensor:
    """K straight-ish rays fanning over +-35 degrees, H waypoints up to 5 m: (1, K, H, 2)."""
    ang = torch.linspace(-0.6, 0.6, k)
    r = torch.linspace(0.5, 5.0, h)
    return torch.stack([r[None] * torch.cos(ang[:, None]), r[None] * torch.sin(ang[:, None])], -1)[None]


def median_ms(fn: Callable[[], object], repeats: int) -> float:
    return timing.median_ms(fn, repeats, warmup=10)


def main(args: Args) -> dict[str, float]:
    torch.set_num_threads(1)
    cfg = ACMapConfig.preset("sim")
    cam, bev = cfg.camera, cfg.bev
    sc = synthetic_scene(cfg)
    kw = dict(radius=cfg.radius, half_width=cfg.robot_half_width, skirt_sigma=cfg.collision_skirt_sigma)
    pivot = build_frame_maps(
        sc.probs, sc.label_scores, sc.objects, cfg, zone_scores=sc.zone_scores, gaps=sc.gaps
    )
    cand = fan_candidates(cfg.num_modes, cfg.horizon)
    odom = torch.tensor([[0.4, 0.05, 0.03]])
    mt = terrain_map(sc.probs, sc.label_scores, sigma=cfg.sigma_terrain_px)
    mc = collision_map_image(sc.objects, cam, **kw)

    def current_step() -> None:
        cur = build_frame_maps(sc.probs, sc.label_scores, sc.objects, cfg)
        select_mode(
            cand, sc.goal, cur.score, cur.coverage, pivot.score, pivot.coverage, odom, bev, cfg.selection
        )

    cur = build_frame_maps(sc.probs, sc.label_scores, sc.objects, cfg)
    bev_t, _ = rasterize_ground(mt, cam, bev)
    bev_c = collision_map_bev(sc.objects, bev, **kw)
    stages: dict[str, Callable[[], object]] = {
        "terrain M^T (Eq. 1)": lambda: terrain_map(sc.probs, sc.label_scores, sigma=cfg.sigma_terrain_px),
        "collision M^C image": lambda: collision_map_image(sc.objects, cam, **kw),
        "compose M_in (Eq. 2)": lambda: compose_input(mt, mc, gamma=cfg.gamma),
        "BEV rasterise": lambda: rasterize_ground(mt, cam, bev),
        "collision M^C BEV": lambda: collision_map_bev(sc.objects, bev, **kw),
        "M_score (Eq. 5)": lambda: score_map(bev_t, bev_c),
        "selection K=10 (Eq. 6-8)": lambda: select_mode(
            cand, sc.goal, cur.score, cur.coverage, pivot.score, pivot.coverage, odom, bev, cfg.selection
        ),
        "pivot build (all four)": lambda: build_frame_maps(
            sc.probs, sc.label_scores, sc.objects, cfg, zone_scores=sc.zone_scores, gaps=sc.gaps
        ),
        "current rebuild + scoring (target <= 5 ms)": current_step,
    }
    results = {name: median_ms(fn, args.repeats) for name, fn in stages.items()}
    print(f"AC map stage latencies, median of {args.repeats}, 1 thread, torch {torch.__version__}")
    for name, ms in results.items():
        print(f"  {name:<45s} {ms:7.3f} ms")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=2)
    return results


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--repeats", type=int, default=Args.repeats)
    p.add_argument("--json", default=None, help="also write the figures to this JSON file")
    a = p.parse_args()
    if a.repeats < 1:
        p.error(f"--repeats must be >= 1, got {a.repeats}")
    main(Args(**vars(a)))
