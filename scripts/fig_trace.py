"""Figure: one RECAST-MPC episode seen from above, with every person's track.

    python scripts/fig_trace.py --family=hospital --index=14 [--seed-offset=0] [--seconds=60] \\
        [--no-people] [--crop=6] [--set FIELD=VALUE ...] --out=docs/results/trace_hospital14.png

Runs RECAST-MPC at its defaults (the oracle judge at noise x1, lag 2-6 Δ, as `scripts/eval.py
--method=mpc`; `--set` as there) on one episode of `dynanav85` for at most `--seconds`, and
draws the scene from above: the robot's path in cyan with the seconds written beside it every
2 s, each person's walk as a thin coloured line ending where they stood at the last step,
every collision with a person as a red ring, the goal as a star. `--crop` keeps a square of
that half-width (m) round the start (0: the whole scene). Next to the PNG it writes a JSON with
the robot's pose and the plan's status at every Δ decision, and the collisions.

Traced in session 54 (dynanav85 offset 0): hospital 14 without its people spends 2.5-12.5 s
inside its start room (the door lies behind the robot's left shoulder; the route through
unseen ground heads into the room's west wall, then round the bed, before the camera has seen
the door); with its people, one whose route ends in that room walks into the robot at 13.0 s,
0.0 m from its start.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import eval as ev

from envs.layout import SceneLayout
from envs.nav_env import DT
from envs.pedestrians import PEDESTRIAN_RADIUS
from envs.protocol import SUITES, EpisodeSpec, episode_env, episode_layout, suite_episodes
from envs.world import draw_top_down, top_down_frame
from recast_policy.runtime.method import RecastMPCMethod

SIZE = 900
"""Pixels of the whole-scene picture's side (`crop` 0)."""
CROP_PIXELS = 700
"""Pixels of a cropped picture's side: the scene is drawn large enough for that."""


def trace_episode(
    spec: EpisodeSpec,
    layout: SceneLayout | None = None,
    seconds: float = 60.0,
    overrides: tuple[str, ...] = (),
) -> dict:
    """Run RECAST-MPC on one episode (the suite's layout of `spec`, or `layout`) for at most
    `seconds` and return its trace: the layout, the robot's (t, x, y, yaw) at every step, the
    people's positions at every step, the plan's status at every Δ decision and the collisions."""
    import torch

    if seconds <= 0:
        raise ValueError(f"seconds must be > 0, got {seconds}")
    torch.set_num_threads(1)
    layout = layout if layout is not None else episode_layout(spec)
    env = episode_env(spec)
    method = RecastMPCMethod(config=ev.navigator_config(overrides))
    obs, info = env.reset(options={"layout": layout})
    method.reset(obs, info)
    robot, people, plans = [], [], []
    t, done, last_plan = 0.0, False, None
    try:
        while not done and t < seconds - 1e-9:
            action = method.act(obs, info)
            plan = method.nav.plan
            if plan is not None and plan is not last_plan:
                plans.append({"t": round(t, 2), "status": plan.status.name, "message": plan.message or ""})
                last_plan = plan
            obs, _, term, trunc, info = env.step(action)
            t += DT
            done = term or trunc
            st = env.state
            robot.append((round(t, 2), st.x, st.y, st.yaw))
            people.append(env.crowd.pos.copy() if len(env.crowd) else np.zeros((0, 2)))
        collisions = [dict(c) for c in env.monitor.collisions]
    finally:
        env.close()
    return {
        "layout": layout,
        "robot": np.array(robot, float).reshape(-1, 4),
        "people": np.stack(people) if people else np.zeros((0, 0, 2)),
        "plans": plans,
        "collisions": collisions,
        "seconds": round(t, 2),
    }


def draw_trace(trace: dict, crop: float = 6.0) -> np.ndarray:
    """The trace of `trace_episode` drawn from above (RGB uint8), cropped to a square of
    half-width `crop` m round the start (0: the whole scene)."""
    if crop < 0:
        raise ValueError(f"crop must be >= 0, got {crop}")
    lay: SceneLayout = trace["layout"]
    robot, people = trace["robot"], trace["people"]
    if len(robot) == 0:
        raise ValueError("the trace holds no step")
    end = robot[-1]
    xmin, xmax, ymin, ymax = lay.bounds
    span = max(xmax - xmin, ymax - ymin) + 2.0  # as `draw_top_down` frames the scene
    size = SIZE if crop == 0 else min(4000, max(SIZE, round(CROP_PIXELS * span / (2 * crop))))
    img = draw_top_down(lay, (end[1], end[2], end[3]), people[-1], robot[:, 1:3], size=size)
    img = np.ascontiguousarray(img[..., ::-1])  # cv2 draws in BGR
    px, s = top_down_frame(lay, size)

    for j in range(people.shape[1]):
        colour = tuple(int(c) for c in np.random.default_rng(j).integers(60, 230, 3))
        cv2.polylines(img, [px(people[:, j])], False, colour, 2)
        cv2.putText(img, f"p{j}", tuple(px(people[-1, j])[0] + 5), cv2.FONT_HERSHEY_SIMPLEX, 0.5, colour, 1)
    for c in trace["collisions"]:
        if c.get("kind") == "person":
            r = max(4, int((PEDESTRIAN_RADIUS + 0.1) * s))
            cv2.circle(img, tuple(px(c["where"])[0]), r, (0, 0, 255), 2)
    every = max(1, round(2.0 / DT))
    for k in range(every - 1, len(robot), every):
        q = px(robot[k, 1:3])[0] + np.array([4, -4])
        cv2.putText(
            img, f"{robot[k, 0]:.0f}", tuple(int(v) for v in q), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1
        )
    cv2.drawMarker(img, tuple(px(lay.start[:2])[0]), (0, 0, 0), cv2.MARKER_TILTED_CROSS, 12, 2)
    img = img[..., ::-1]
    if crop > 0:
        x0, y0 = px(lay.start[:2])[0]
        r = int(crop * s)
        img = img[max(0, y0 - r) : y0 + r, max(0, x0 - r) : x0 + r]
    return np.ascontiguousarray(img)


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--suite", default="dynanav85")
    ap.add_argument("--seed-offset", type=int, default=0)
    ap.add_argument("--family", required=True)
    ap.add_argument("--index", type=int, required=True)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--no-people", action="store_true", help="remove all pedestrians")
    ap.add_argument("--crop", type=float, default=6.0, help="half-width (m) round the start; 0: all")
    ap.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE")
    ap.add_argument("--out", required=True, help="the PNG's path (its .json beside it)")
    args = ap.parse_args(argv)
    if args.seconds <= 0 or args.crop < 0:
        ap.error("--seconds must be > 0 and --crop >= 0")
    if args.suite not in SUITES:
        ap.error(f"unknown --suite {args.suite!r}; valid: {', '.join(SUITES)}")
    if Path(args.out).suffix.lower() != ".png":
        ap.error(f"--out must name a .png file (its .json goes beside it), got {args.out}")
    specs = [
        s
        for s in suite_episodes(args.suite, args.seed_offset)
        if (s.family, s.index) == (args.family, args.index)
    ]
    if not specs:
        ap.error(f"{args.suite} offset {args.seed_offset} has no episode {args.family} {args.index}")
    spec = specs[0]
    layout = episode_layout(spec)
    if args.no_people:
        import dataclasses

        layout = dataclasses.replace(layout, pedestrians=())
    trace = trace_episode(spec, layout, args.seconds, tuple(args.set))
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(out), cv2.cvtColor(draw_trace(trace, args.crop), cv2.COLOR_RGB2BGR))
    record = {
        "suite": args.suite,
        "seed_offset": args.seed_offset,
        "family": args.family,
        "index": args.index,
        "no_people": args.no_people,
        "overrides": args.set,
        "seconds": trace["seconds"],
        "robot": [[round(float(v), 3) for v in row] for row in trace["robot"][:: max(1, round(0.5 / DT))]],
        "plans": trace["plans"],
        "collisions": trace["collisions"],
    }
    out.with_suffix(".json").write_text(json.dumps(record, indent=1) + "\n")
    people = [c for c in trace["collisions"] if c.get("kind") == "person"]
    print(f"wrote {out} and its .json: {trace['seconds']} s, {len(people)} collision onsets with people")
    return record


if __name__ == "__main__":
    main()
