"""Diagnostic: how far people walk from their predictions, by predictor and horizon.

    python scripts/diag_prediction.py --suite=dynanav85 [--seed-offset=S] [--every=3] \\
        [--out=outputs/eval/diag_prediction.json]

For every `--every`-th episode of the suite, the episode's crowd walks alone (the robot parked
far outside the scene, so nobody reacts to it) for `--seconds`; every `SAMPLE` seconds each
walking person (started, not done, faster than 0.3 m/s) is predicted 1, 2 and 3 s ahead by

* `cv`: constant velocity, the prediction RECAST-MPC's planner and `expert_cv` use;
* `route_blind`: the crowd's own social-force model with each person's route replaced by a
  straight walk along their present velocity (`diag_expert_ladder.predict_route_blind`):
  walls and other people still act, the waypoints do not;
* `no_turnback`: the crowd model knowing each route up to its end but not the turn back there
  (`diag_expert_ladder.predict_no_turnback`);
* `geodesic`: a map-aware predictor that needs no route: each walker follows the shortest path
  on the true static map (the people's own planning grid) toward the goal whose path sets off
  most nearly along their velocity (`geodesic_prediction`): one rule for what a predictor
  can make of a person's present state and a perfect map (not a proof that none does better);

and compared with where the crowd model takes them (with the robot parked, the model's own
prediction is exact). The printout and the JSON give the mean error and the share of
predictions more than 0.5 m off (two body radii) per horizon and scene.

Measured on dynanav85 offset 0, every third episode (session 39): mean error at 1 / 2 / 3 s
0.23 / 0.73 / 1.41 m for `cv` and 0.22 / 0.71 / 1.34 m for `route_blind`; 73 % and 68 % of
the 3 s predictions more than 0.5 m off. What constant velocity misses is the routes (turns,
doors, the turn back at a route's end), not the social forces. The privileged expert's planner
gets CR 4.7 with the crowd model's prediction over its 3 s rollouts
(`diag_expert_ladder.py --method=expert_model_horizon`) and 37.6 at constant velocity
(`expert_cv`).

Session 45, the same command with the two new predictors (`docs/results/dynanav85_avx512/
diag_prediction.json`): at 1 / 2 / 3 s `no_turnback` 0.05 / 0.24 / 0.58 m and `geodesic`
0.25 / 0.67 / 1.29 m (constant velocity 0.23 / 0.73 / 1.41). Reading the map does not recover
the routes: where a route turns depends on its goal, which a person's present state does not
show. Handed to RECAST-MPC (`diag_true_people.py`, the lattice regime), the crowd model's
prediction gives CR 29.4, `no_turnback` 36.5, `route_blind` 51.8 and constant velocity 57.6.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from diag_expert_ladder import predict_no_turnback, predict_route_blind
from scipy.sparse.csgraph import dijkstra

from envs.layout import SceneLayout
from envs.pedestrians import Crowd
from envs.planning import CostGrid, build_cost_grid
from envs.protocol import episode_layout, suite_episodes

DT = 0.1
"""Seconds per crowd step (the environment's)."""
SAMPLE = 2.0
"""Seconds between two predictions of the same crowd."""
HORIZONS = (1.0, 2.0, 3.0)
"""Seconds ahead each prediction is checked."""
PREDICTORS = ("cv", "route_blind", "no_turnback", "geodesic")
GEODESIC_RES = 0.2
"""Metres per cell of the `geodesic` predictor's grid (the crowd plans on 0.1 m cells)."""
PARKED = np.array([-1000.0, -1000.0])
"""Where the robot stands while the crowd walks: out of everyone's reach."""


LOOK = 1.0
"""Metres along a candidate path at which its heading is compared with the walker's."""


def geodesic_prediction(
    grid: CostGrid, pos: np.ndarray, vel: np.ndarray, steps: int, dt: float, min_speed: float = 0.3
) -> np.ndarray:
    """(steps, P, 2) positions of people at `pos` (P, 2) walking `vel` (P, 2): each walker
    (faster than `min_speed`, on a free cell of `grid`) walks at its speed along the cheapest
    grid path toward the cell, beyond the horizon's walk, whose path has its point `LOOK` m out
    most nearly along the velocity (ties: the straighter path); everyone else keeps constant
    velocity."""
    ny, nx = grid.shape
    t = np.arange(1, steps + 1) * dt
    out = pos[None] + vel[None] * t[:, None, None]
    xs = grid.x0 + (np.arange(ny * nx) % nx + 0.5) * grid.res
    ys = grid.y0 + (np.arange(ny * nx) // nx + 0.5) * grid.res
    for k in range(len(pos)):
        speed = float(np.linalg.norm(vel[k]))
        i, j = (int(v[0]) for v in grid.index(pos[k : k + 1]))
        if speed <= min_speed or not np.isfinite(grid.cost[i, j]):
            continue
        src, reach = i * nx + j, speed * steps * dt
        dist, pred = dijkstra(
            grid.graph(), directed=False, indices=src, return_predecessors=True, limit=3.0 * (reach + 1.0)
        )
        cand = np.flatnonzero(np.isfinite(dist) & (dist >= reach))
        if len(cand) == 0:
            continue
        anc = cand.copy()  # walk each candidate's path back to its point LOOK m from the walker
        while True:
            far = np.hypot(xs[anc] - pos[k, 0], ys[anc] - pos[k, 1]) > LOOK
            step = far & (pred[anc] >= 0)
            if not step.any():
                break
            anc = np.where(step, pred[anc], anc)
        d = np.stack([xs[anc] - pos[k, 0], ys[anc] - pos[k, 1]], 1)
        align = (d @ (vel[k] / speed)) / np.maximum(np.linalg.norm(d, axis=1), 1e-6)
        straight = dist[cand] / np.maximum(np.hypot(xs[cand] - pos[k, 0], ys[cand] - pos[k, 1]), 1e-6)
        node, path = int(cand[int(np.argmax(align - 0.05 * straight))]), []
        while node >= 0 and node != src:
            path.append(node)
            node = int(pred[node])
        pts = np.concatenate([pos[k : k + 1], np.stack([xs[path[::-1]], ys[path[::-1]]], 1)])
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
        out[:, k, 0] = np.interp(speed * t, arc, pts[:, 0])
        out[:, k, 1] = np.interp(speed * t, arc, pts[:, 1])
    return out


def prediction_errors(layout: SceneLayout, seconds: float) -> dict[str, np.ndarray]:
    """Per predictor, (len(HORIZONS), K) distances (m) between K predicted and true positions
    of walking people in `layout`'s crowd over `seconds` of walking."""
    crowd = Crowd(layout.pedestrians, layout.footprints())
    grid = build_cost_grid(layout, None, res=GEODESIC_RES, margin=0.05, clearance_cost=0.5)
    n = round(max(HORIZONS) / DT)
    at = [round(h / DT) - 1 for h in HORIZONS]
    out: dict[str, list[np.ndarray]] = {name: [] for name in PREDICTORS}
    every = round(SAMPLE / DT)
    for step in range(1, round(seconds / DT) + 1):
        crowd.step(DT, PARKED, np.zeros(2))
        if step % every:
            continue
        walking = crowd.started & ~crowd.done & (np.linalg.norm(crowd.vel, axis=1) > 0.3)
        if not walking.any():
            continue
        true = crowd.predict(n, DT, PARKED)[:, walking]
        t = (np.arange(1, n + 1) * DT)[:, None, None]
        preds = {
            "cv": crowd.pos[walking][None] + crowd.vel[walking][None] * t,
            "route_blind": predict_route_blind(crowd, n, DT, PARKED)[:, walking],
            "no_turnback": predict_no_turnback(crowd, n, DT, PARKED)[:, walking],
            "geodesic": geodesic_prediction(grid, crowd.pos[walking], crowd.vel[walking], n, DT),
        }
        for name, p in preds.items():
            out[name].append(np.linalg.norm(p - true, axis=-1)[at])
    return {k: np.concatenate(v, axis=1) if v else np.zeros((len(HORIZONS), 0)) for k, v in out.items()}


def summarise(errors: dict[str, np.ndarray]) -> dict[str, dict[str, list[float] | int]]:
    """Mean error and share beyond 0.5 m per horizon, and the number of predictions."""
    return {
        k: {
            "mean_m": [round(float(x), 4) for x in e.mean(axis=1)] if e.size else [],
            "share_over_0.5m": [round(float(x), 4) for x in (e > 0.5).mean(axis=1)] if e.size else [],
            "n": int(e.shape[1]),
        }
        for k, e in errors.items()
    }


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--suite", default="dynanav85")
    ap.add_argument("--seed-offset", type=int, default=0)
    ap.add_argument("--every", type=int, default=3, help="use every N-th episode of the suite")
    ap.add_argument("--seconds", type=float, default=30.0, help="seconds each crowd walks")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    if args.every < 1 or not args.seconds > max(HORIZONS):
        ap.error(f"--every must be >= 1 and --seconds > {max(HORIZONS)}")
    per_scene: dict[str, dict[str, list[np.ndarray]]] = {}
    for spec in list(suite_episodes(args.suite, args.seed_offset))[:: args.every]:
        errs = prediction_errors(episode_layout(spec), args.seconds)
        for k, e in errs.items():
            per_scene.setdefault(spec.family, {}).setdefault(k, []).append(e)
    scenes = {
        f: summarise({k: np.concatenate(v, axis=1) for k, v in d.items()}) for f, d in per_scene.items()
    }
    names = PREDICTORS
    overall = summarise(
        {k: np.concatenate([e for d in per_scene.values() for e in d[k]], axis=1) for k in names}
    )
    result = {
        "suite": args.suite,
        "seed_offset": args.seed_offset,
        "every": args.every,
        "seconds": args.seconds,
        "horizons_s": list(HORIZONS),
        "overall": overall,
        "per_scene": scenes,
    }
    for name, s in overall.items():
        print(
            f"{name}: mean error {s['mean_m']} m at {list(HORIZONS)} s, beyond 0.5 m {s['share_over_0.5m']}"
        )
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(result, indent=2) + "\n")
        print(f"wrote {args.out}")
    return result


if __name__ == "__main__":
    main()
