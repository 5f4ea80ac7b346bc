"""Diagnostic: where the people RECAST-MPC collides with come from, and whether it saw them.

    python scripts/diag_collisions.py --suite=dynanav85 [--seed-offset=S] [--limit=N] \\
        [--workers=W] [--people=tracker|true] --out=outputs/diag/collisions

Runs RECAST-MPC at its defaults (the oracle judge at noise x1, lag 2-6 Δ, as `scripts/eval.py
--method=mpc`) and, for every collision with a person (a new event of the env's monitor),
records from the simulator's truth (the diagnostic reads it; the navigator does not):

* the person's body-frame position and velocity `LAGS` seconds before the event;
* whether the camera's field of view held them then (bearing from the camera within half its
  horizontal field of view);
* whether the navigator's person tracker held a track within `TRACK_GATE` m of them then;
* the robot's speed, the planner's status then, and whether the person ignores the robot.

Measured at session 10's defaults on the frozen dynanav85, offset 0 (docs/results/dynanav85/
diag_collisions.*, docs/results/diag_collisions.png): of 162 collisions with people, 1 s
before 44 were within the camera's 90 degrees, 69 held by a track and 91 neither; 42 of the
85 episodes hold a collision with someone neither seen nor tracked 1 s before: a planner that
avoided every person it tracked would still leave CR near 49 % on this suite, unless it kept
out of those encounters altogether (people who ignore the robot, walking at it from the side
or behind). At session 32's defaults (session 33, `docs/results/dynanav85_epyc*/diag_collisions.*`;
`summary.json`'s `cr_floor_unseen_pct`): offset 0, 42 of 85 episodes (49.4 %); offset 8, 29 of
85 (34.1 %). It is an estimate on the same trajectories: a planner that avoided more would
drive others.

`--people=true` hands the planner every pedestrian's true state in place of its tracks
(`diag_true_people.TruePeopleMPC`; a diagnostic that breaks the data-flow rule on purpose):
every collision left is then the planner's, and "tracked" means "within the 10 m the truth
covers". The summary also files each episode's first collision with a person under the plan
status 0.5 s before it (`first_collision_status_0.5s`): CR counts episodes, so that is the
collision a planner has to avoid.

Writes DIR/collisions.jsonl (one line per collision, appended as episodes finish; a rerun
skips the episodes DIR/episodes.jsonl lists), DIR/summary.json (the shares) and
DIR/collisions.png (where the people were 1 s before, in the robot's frame).
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing as mp
import sys
from collections import Counter, deque
from pathlib import Path

import numpy as np
from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parent))
import eval as ev  # noqa: F401  (registers the mpc method)

from envs.layout import SceneLayout
from envs.nav_env import DT
from envs.protocol import SUITES, EpisodeSpec, episode_env, episode_layout, suite_episodes
from recast_policy.planning.route import body_to_world
from recast_policy.runtime.method import RecastMPCMethod

LAGS = (0.5, 1.0, 2.0)
"""Seconds before a collision at which the person is described."""
TRACK_GATE = 0.6
"""Metres: a track this close to the person's true position counts as tracking them."""
PEOPLE = ("tracker", "true")
"""Where the planner's people come from: the navigator's tracker, or the simulator's truth."""


def describe(
    rel_world: np.ndarray, vel_world: np.ndarray, yaw: float, mount_x: float, hfov_deg: float
) -> dict:
    """Body-frame position and velocity of a person (world offset from the robot `rel_world`,
    world velocity), and whether a camera `mount_x` m ahead of the robot's centre with
    horizontal field of view `hfov_deg` has them within its view's bearing."""
    c, s = math.cos(yaw), math.sin(yaw)
    rot = np.array([[c, s], [-s, c]])  # world -> body
    p = rot @ np.asarray(rel_world, float)
    v = rot @ np.asarray(vel_world, float)
    bearing = math.degrees(math.atan2(p[1], p[0] - mount_x))
    return {
        "xy": [round(float(p[0]), 3), round(float(p[1]), 3)],
        "v": [round(float(v[0]), 3), round(float(v[1]), 3)],
        "bearing_deg": round(bearing, 1),
        "in_view": bool(abs(bearing) <= hfov_deg / 2.0),
    }


def _planner_people(nav, st) -> np.ndarray:
    """(P, 2) world positions of the people the planner was handed this step: what
    `tracker.state_body` gives (the tracks, or the truth under `people="true"`), in world."""
    if nav.tracker is None:
        return np.zeros((0, 2))
    pose = np.array([st.x, st.y, st.yaw])
    return body_to_world(pose, np.asarray(nav.tracker.state_body(pose), float).reshape(-1, 4)[:, :2])


def collisions_of(
    spec: EpisodeSpec,
    layout: SceneLayout | None = None,
    max_seconds: float | None = None,
    people: str = "tracker",
) -> list[dict]:
    """Run one episode (the suite's layout of `spec`, or `layout`; to its end, or at most
    `max_seconds`) and describe each of its collisions with a person. `people="true"` runs
    `diag_true_people.TruePeopleMPC` (every pedestrian's true state in place of the tracker's
    tracks), so a collision there is the planner's, not the camera's."""
    import torch

    torch.set_num_threads(1)
    if people not in PEOPLE:
        raise ValueError(f"people must be one of {PEOPLE}, got {people!r}")
    layout = layout if layout is not None else episode_layout(spec)
    env = episode_env(spec)
    if people == "true":
        from diag_true_people import TruePeopleMPC

        method = TruePeopleMPC()
    else:
        method = RecastMPCMethod()
    obs, info = env.reset(options={"layout": layout})
    method.reset(obs, info, env)
    nav = method.nav
    cam = nav.cfg.acmap.camera
    keep = round(max(LAGS) / DT) + 2
    history: deque = deque(maxlen=keep)
    out: list[dict] = []
    seen = 0
    done = False
    t = 0.0
    while not done:
        action = method.act(obs, info)
        st, crowd = env.state, env.crowd
        plan = nav.record.plan
        tracks = _planner_people(nav, st)
        history.append(
            (
                np.array([st.x, st.y, st.yaw]),
                float(st.v),
                crowd.pos.copy(),
                crowd.vel.copy(),
                tracks.reshape(-1, 2),
                plan.status.name if plan is not None else None,
            )
        )
        obs, _, term, trunc, info = env.step(action)
        t += DT
        done = term or trunc or (max_seconds is not None and t >= max_seconds - 1e-9)
        events = env.monitor.collisions
        for ev_ in events[seen:]:
            if ev_["kind"] != "person" or not len(crowd.pos):
                continue
            i = int(ev_["person"])  # the monitor names the person (its layout index)
            roles = layout.meta.get("pedestrian_roles") or ()
            rec = {
                "family": spec.family,
                "index": spec.index,
                "offset": spec.offset,
                "t": round(t, 1),
                "person": i,
                "role": roles[i] if i < len(roles) else None,
                "ignores_robot": bool(crowd.ignores[i]),
                "robot_speed": round(history[-1][1], 3),
            }
            for lag in LAGS:
                k = round(lag / DT)
                if len(history) <= k:
                    continue
                rpose, v, cpos, cvel, trk, status = history[-1 - k]
                d = describe(cpos[i] - rpose[:2], cvel[i], float(rpose[2]), cam.mount_x, cam.hfov_deg)
                gap = float(np.linalg.norm(trk - cpos[i], axis=1).min()) if len(trk) else math.inf
                d.update(tracked=bool(gap <= TRACK_GATE), robot_speed=round(v, 3), status=status)
                rec[f"before_{lag:g}s"] = d
            out.append(rec)
        seen = len(events)
    env.close()
    return out


def summarize(recs: list[dict], episodes: int) -> dict:
    """Shares of the collisions by what the robot knew 1 s before, and the episodes that hold
    a collision with a person neither in view nor tracked 1 s before: a planner that kept clear
    of every person it saw or tracked would still collide in those, so their share of the
    episodes is a floor on its CR (unless it kept out of those encounters altogether). Records
    without `family`/`index` count as one episode each."""
    one = [r["before_1s"] for r in recs if "before_1s" in r]
    n = len(one)

    def share(xs: list[bool]) -> float | None:
        return round(100.0 * sum(xs) / len(xs), 1) if xs else None

    def episode(k: int, r: dict) -> tuple:
        return (r["family"], r["index"]) if "family" in r and "index" in r else ("record", k)

    hit = {episode(k, r) for k, r in enumerate(recs)}
    unseen = {
        episode(k, r)
        for k, r in enumerate(recs)
        if "before_1s" in r and not (r["before_1s"]["in_view"] or r["before_1s"]["tracked"])
    }
    first: dict[tuple, dict] = {}
    for k, r in enumerate(recs):
        key = episode(k, r)
        if key not in first or r.get("t", 0.0) < first[key].get("t", 0.0):
            first[key] = r
    # What the plan was 0.5 s before each episode's first collision with a person (the
    # decision the robot was acting on), and whether it stood: CR counts episodes, so the
    # first collision is the one a planner must avoid for the episode to count as clean.
    status = Counter(r.get("before_0.5s", {}).get("status") or "none" for r in first.values())
    # By the person's role in the scene (`envs.scenes.common._people`; records before session
    # 44 have none): the first collisions, and for each role the plan 0.5 s before them.
    by_role: dict[str, Counter] = {}
    for r in first.values():
        by_role.setdefault(r.get("role") or "unknown", Counter())[
            r.get("before_0.5s", {}).get("status") or "none"
        ] += 1
    return {
        "first_collision_role": {k: sum(c.values()) for k, c in sorted(by_role.items())},
        "first_collision_role_status_0.5s": {k: dict(c.most_common()) for k, c in sorted(by_role.items())},
        "episodes": episodes,
        "episodes_with_collision": len(hit),
        "first_collision_status_0.5s": dict(status.most_common()),
        "first_collision_robot_below_0.1_m_s": sum(abs(r["robot_speed"]) < 0.1 for r in first.values()),
        "episodes_unseen_untracked_1s": len(unseen),
        "cr_floor_unseen_pct": round(100.0 * len(unseen) / episodes, 1) if episodes else None,
        "collisions": len(recs),
        "described_1s_before": n,
        "in_view_1s_before_pct": share([d["in_view"] for d in one]),
        "tracked_1s_before_pct": share([d["tracked"] for d in one]),
        "robot_below_0.1_m_s_pct": share([abs(r["robot_speed"]) < 0.1 for r in recs]),
        "person_ignores_robot_pct": share([r["ignores_robot"] for r in recs]),
        "tracked_0.5s_before_pct": share([r["before_0.5s"]["tracked"] for r in recs if "before_0.5s" in r]),
        "in_view_2s_before_pct": share([r["before_2s"]["in_view"] for r in recs if "before_2s" in r]),
    }


def figure(recs: list[dict], path: Path, hfov_deg: float, mount_x: float, people: str = "tracker") -> None:
    """Scatter of the people's body-frame positions 1 s before each collision (robot at the
    origin facing up), with their velocity, coloured by whether a track held them (under
    `people="true"`: whether the planner was handed them)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    one = [r["before_1s"] for r in recs if "before_1s" in r]
    fig, ax = plt.subplots(figsize=(6.4, 6.4))
    for tracked, colour, name in ((True, "tab:blue", "tracked"), (False, "tab:red", "not tracked")):
        ds = [d for d in one if d["tracked"] == tracked]
        if not ds:
            continue
        xy = np.array([d["xy"] for d in ds])
        v = np.array([d["v"] for d in ds])
        ax.scatter(-xy[:, 1], xy[:, 0], s=14, c=colour, label=f"{name} ({len(ds)})", zorder=3)
        ax.quiver(-xy[:, 1], xy[:, 0], -v[:, 1], v[:, 0], color=colour, alpha=0.4, scale=12, width=0.003)
    half = math.radians(hfov_deg / 2.0)
    for sgn in (-1, 1):
        ax.plot([0, sgn * 4 * math.sin(half)], [mount_x, mount_x + 4 * math.cos(half)], "k--", lw=0.8)
    ax.add_patch(plt.Rectangle((-0.25, -0.45), 0.5, 0.9, color="0.3", zorder=2))
    ax.set_xlim(-4, 4)
    ax.set_ylim(-4, 4)
    ax.set_aspect("equal")
    ax.set_xlabel("metres to the right")
    ax.set_ylabel("metres ahead")
    ins = sum(d["in_view"] for d in one)
    who = "RECAST-MPC handed the true people" if people == "true" else "RECAST-MPC"
    ax.set_title(
        f"People 1 s before each collision with {who} ({len(one)}):\n"
        f"{ins} within the camera's {hfov_deg:g} degrees (dashed), arrows: their velocity"
    )
    ax.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--suite", default="dynanav85", choices=sorted(SUITES))
    ap.add_argument("--seed-offset", type=int, default=0)
    ap.add_argument("--limit", type=int, default=None)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument(
        "--people",
        default="tracker",
        choices=PEOPLE,
        help="the planner's people: its tracker (the method) or every pedestrian's true state",
    )
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    if args.workers < 1 or (args.limit is not None and args.limit < 1):
        ap.error("--workers and --limit must be >= 1")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    done_file, col_file = out / "episodes.jsonl", out / "collisions.jsonl"
    done = set()
    run_file = out / "run.json"
    run = {"suite": args.suite, "seed_offset": args.seed_offset, "people": args.people}
    if done_file.exists():
        if run_file.exists() and json.loads(run_file.read_text()) != run:
            ap.error(f"{out} holds a run of {run_file.read_text().strip()}, not {run}: use another --out")
        done = {(d["family"], d["index"]) for d in map(json.loads, done_file.read_text().splitlines())}
    run_file.write_text(json.dumps(run) + "\n")
    specs = suite_episodes(args.suite, args.seed_offset, args.limit)
    todo = [s for s in specs if (s.family, s.index) not in done]
    pool = mp.get_context("fork").Pool(args.workers) if args.workers > 1 and len(todo) > 1 else None
    try:
        work = [(spec, args.people) for spec in todo]
        jobs = pool.imap_unordered(_job, work) if pool is not None else map(_job, work)
        for spec, recs in tqdm(jobs, total=len(todo), desc="collisions"):
            # Each finished episode is kept at once: an interrupted run loses only what runs.
            with col_file.open("a") as f:
                f.writelines(json.dumps(r) + "\n" for r in recs)
            with done_file.open("a") as f:
                done_rec = {"family": spec.family, "index": spec.index, "collisions": len(recs)}
                f.write(json.dumps(done_rec) + "\n")
    finally:
        if pool is not None:
            pool.close()
            pool.join()
    recs = [json.loads(line) for line in col_file.read_text().splitlines()] if col_file.exists() else []
    summary = summarize(recs, len(specs))
    summary.update(suite=args.suite, seed_offset=args.seed_offset, people=args.people)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    cam = RecastMPCMethod().config.acmap.camera
    figure(recs, out / "collisions.png", cam.hfov_deg, cam.mount_x, people=args.people)
    return summary


def _job(job: tuple[EpisodeSpec, str]) -> tuple[EpisodeSpec, list[dict]]:
    spec, people = job
    return spec, collisions_of(spec, people=people)


if __name__ == "__main__":
    print(json.dumps(main(), indent=2))
