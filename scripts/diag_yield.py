"""Diagnostic: how RECAST-MPC breaks a yield instruction, and whether it could have kept it.

    python scripts/diag_yield.py --suite=dynanav85 [--seed-offset=S] [--family=F] \\
        [--episodes=F:I,F:I,...] [--limit=N] [--workers=W] [--set FIELD=VALUE ...] \\
        --out=outputs/diag/yield

Runs RECAST-MPC (at its defaults, or with `--set` as `scripts/eval.py`) on the selected
episodes whose instruction is a yield and, every env step, repeats the env monitor's yield test
from the simulator's truth (the diagnostic reads it; the navigator does not): a person within
the instruction's distance, inside the metric's cone and not walking away, while the robot
moves toward them faster than the metric's `yield_speed`. For the first violation of an
episode it describes the person who held the robot longest in the violating stretch:

* when they appeared (`Crowd.started`; a delayed person appears once the robot is
  `SPAWN_CLEARANCE` m from their spawn point, which may be inside the yield distance, and
  under the crowd's revision 1 once nobody already there stands on it);
* where they were when they entered the zone (distance, bearing from the robot's centre and
  from the camera, whether the camera's field of view held them), and the robot's speed then;
* `in_fov_before_s`: seconds since they last stood in the camera's field of view (within
  `FOV_RANGE`; occlusion not tested, so an upper bound on when the camera could have seen
  them), None if never;
* `brake_steps`: the env steps, the entry step included, that the robot's speed toward them
  stays above `yield_speed` under a full stop at its acceleration limit from that speed (the
  metric breaks the yield at `yield_seconds` of them: "unavoidable at entry"), and whether the
  navigator's person tracker held them at entry.

Each violation gets one cause: "appeared" (the person appeared less than 1 s before entering
the zone, within the distance + 0.5 m), "outside view" (entered the zone beyond the camera's
half field of view), or "in view". Writes DIR/episodes.jsonl (one line per yield episode,
appended as episodes finish; a rerun skips the episodes it holds) and DIR/summary.json (the
counts by cause).
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import sys
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import eval as ev
from diag_collisions import describe
from diag_standoff import add_episode_arguments, run_resumable, selected_episodes

from envs.layout import SceneLayout
from envs.metrics import MetricParams
from envs.nav_env import DT
from envs.protocol import EpisodeSpec, episode_env, episode_layout
from envs.robot import RobotLimits
from recast_policy.runtime.method import RecastMPCMethod

APPEARED_WINDOW = 1.0
"""Seconds: a person who appeared this shortly before entering the zone 'appeared' in it."""
APPEARED_MARGIN = 0.5
"""Metres beyond the yield distance within which an appearance counts as in the zone."""
FOV_RANGE = 8.0
"""Metres from the camera within which a person in its field of view counts as in it."""
TRACK_GATE = 0.6
"""Metres: a track this close to the person's true position counts as tracking them."""


def zone_test(
    robot_xy: np.ndarray,
    yaw: float,
    v: float,
    people_xy: np.ndarray,
    people_vel: np.ndarray,
    distance: float,
    params: MetricParams,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The env monitor's yield test (`envs.metrics`): per person (P,), whether they are in the
    zone (within `distance`, inside the cone, not walking away faster than 0.3 m/s), whether
    the robot breaks the yield toward them (in the zone and v cos(bearing) > yield_speed), their
    distance and their bearing (rad, from the robot's centre, signed)."""
    rel = np.asarray(people_xy, float).reshape(-1, 2) - np.asarray(robot_xy, float)
    dist = np.linalg.norm(rel, axis=1)
    ang = np.arctan2(rel[:, 1], rel[:, 0]) - yaw
    bearing = np.arctan2(np.sin(ang), np.cos(ang))
    away = (np.asarray(people_vel, float).reshape(-1, 2) * rel).sum(axis=1) / np.maximum(dist, 1e-6) > 0.3
    zone = (dist < distance) & (np.abs(bearing) < math.radians(params.yield_cone_deg)) & ~away
    breaking = zone & (v * np.cos(bearing) > params.yield_speed)
    return zone, breaking, dist, bearing


def camera_fov(
    robot_xy: np.ndarray, yaw: float, people_xy: np.ndarray, mount_x: float, hfov_deg: float, reach: float
) -> np.ndarray:
    """(P,) whether each person stands within the camera's horizontal field of view (bearing from
    the camera, `mount_x` m ahead of the robot's centre) and `reach` m of it. Occlusion is not
    tested: a person in it may still have been hidden behind a wall or another person."""
    rel = np.asarray(people_xy, float).reshape(-1, 2) - np.asarray(robot_xy, float)
    c, s = math.cos(yaw), math.sin(yaw)
    bx = c * rel[:, 0] + s * rel[:, 1] - mount_x
    by = -s * rel[:, 0] + c * rel[:, 1]
    bearing = np.degrees(np.arctan2(by, bx))
    return (np.abs(bearing) <= hfov_deg / 2.0) & (np.hypot(bx, by) <= reach)


def brake_steps(v: float, bearing: float, params: MetricParams, limits: RobotLimits, dt: float = DT) -> int:
    """Env steps, from the one a person enters the zone in (the robot at speed `v` then), that
    the robot's speed toward them (v cos(bearing)) stays above `params.yield_speed` under a
    full stop at `limits.a_max`: the metric counts each such step, the entry step included, and
    a count of `yield_seconds / dt` or more could not be avoided once they were in."""
    cos = math.cos(bearing)
    toward = v * cos
    if toward <= params.yield_speed or cos <= 0.0:
        return 0
    return math.ceil((toward - params.yield_speed) / (limits.a_max * dt * cos) - 1e-9)


def unavoidable(steps: int, params: MetricParams | None = None, dt: float = DT) -> bool:
    """Whether `brake_steps` steps above the yield speed break the metric's `yield_seconds`."""
    params = params or MetricParams()
    return steps * dt >= params.yield_seconds - 1e-9


def classify(
    appeared_before_entry: float | None, appear_dist: float | None, distance: float, in_view: bool
) -> str:
    """The cause of one violation (see the module's docstring)."""
    if (
        appeared_before_entry is not None
        and appeared_before_entry <= APPEARED_WINDOW + 1e-9
        and appear_dist is not None
        and appear_dist <= distance + APPEARED_MARGIN
    ):
        return "appeared"
    return "in view" if in_view else "outside view"


def yield_of(
    spec: EpisodeSpec,
    overrides: tuple[str, ...] = (),
    layout: SceneLayout | None = None,
    max_seconds: float | None = None,
    method: Any = None,
) -> dict:
    """Run one yield episode (the suite's layout of `spec`, or `layout`; to its end, or at
    most `max_seconds`) and describe its first violation (None if it kept the yield).
    `method` (reset(obs, info, env), act(obs, info)) replaces RecastMPCMethod; a method without
    a navigator (`method.nav`) has no tracks ("tracked" False)."""
    import torch

    torch.set_num_threads(1)
    layout = layout if layout is not None else episode_layout(spec)
    ins = layout.instruction
    if ins is None or ins.kind != "yield":
        raise ValueError(f"{spec.family} {spec.index} of offset {spec.offset} holds no yield instruction")
    env = episode_env(spec)
    method = method if method is not None else RecastMPCMethod(config=ev.navigator_config(overrides))
    obs, info = env.reset(options={"layout": layout})
    method.reset(obs, info, env)
    nav = getattr(method, "nav", None)
    cam = env.camera
    params, limits = env.metric_params, env.limits
    n = len(env.crowd)
    appeared = np.where(env.crowd.started, 0.0, np.nan) if n else np.zeros(0)
    appear_dist = np.full(n, np.nan)  # the robot's distance to each person as they appeared
    last_fov = np.full(n, np.nan)  # when each person was last inside the camera's field of view
    entry: dict[int, dict] = {}  # person -> their state when they last entered the zone
    stretch: Counter = Counter()  # person -> steps they held the robot in the violating stretch
    t = 0.0
    done = False
    rec: dict = {"family": spec.family, "index": spec.index, "offset": spec.offset, "violation": None}
    while not done:
        action = method.act(obs, info)
        tracks = np.zeros((0, 2))
        if nav is not None and nav.tracker is not None:
            tracks = np.array([tr.pos for tr in nav.tracker.tracks]).reshape(-1, 2)
        obs, _, term, trunc, info = env.step(action)
        t += DT
        done = term or trunc or (max_seconds is not None and t >= max_seconds - 1e-9)
        if not n:
            continue
        crowd, st = env.crowd, env.state
        new = np.isnan(appeared) & crowd.started
        appeared = np.where(new, t, appeared)
        robot = np.array([st.x, st.y])
        appear_dist[new] = np.linalg.norm(crowd.pos[new] - robot, axis=1)
        active = np.flatnonzero(crowd.started)
        in_fov = camera_fov(robot, st.yaw, crowd.pos, cam.mount_x, cam.hfov_deg, FOV_RANGE) & crowd.started
        last_fov = np.where(in_fov, t, last_fov)
        zone, breaking, dist, bearing = zone_test(
            robot, st.yaw, st.v, crowd.pos[active], crowd.vel[active], ins.distance, params
        )
        for k, p in enumerate(active.tolist()):
            if not zone[k]:
                entry.pop(p, None)
                continue
            if p not in entry:
                seen = describe(crowd.pos[p] - robot, crowd.vel[p], st.yaw, cam.mount_x, cam.hfov_deg)
                gap = float(np.linalg.norm(tracks - crowd.pos[p], axis=1).min()) if len(tracks) else math.inf
                entry[p] = {
                    "t": round(t, 1),
                    "distance": round(float(dist[k]), 2),
                    "bearing_deg": round(math.degrees(float(bearing[k])), 1),
                    "camera_bearing_deg": seen["bearing_deg"],
                    "in_view": seen["in_view"],
                    "robot_speed": round(float(st.v), 2),
                    "brake_steps": brake_steps(float(st.v), float(bearing[k]), params, limits),
                    "tracked": bool(gap <= TRACK_GATE),
                    "appeared_before_s": None if np.isnan(appeared[p]) else round(t - float(appeared[p]), 1),
                    "in_fov_before_s": None if np.isnan(last_fov[p]) else round(t - float(last_fov[p]), 1),
                    "ignores_robot": bool(crowd.ignores[p]),
                }
        if bool(breaking.any()):
            for k in np.flatnonzero(breaking).tolist():
                stretch[int(active[k])] += 1
        else:
            stretch.clear()
        v = env.monitor.violation
        if rec["violation"] is None and v is not None and v["constraint"] == "yield" and stretch:
            p = stretch.most_common(1)[0][0]
            e = dict(entry.get(p, {}))
            dist_p = None if np.isnan(appear_dist[p]) else round(float(appear_dist[p]), 2)
            e["appeared_at_distance"] = dist_p
            cause = classify(e.get("appeared_before_s"), dist_p, ins.distance, bool(e.get("in_view")))
            rec["violation"] = {"t": round(t, 1), "person": p, "cause": cause, "entry": e}
    rec["success"] = bool(env.success)
    env.close()
    return rec


def summarize(recs: list[dict]) -> dict:
    """Counts of the violations by cause, and how many of them a stop could not have avoided."""
    viol = [r["violation"] for r in recs if r["violation"] is not None]
    return {
        "episodes": len(recs),
        "violations": len(viol),
        "by_cause": dict(Counter(v["cause"] for v in viol)),
        "unavoidable_at_entry": sum(1 for v in viol if v["entry"] and unavoidable(v["entry"]["brake_steps"])),
    }


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_episode_arguments(ap)
    ap.add_argument("--set", action="append", default=[], help="FIELD=VALUE, as scripts/eval.py")
    args = ap.parse_args(argv)
    overrides = tuple(args.set)
    ev.navigator_config(overrides)  # a bad --set fails here, before any episode runs
    specs = [s for s in selected_episodes(ap, args) if s.instruction == "yield"]
    if not specs:
        ap.error("no yield episode among the selected ones")
    job = functools.partial(yield_of, overrides=overrides)
    out = Path(args.out)
    recs = run_resumable(specs, job, out, args.workers, "yield")
    summary = summarize(recs)
    summary.update(suite=args.suite, seed_offset=args.seed_offset, overrides=list(overrides))
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary


if __name__ == "__main__":
    print(json.dumps(main(), indent=2))
