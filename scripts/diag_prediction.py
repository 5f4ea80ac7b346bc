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
* `route_follow`: a walker within 0.7 m of the robot's true shortest route and walking along it
  (either way) follows it (`route_follow_prediction`): a lane-following prior, privileged here
  (the true route); the suite's "oncoming" people walk that route;
* `history`: what walkers did next where they walked before in this crowd's walk, at the same
  place and heading (`history_prediction`): every person's true track since the start, so an
  upper bound for learning the episode's walks from a camera's tracks;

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

Session 53, the same command with `route_follow` and `history` (`docs/results/dynanav85_avx512/
diag_prediction.json`, which also splits the errors by the people's roles): at 1 / 2 / 3 s
`route_follow` 0.23 / 0.70 / 1.33 m (for the "oncoming" 0.23 / 0.57 / 0.97 against constant
velocity's 0.23 / 0.69 / 1.27) and `history` 0.21 / 0.66 / 1.23 m; the history holds an earlier
walk at the same place and heading for 39 % of the predictions, and there it gives 0.19 / 0.51 /
0.87 m against 0.22 / 0.70 / 1.35. Both are far from `no_turnback`'s 0.05 / 0.24 / 0.58.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from diag_expert_ladder import predict_no_turnback, predict_route_blind
from scipy.sparse.csgraph import dijkstra

from envs.layout import SceneLayout
from envs.pedestrians import Crowd, SocialForceParams
from envs.planning import CostGrid, build_cost_grid
from envs.protocol import episode_layout, pedestrian_params, suite_episodes
from envs.scenes.common import _shortest

DT = 0.1
"""Seconds per crowd step (the environment's)."""
SAMPLE = 2.0
"""Seconds between two predictions of the same crowd."""
HORIZONS = (1.0, 2.0, 3.0)
"""Seconds ahead each prediction is checked."""
PREDICTORS = ("cv", "route_blind", "no_turnback", "geodesic", "route_follow", "history")
GEODESIC_RES = 0.2
"""Metres per cell of the `geodesic` predictor's grid (the crowd plans on 0.1 m cells)."""
ROLE_CODES = {"crosser": 0, "oncoming": 1, "wanderer": 2}
"""Codes of the people's roles (`envs.scenes.common._people`) in `prediction_errors`' "role"."""
EXTRA = ("role", "history_used")
"""`prediction_errors` rows that are not a predictor's errors: each prediction's person's role
code and whether `history_prediction` found an earlier walk for it."""
PARKED = np.array([-1000.0, -1000.0])
"""Where the robot stands while the crowd walks: out of everyone's reach."""


LOOK = 1.0
"""Metres along a candidate path at which its heading is compared with the walker's."""
FOLLOW_NEAR = 0.7
"""Metres: a walker this close to the route `route_follow_prediction` reads may follow it."""
FOLLOW_COS = 0.9
"""Cosine between a walker's velocity and the route's direction above which it follows it."""
HISTORY_RADIUS = 0.5
"""Metres: `history_prediction` reads earlier walks that passed this close to the walker."""
HISTORY_COS = 0.8
"""Cosine between the walker's velocity and an earlier walk's above which that walk is read."""


def route_follow_prediction(
    path: np.ndarray,
    pos: np.ndarray,
    vel: np.ndarray,
    steps: int,
    dt: float,
    near: float = FOLLOW_NEAR,
    cos: float = FOLLOW_COS,
    min_speed: float = 0.3,
) -> np.ndarray:
    """(steps, P, 2) positions of people at `pos` (P, 2) walking `vel` (P, 2): a walker (faster
    than `min_speed`) within `near` m of the polyline `path` (M, 2) and walking along it either
    way (|cosine| with the nearest segment's direction above `cos`) follows the polyline at its
    speed, shifted by its present offset from it (in the world frame), and stops at its end;
    everyone else keeps constant velocity. In the suite's scenes, the robot's own shortest route
    is the corridor the "oncoming" people walk (`envs.scenes.common._oncoming`)."""
    if path.ndim != 2 or path.shape[0] < 2 or path.shape[1] != 2:
        raise ValueError(f"path must be (M >= 2, 2), got {path.shape}")
    t = np.arange(1, steps + 1) * dt
    out = pos[None] + vel[None] * t[:, None, None]
    seg = np.diff(path, axis=0)
    length = np.linalg.norm(seg, axis=1)
    keep = length > 1e-9
    a, seg, length = path[:-1][keep], seg[keep], length[keep]
    if len(a) == 0:
        return out
    pts = np.concatenate([a, a[-1:] + seg[-1:]])
    arc = np.concatenate([[0.0], np.cumsum(length)])
    u = seg / length[:, None]
    for k in range(len(pos)):
        speed = float(np.linalg.norm(vel[k]))
        if speed <= min_speed:
            continue
        along = np.clip(((pos[k] - a) * u).sum(1), 0.0, length)
        foot = a + u * along[:, None]
        i = int(np.linalg.norm(foot - pos[k], axis=1).argmin())
        c = float(u[i] @ vel[k]) / speed
        if np.linalg.norm(foot[i] - pos[k]) > near or abs(c) < cos:
            continue
        s = np.clip(arc[i] + along[i] + math.copysign(1.0, c) * speed * t, 0.0, arc[-1])
        off = pos[k] - foot[i]
        out[:, k, 0] = np.interp(s, arc, pts[:, 0]) + off[0]
        out[:, k, 1] = np.interp(s, arc, pts[:, 1]) + off[1]
    return out


def history_prediction(
    past_pos: np.ndarray,
    past_vel: np.ndarray,
    past_active: np.ndarray,
    pos: np.ndarray,
    vel: np.ndarray,
    steps: int,
    dt: float,
    radius: float = HISTORY_RADIUS,
    cos: float = HISTORY_COS,
    min_speed: float = 0.3,
) -> tuple[np.ndarray, np.ndarray]:
    """(steps, P, 2) positions of people at `pos` (P, 2) walking `vel` (P, 2), and which (P,)
    walkers the history informed: each walker's constant-velocity walk plus the mean (weighted
    by 1 / (distance + 0.1 m)) of how far earlier walks strayed from their own constant
    velocity over the next `steps`, read from every moment of `past_pos`, `past_vel` (S, Q, 2)
    and `past_active` (S, Q) (S moments `dt` apart, the oldest first, of Q people) at which a
    walker was within `radius` m and `cos` of the heading and whose next `steps` are known.
    A nonparametric "what happened here before" predictor: it needs no route, only that people
    walk the same ground again (back and forth on their routes, in the suite's scenes)."""
    t = np.arange(1, steps + 1) * dt
    out = pos[None] + vel[None] * t[:, None, None]
    used = np.zeros(len(pos), bool)
    known = past_pos.shape[0] - steps
    if known <= 0:
        return out, used
    hp, hv = past_pos[:known], past_vel[:known]
    hs = np.linalg.norm(hv, axis=-1)
    for k in range(len(pos)):
        speed = float(np.linalg.norm(vel[k]))
        if speed <= min_speed:
            continue
        d = np.linalg.norm(hp - pos[k], axis=-1)
        align = (hv @ vel[k]) / np.maximum(hs * speed, 1e-9)
        s, j = np.nonzero((d < radius) & (align > cos) & past_active[:known] & (hs > min_speed))
        alive = past_active[s + steps, j]
        s, j = s[alive], j[alive]
        if len(s) == 0:
            continue
        walk = past_pos[s[:, None] + np.arange(1, steps + 1)[None], j[:, None]] - past_pos[s, j][:, None]
        stray = walk - past_vel[s, j][:, None, :] * t[None, :, None]
        w = 1.0 / (d[s, j] + 0.1)
        out[:, k] += (w[:, None, None] * stray).sum(0) / w.sum()
        used[k] = True
    return out, used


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


def prediction_errors(
    layout: SceneLayout, seconds: float, params: SocialForceParams | None = None
) -> dict[str, np.ndarray]:
    """Per predictor, (len(HORIZONS), K) distances (m) between K predicted and true positions
    of walking people in `layout`'s crowd (under `params`, a suite's `pedestrian_params`) over
    `seconds` of walking."""
    crowd = Crowd(layout.pedestrians, layout.footprints(), params)
    grid = build_cost_grid(layout, None, res=GEODESIC_RES, margin=0.05, clearance_cost=0.5)
    path = _shortest(layout, None)
    roles = list(layout.meta.get("pedestrian_roles") or ["?"] * len(layout.pedestrians))
    n = round(max(HORIZONS) / DT)
    at = [round(h / DT) - 1 for h in HORIZONS]
    out: dict[str, list[np.ndarray]] = {name: [] for name in PREDICTORS}
    out["role"], out["history_used"] = [], []
    past_pos, past_vel, past_active = [], [], []
    every = round(SAMPLE / DT)
    for step in range(1, round(seconds / DT) + 1):
        crowd.step(DT, PARKED, np.zeros(2))
        past_pos.append(crowd.pos.copy())
        past_vel.append(crowd.vel.copy())
        past_active.append(crowd.started & ~crowd.done)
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
        if path is not None:
            preds["route_follow"] = route_follow_prediction(
                path, crowd.pos[walking], crowd.vel[walking], n, DT
            )
        else:
            preds["route_follow"] = preds["cv"]
        preds["history"], used = history_prediction(
            np.stack(past_pos),
            np.stack(past_vel),
            np.stack(past_active),
            crowd.pos[walking],
            crowd.vel[walking],
            n,
            DT,
        )
        for name, p in preds.items():
            out[name].append(np.linalg.norm(p - true, axis=-1)[at])
        out["role"].append(np.array([ROLE_CODES.get(roles[i], -1) for i in np.flatnonzero(walking)])[None])
        out["history_used"].append(used[None].astype(float))
    return {
        k: np.concatenate(v, axis=1) if v else np.zeros((1 if k in EXTRA else len(HORIZONS), 0))
        for k, v in out.items()
    }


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
        errs = prediction_errors(episode_layout(spec), args.seconds, pedestrian_params(spec.suite))
        for k, e in errs.items():
            per_scene.setdefault(spec.family, {}).setdefault(k, []).append(e)
    scenes = {
        f: summarise({k: np.concatenate(d[k], axis=1) for k in PREDICTORS}) for f, d in per_scene.items()
    }
    every_err = {
        k: np.concatenate([e for d in per_scene.values() for e in d[k]], axis=1)
        for k in (*PREDICTORS, *EXTRA)
    }
    overall = summarise({k: every_err[k] for k in PREDICTORS})
    role = every_err["role"][0]
    per_role = {
        r: summarise({k: every_err[k][:, role == c] for k in PREDICTORS}) for r, c in ROLE_CODES.items()
    }
    informed = every_err["history_used"][0] > 0
    history_informed = {
        "share": round(float(informed.mean()), 4) if informed.size else 0.0,
        **summarise({k: every_err[k][:, informed] for k in ("cv", "history")}),
    }
    result = {
        "suite": args.suite,
        "seed_offset": args.seed_offset,
        "every": args.every,
        "seconds": args.seconds,
        "horizons_s": list(HORIZONS),
        "overall": overall,
        "per_scene": scenes,
        "per_role": per_role,
        "history_informed": history_informed,
    }
    for name, s in overall.items():
        print(
            f"{name}: mean error {s['mean_m']} m at {list(HORIZONS)} s, beyond 0.5 m {s['share_over_0.5m']}"
        )
    for r, d in per_role.items():
        print(f"{r} ({d['cv']['n']}): " + ", ".join(f"{k} {v['mean_m']}" for k, v in d.items()))
    print(
        f"history found for {history_informed['share']:.0%}: there cv {history_informed['cv']['mean_m']}, "
        f"history {history_informed['history']['mean_m']}"
    )
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(result, indent=2) + "\n")
        print(f"wrote {args.out}")
    return result


if __name__ == "__main__":
    main()
