"""Diagnostic: standoffs between RECAST-MPC and people who wait for it to move.

    python scripts/diag_standoff.py --suite=dynanav85 [--seed-offset=S] [--family=F] \\
        [--episodes=F:I,F:I,...] [--limit=N] [--workers=W] --out=outputs/diag/standoff

Runs RECAST-MPC at its defaults (as `scripts/eval.py --method=mpc`) and, every env step,
reads the simulator's truth (the diagnostic does; the navigator does not) for a **standoff**:
a person who sees the robot (`Pedestrian.ignores_robot` False), has appeared and walks a route,
stands within `NEAR` m of the robot at under `STILL` m/s, and whose next route waypoint lies
within `BLOCKED` m of the robot. The social-force crowd (`envs.pedestrians`) repels such a
person from the robot, so they cannot reach a waypoint the robot stands on and wait about 1 m
away; a robot that waits for them in turn (a doorway both need) stays until the timeout.

Per episode it records the seconds of standoff and of the first one, the seconds the robot
stood still (|v| < 0.05 m/s) and the outcome, to DIR/episodes.jsonl (appended as episodes
finish; a rerun skips the episodes it holds), and the totals to DIR/summary.json.

Measured at session 18's defaults (369525d) on the 25 hospital episodes of dynanav85 offsets 2
and 3 (session 19; `docs/results/dynanav85_epyc_offset2/diag_standoff_hospital.*`, `..._offset3/`):
of the 17 and 15 failed episodes, 9 and 8 hold more than 2 s of standoff and 4 and 3 more than
10 s (the longest 41.1 s and 35.4 s), against at most 8.0 s and 3.1 s in the successful ones;
the robot stands still for 59 % and 55 % of the failed episodes' time (39 % and 33 % of the
successful ones'). The privileged expert fails three of offset 2's four longest (hospital 2, 6
and 15; `docs/results/dynanav85_offset2/expert.*`).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parent))
import eval as ev  # noqa: F401  (registers the mpc method)

from envs.layout import SceneLayout
from envs.nav_env import DT
from envs.protocol import SUITES, EpisodeSpec, episode_env, episode_layout, suite_episodes
from recast_policy.runtime.method import RecastMPCMethod

NEAR = 2.0
"""Metres from the robot's centre within which a waiting person counts."""
STILL = 0.15
"""m/s below which a person stands."""
BLOCKED = 1.2
"""Metres from the robot's centre within which a person's next waypoint is out of their reach."""


def standoff_mask(
    people_xy: np.ndarray,
    people_vel: np.ndarray,
    targets_xy: np.ndarray,
    sees_robot: np.ndarray,
    walking: np.ndarray,
    robot_xy: np.ndarray,
) -> np.ndarray:
    """(P,) bool: the people in a standoff with a robot at `robot_xy` (module docstring).

    Args:
        people_xy, people_vel, targets_xy: (P, 2) positions, velocities and next waypoints.
        sees_robot: (P,) people who react to the robot; walking: (P,) people who have
            appeared and not finished their route.
        robot_xy: (2,) the robot's centre.
    """
    p = np.asarray(people_xy, float).reshape(-1, 2)
    r = np.asarray(robot_xy, float).reshape(2)
    near = np.linalg.norm(p - r, axis=1) < NEAR
    still = np.linalg.norm(np.asarray(people_vel, float).reshape(-1, 2), axis=1) < STILL
    blocked = np.linalg.norm(np.asarray(targets_xy, float).reshape(-1, 2) - r, axis=1) < BLOCKED
    return near & still & blocked & np.asarray(sees_robot, bool) & np.asarray(walking, bool)


def standoff_of(
    spec: EpisodeSpec, layout: SceneLayout | None = None, max_seconds: float | None = None
) -> dict:
    """Run one episode (the suite's layout of `spec`, or `layout`; to its end, or at most
    `max_seconds`) and return its record."""
    import torch

    torch.set_num_threads(1)
    layout = layout if layout is not None else episode_layout(spec)
    env = episode_env(spec)
    method = RecastMPCMethod()
    obs, info = env.reset(options={"layout": layout})
    method.reset(obs, info)
    t, standoff, still, first = 0.0, 0, 0, None
    done = False
    while not done:
        action = method.act(obs, info)
        obs, _, term, trunc, info = env.step(action)
        t += DT
        st, crowd = env.state, env.crowd
        if len(crowd):
            hit = standoff_mask(
                crowd.pos,
                crowd.vel,
                crowd._goals(),
                ~crowd.ignores,
                crowd.started & ~crowd.done,
                np.array([st.x, st.y]),
            )
            if hit.any():
                standoff += 1
                first = round(t, 1) if first is None else first
        still += abs(float(st.v)) < 0.05
        done = term or trunc or (max_seconds is not None and t >= max_seconds - 1e-9)
    env.close()
    return {
        "family": spec.family,
        "index": spec.index,
        "offset": spec.offset,
        "success": bool(info.get("success", False)),
        "time": round(t, 1),
        "standoff_s": round(standoff * DT, 1),
        "first_standoff_t": first,
        "robot_still_s": round(still * DT, 1),
    }


def summarize(recs: list[dict]) -> dict:
    """Totals over the episodes' records."""
    failed = [r for r in recs if not r["success"]]

    def count(rs: list[dict], above: float) -> int:
        return sum(r["standoff_s"] > above for r in rs)

    return {
        "episodes": len(recs),
        "failed": len(failed),
        "failed_with_standoff_over_2s": count(failed, 2.0),
        "failed_with_standoff_over_10s": count(failed, 10.0),
        "succeeded_with_standoff_over_10s": count([r for r in recs if r["success"]], 10.0),
        "standoff_s_total": round(sum(r["standoff_s"] for r in recs), 1),
        "robot_still_share_of_failed_time_pct": (
            round(100.0 * sum(r["robot_still_s"] for r in failed) / sum(r["time"] for r in failed), 1)
            if failed
            else None
        ),
    }


def select_episodes(specs: list[EpisodeSpec], family: str | None, episodes: str | None) -> list[EpisodeSpec]:
    """The specs of `family` (None: all) and, with `episodes` ("FAMILY:INDEX,..."), only those;
    SystemExit on a malformed list. Shared by the diagnostics that take these flags."""
    if family is not None:
        specs = [s for s in specs if s.family == family]
    if episodes:
        want = set()
        for item in episodes.split(","):
            fam, sep, idx = item.strip().partition(":")
            if not sep or not idx.isdigit():
                raise SystemExit(f"--episodes takes FAMILY:INDEX[,FAMILY:INDEX...], got {item!r}")
            want.add((fam, int(idx)))
        specs = [s for s in specs if (s.family, s.index) in want]
    return specs


def add_episode_arguments(ap: argparse.ArgumentParser) -> None:
    """The flags of the diagnostics that run a selection of a suite's episodes."""
    ap.add_argument("--suite", default="dynanav85", choices=sorted(SUITES))
    ap.add_argument("--seed-offset", type=int, default=0)
    ap.add_argument("--family", default=None)
    ap.add_argument("--episodes", default=None, help="FAMILY:INDEX[,...]: only these episodes")
    ap.add_argument("--limit", type=int, default=None)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--out", required=True)


def selected_episodes(ap: argparse.ArgumentParser, args: argparse.Namespace) -> list[EpisodeSpec]:
    """The episodes `add_episode_arguments`' flags select; `ap.error` on bad values or none."""
    if args.workers < 1 or (args.limit is not None and args.limit < 1):
        ap.error("--workers and --limit must be >= 1")
    suite = suite_episodes(args.suite, args.seed_offset, args.limit)
    specs = select_episodes(suite, args.family, args.episodes)
    if not specs:
        ap.error("no episode matches --family / --episodes")
    return specs


def run_resumable(
    specs: list[EpisodeSpec], job: Callable[[EpisodeSpec], dict], out: Path, workers: int, desc: str
) -> list[dict]:
    """Run `job` on every spec that OUT/episodes.jsonl does not hold yet (`workers` processes)
    and return the records of `specs` it then holds. Each finished episode is appended at once,
    so an interrupted run loses only the episodes it was running; a rerun goes on from there.
    A folder holding records of another suite or offset is refused (records from before the
    suite was recorded count as dynanav85's). Shared by the diagnostics that write one record
    per episode."""
    out.mkdir(parents=True, exist_ok=True)
    rec_file = out / "episodes.jsonl"
    runs = {(s.suite, s.offset) for s in specs}
    done = set()
    if rec_file.exists():
        for n, d in enumerate(map(json.loads, rec_file.read_text().splitlines()), 1):
            where = (d.get("suite", "dynanav85"), d.get("offset"))
            if where not in runs:
                raise SystemExit(
                    f"{rec_file}: line {n} is an episode of {where[0]} offset {where[1]}, not of this "
                    f"run ({', '.join(f'{s} offset {o}' for s, o in sorted(runs))}): use another --out"
                )
            done.add((d["family"], d["index"]))
    todo = [s for s in specs if (s.family, s.index) not in done]
    suite_of = {(s.family, s.index): s.suite for s in specs}
    pool = mp.get_context("fork").Pool(workers) if workers > 1 and len(todo) > 1 else None
    try:
        jobs = pool.imap_unordered(job, todo) if pool is not None else map(job, todo)
        for rec in tqdm(jobs, total=len(todo), desc=desc):
            with rec_file.open("a") as f:
                f.write(json.dumps({"suite": suite_of[(rec["family"], rec["index"])], **rec}) + "\n")
    finally:
        if pool is not None:
            pool.close()
            pool.join()
    keys = {(s.family, s.index) for s in specs}
    recs = [json.loads(line) for line in rec_file.read_text().splitlines()]
    return [r for r in recs if (r["family"], r["index"]) in keys]


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_episode_arguments(ap)
    args = ap.parse_args(argv)
    specs = selected_episodes(ap, args)
    out = Path(args.out)
    recs = run_resumable(specs, standoff_of, out, args.workers, "standoff")
    summary = summarize(recs)
    summary.update(suite=args.suite, seed_offset=args.seed_offset)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary


if __name__ == "__main__":
    print(json.dumps(main(), indent=2))
