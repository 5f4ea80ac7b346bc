"""Diagnostic: where RECAST-MPC's time goes, rule by rule, and how much of it is spent still.

    python scripts/diag_pace.py --suite=dynanav85 [--seed-offset=S] [--family=F] [--limit=N] \\
        [--workers=W] [--set FIELD=VALUE ...] --out=outputs/diag/pace

Why: the collision rate follows the time spent among people. Capping the privileged expert's
speed at 0.6 m/s (`scripts/diag_expert_ladder.py --method=expert_cv_camera_map_slow`) takes
its episodes from 21.8 s to 30.3 s and its CR from 35.3 to 67.1 on dynanav85 offset 0, about
RECAST-MPC's 74.1 at 33.7 s. This runs RECAST-MPC (its defaults, or `--set` overrides as in
`scripts/eval.py`) and files every 0.1 s step of every episode under what the navigator was
doing then:

* the plan's status (`PlanStatus`), and for anything but GO its reason (the plan's message
  with numbers and brackets dropped, up to its first colon: "route bearing outside the field
  of view", "no feasible rollout", ...);
* for GO, whether the runtime scaled the plan's speed down then: "person slow-down"
  (`NavigatorConfig.person_slow_factor`), "old pivot" (the scheduler's staleness scaling),
  else "as planned";
* whether the robot was still (|v| < `STILL` m/s, from the simulator's state) or moving, and
  whether a person was within `NEAR` m of its centre (the simulator's truth; the navigator
  reads none of it).

Writes DIR/episodes.jsonl (one line per episode, appended as it finishes, so an interrupted run
keeps its finished episodes and a rerun skips them), DIR/summary.json (seconds per episode by
activity, per scene and overall), DIR/pace.md (the same as a table) and DIR/pace.png (still
and moving seconds per activity).
"""

from __future__ import annotations

import argparse
import functools
import json
import re
import sys
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import eval as ev
from diag_standoff import add_episode_arguments, run_resumable, selected_episodes

from envs.nav_env import DT, RecastNavEnv
from envs.protocol import EpisodeSpec, episode_layout
from recast_policy.runtime.method import RecastMPCMethod

STILL = 0.1
"""m/s below which the robot counts as still."""
NEAR = 1.2
"""Metres (robot centre to a person's centre) within which a step counts as near a person:
about the exposure metric's 0.5 m gap (`envs.metrics.EXPOSURE_GAP`) plus the footprint's and a
body's half-widths."""


def activity(status: str | None, message: str, person_scale: float, speed_scale: float) -> str:
    """The activity a step is filed under (the module docstring): "GO: person slow-down",
    "ROTATE: route bearing outside the field of view", ..."""
    if status is None:
        return "no plan"
    if status == "GO":
        if person_scale < 1.0:
            return "GO: person slow-down"
        if speed_scale < 1.0:
            return "GO: old pivot"
        return "GO: as planned"
    reason = re.sub(r"\([^)]*\)", "", message)
    reason = re.sub(r"[-+]?\d+(\.\d+)?", "", reason).split(":")[0]
    reason = " ".join(reason.replace("Δ", "").split())
    return f"{status}: {reason}" if reason else status


def pace_of(spec: EpisodeSpec, overrides: tuple[str, ...] = (), max_seconds: float | None = None) -> dict:
    """Run one episode of RECAST-MPC (at `overrides`, `scripts/eval.py`'s `--set`; to its end or
    at most `max_seconds`) and return its outcome and the seconds it spent in each activity,
    still and moving, near a person and not."""
    import torch

    torch.set_num_threads(1)
    env = RecastNavEnv(spec.family)
    method = RecastMPCMethod(config=ev.navigator_config(overrides))
    obs, info = env.reset(options={"layout": episode_layout(spec)})
    method.reset(obs, info, env)
    nav = method.nav
    seconds: Counter = Counter()
    t, done = 0.0, False
    while not done:
        action = method.act(obs, info)
        plan = nav.plan
        key = activity(
            None if plan is None else plan.status.name,
            "" if plan is None else plan.message or "",
            float(nav.person_scale),
            float(nav.speed_scale),
        )
        st, crowd = env.state, env.crowd
        near = False
        if len(crowd) and crowd.started.any():
            d = np.linalg.norm(crowd.pos[crowd.started] - np.array([st.x, st.y]), axis=1)
            near = bool(d.min() < NEAR)
        motion = "still" if abs(float(st.v)) < STILL else "moving"
        seconds[f"{key}|{motion}|{'near' if near else 'clear'}"] += DT
        obs, _, term, trunc, info = env.step(action)
        t += DT
        done = term or trunc or (max_seconds is not None and t >= max_seconds - 1e-9)
    env.close()
    m = env.monitor
    return {
        "family": spec.family,
        "index": spec.index,
        "offset": spec.offset,
        "time": round(t, 1),
        "success": bool(env.success),
        "collision": bool(any(c["kind"] == "person" for c in m.collisions)),
        "seconds": {k: round(v, 1) for k, v in sorted(seconds.items())},
    }


def summarize(recs: list[dict]) -> dict:
    """Seconds per episode by activity, still and moving and near a person, per scene and
    overall, each activity's rows sorted by its still seconds."""

    def block(rs: list[dict]) -> dict:
        n = max(len(rs), 1)
        acts: dict[str, Counter] = defaultdict(Counter)
        for r in rs:
            for k, v in r["seconds"].items():
                act, motion, near = k.split("|")
                acts[act][motion] += v / n
                if near == "near":
                    acts[act]["near"] += v / n
        rows = {
            a: {"still": round(c["still"], 2), "moving": round(c["moving"], 2), "near": round(c["near"], 2)}
            for a, c in sorted(acts.items(), key=lambda kv: -kv[1]["still"])
        }
        return {
            "episodes": len(rs),
            "time": round(sum(r["time"] for r in rs) / n, 2),
            "still": round(sum(r["still"] for r in rows.values()), 2),
            "near": round(sum(r["near"] for r in rows.values()), 2),
            # people only: the benchmark's CR also counts contacts with static bodies
            "CR_people": round(100.0 * sum(r["collision"] for r in rs) / n, 1),
            "SR": round(100.0 * sum(r["success"] for r in rs) / n, 1),
            "activities": rows,
        }

    out = {"overall": block(recs)}
    for fam in sorted({r["family"] for r in recs}):
        out[fam] = block([r for r in recs if r["family"] == fam])
    return out


def table(summary: dict, top: int = 14) -> str:
    """Markdown: the overall activities (seconds per episode) beside each scene's still seconds."""
    fams = [k for k in summary if k not in ("overall", "run")]
    o = summary["overall"]
    head = ["activity", "still", "moving", "near a person", *(f"{f} still" for f in fams)]
    lines = [
        f"Episodes {o['episodes']}, mean time {o['time']} s, still {o['still']} s, near a person "
        f"{o['near']} s; SR {o['SR']}, episodes with a collision with a person {o['CR_people']} %.",
        "",
        "| " + " | ".join(head) + " |",
        "|" + "---|" * len(head),
    ]
    for act, r in list(o["activities"].items())[:top]:
        per = [f"{summary[f]['activities'].get(act, {}).get('still', 0.0):.2f}" for f in fams]
        row = [act, f"{r['still']:.2f}", f"{r['moving']:.2f}", f"{r['near']:.2f}", *per]
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines) + "\n"


def figure(summary: dict, path: Path, top: int = 12) -> None:
    """Horizontal bars: still and moving seconds per episode of the top activities (overall)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    acts = list(summary["overall"]["activities"].items())[:top][::-1]
    names = [a for a, _ in acts]
    still = [r["still"] for _, r in acts]
    moving = [r["moving"] for _, r in acts]
    fig, ax = plt.subplots(figsize=(9, 0.4 * len(acts) + 1.5))
    y = np.arange(len(acts))
    ax.barh(y, still, color="#c0392b", label=f"still (|v| < {STILL} m/s)")
    ax.barh(y, moving, left=still, color="#7f8c8d", label="moving")
    ax.set_yticks(y, names, fontsize=8)
    o = summary["overall"]
    ax.set_xlabel("seconds per episode")
    ax.set_title(f"Where the time goes: {o['episodes']} episodes, mean {o['time']} s, still {o['still']} s")
    ax.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_episode_arguments(ap)
    ap.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE", help="as scripts/eval.py")
    args = ap.parse_args(argv)
    specs = selected_episodes(ap, args)
    overrides = tuple(args.set)
    ev.navigator_config(overrides)  # a bad override fails here, before any episode runs
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    run_file = out / "run.json"
    run = {"suite": args.suite, "seed_offset": args.seed_offset, "set": list(overrides)}
    if (out / "episodes.jsonl").exists() and run_file.exists() and json.loads(run_file.read_text()) != run:
        ap.error(f"{out} holds a run of {run_file.read_text().strip()}, not {run}: use another --out")
    run_file.write_text(json.dumps(run) + "\n")
    recs = run_resumable(specs, functools.partial(pace_of, overrides=overrides), out, args.workers, "pace")
    summary = summarize(recs)
    summary["run"] = run
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    (out / "pace.md").write_text(table(summary))
    figure(summary, out / "pace.png")
    print(table(summary))
    return summary


if __name__ == "__main__":
    main()
