"""Diagnostic: where RECAST-MPC's time goes, decision by decision, in failed and successful episodes.

    python scripts/diag_plan_time.py --suite=dynanav85 [--seed-offset=S] [--family=F] \\
        [--episodes=F:I,F:I,...] [--limit=N] [--workers=W] --out=outputs/diag/plan_time

Runs RECAST-MPC at its defaults (as `scripts/eval.py --method=mpc`; `--set` as there) and, every
env step, files the step under what the navigator's plan was and what the base was told to do:

* `first_answer` before the judge's first answer arrives (the navigator holds still);
* a GO plan the navigator itself holds (`go_held`: a stale pivot, `speed_scale` 0, or a
  yield's hold, `person_scale` 0), else by its commanded forward speed v: `go_still` (|v| <
  `STILL` m/s: a GO whose first commands keep the robot where it is, turning at most),
  `go_slow` (< `SLOW` m/s; a yield's creep cap and the person slow-down land here),
  `go_reverse` (below -`STILL`: the people guard's escapes, when it is on) or `go_fast`;
* every other plan by its status (`rotate`, `back_off`, `wait`, `stop_infeasible`, ...);

It also files every step under its **rule** (`rule`): the plan's status and, for anything but
GO, the reason its message gives (numbers and brackets dropped, up to its first colon: "ROTATE:
route bearing outside the field of view", "STOP_INFEASIBLE: no feasible rollout", ...); a GO by
whether the runtime held or scaled its speed down ("GO: yield hold", a yield's `person_scale`
0; "GO: yield creep cap", a yield's cap while someone is in its zone; "GO: person slow-down",
`NavigatorConfig.person_slow_factor`; "GO: old pivot", the scheduler's staleness scaling; "GO:
as planned"). Each rule's seconds are split by whether the robot then stood still (its speed,
from the simulator's state, below `STANDSTILL` m/s) and whether a person was near; `summary.json`'s
`rules` gives them per episode, overall and per scene, DIR/rules.md as a table and
DIR/rules.png as bars (session 41: the collision rate follows the time spent among people, and
this names the rules that spend it). Each rule also gets its **exposure** (the env's own
measure, `envs.metrics.EXPOSURE_GAP`: seconds with a person's body within 0.5 m of the
footprint) and its **collision onsets** (collisions with people that begin in a step of that
rule; the step they begin in, not the decision that led there). The exposure is also split
by whether a person within that gap ignores the robot (`envs.metrics`' `exposure_ignoring`):
those walk on whatever the robot does, while the others make way for it.

It also counts **turn reversals**: a commanded yaw rate beyond `TURN` rad/s whose sign is the
opposite of the last such command's, while the commanded speed is below `CREEP` m/s, filed
under the two plans' statuses ("GO>GO", "GO>ROTATE", ...). And, reading the simulator's truth
(the diagnostic does; the navigator does not), it notes whether a person stood within `NEAR` m
of the robot's centre after the step. Per episode it writes the seconds in each bucket, in
each bucket with someone near, the turn reversals and the outcome to
DIR/episodes.jsonl (appended as episodes finish; a rerun resumes only a run of the same
suite, offset, overrides and `--no-people`, and refuses any other); DIR/summary.json holds the
shares of the failed and the successful episodes' time, overall and per scene, and
DIR/plan_time.png draws them. `--limit` takes the suite's first N episodes (spread over the
scenes) before `--family` and `--episodes` filter them. `--no-people` removes every pedestrian
(as `scripts/eval.py --no-people`): where the time goes when nobody is in the way.

Measured at the defaults of this script's commit (session 24's behaviour) on dynanav85 offset 3 (session 25,
`docs/results/dynanav85_epyc_offset3/diag_plan_time.*`, `docs/results/plan_time.png`): see
`docs/results/README.md`.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import multiprocessing as mp
import re
import sys
from collections import Counter
from pathlib import Path

import numpy as np
from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parent))
import eval as ev
from diag_standoff import add_episode_arguments, selected_episodes

from envs.layout import SceneLayout
from envs.metrics import EXPOSURE_GAP
from envs.nav_env import DT
from envs.protocol import EpisodeSpec, episode_env, episode_layout
from recast_policy.runtime.method import RecastMPCMethod

STILL = 0.05
"""m/s: a GO command slower than this holds the robot where it is."""
SLOW = 0.3
"""m/s: a GO command slower than this (and not still) creeps."""
NEAR = 1.5
"""Metres from the robot's centre within which a person counts as near."""
START_ZONE = 2.0
"""Metres from the episode's start within which the robot is in the start zone (`start_zone`:
session 46 found 28 of RECAST-MPC's 61 first collisions with people on offset 0 there)."""
STANDSTILL = 0.1
"""m/s: below this speed (the base's, not the command's) the robot stands still (`rules`)."""
TURN = 0.1
"""rad/s: a commanded yaw rate beyond this turns (`turn_reversals`)."""
CREEP = 0.1
"""m/s: a turn reversal counts while the commanded speed is below this."""
BUCKETS = (
    "go_fast",
    "go_slow",
    "go_still",
    "go_held",
    "go_reverse",
    "rotate",
    "back_off",
    "wait",
    "stop_infeasible",
    "stop_vetoed",
    "stop_no_progress",
    "stop_unverified",
    "first_answer",
    "other",
)
"""Every bucket, in the figure's order."""


def bucket(status: str | None, v_cmd: float, *, answered: bool = True, held: bool = False) -> str:
    """The bucket of one step (module docstring): the plan's status name (`PlanStatus.name`;
    None: no plan), the commanded forward speed (m/s), whether the judge had answered yet, and
    whether the navigator itself held a GO still (`speed_scale` or `person_scale` 0)."""
    if not answered:
        return "first_answer"
    if status == "GO":
        v = float(v_cmd)
        if held:
            return "go_held"
        if v <= -STILL:
            return "go_reverse"
        return "go_still" if abs(v) < STILL else ("go_slow" if v < SLOW else "go_fast")
    name = (status or "").lower()
    return name if name in BUCKETS else "other"


def rule(
    status: str | None,
    message: str,
    person_scale: float = 1.0,
    speed_scale: float = 1.0,
    yield_capped: bool = False,
) -> str:
    """The rule a step is filed under (module docstring): the plan's status name (None: no plan),
    its message, the runtime's speed scalings then (`person_scale`, `speed_scale`) and whether a
    yield capped the speed (`yield_capped`: the navigator's `_yield_hold`, someone in the yield
    zone). A yield's hold (`person_scale` 0) and its creep cap are filed apart from the
    slow-down near people (`person_scale` `person_slow_factor`): until session 42 the hold was
    filed under the slow-down and the cap under "GO: as planned"."""
    if status is None:
        return "no plan"
    if status == "GO":
        if person_scale <= 0.0:
            return "GO: yield hold"
        if yield_capped:
            return "GO: yield creep cap"
        if person_scale < 1.0:
            return "GO: person slow-down"
        if speed_scale < 1.0:
            return "GO: old pivot"
        return "GO: as planned"
    reason = re.sub(r"\([^)]*\)", "", message)
    reason = re.sub(r"[-+]?\d+(\.\d+)?", "", reason).split(":")[0]
    reason = " ".join(reason.replace("Δ", "").split())
    return f"{status}: {reason}" if reason else status


def turn_reversals(commands: np.ndarray, statuses: list[str | None]) -> Counter:
    """Turn reversals (module docstring) in a sequence of commands (T, 2) (v m/s, w rad/s) and
    the plan statuses they came from (T,), counted by "PREVIOUS>THIS" status pair."""
    u = np.asarray(commands, float).reshape(-1, 2)
    if len(statuses) != len(u):
        raise ValueError(f"{len(u)} commands but {len(statuses)} statuses")
    out: Counter = Counter()
    last_sign, last_status = 0, None
    for (v, w), status in zip(u, statuses, strict=True):
        sign = 1 if w > TURN else (-1 if w < -TURN else 0)
        if sign == 0:
            continue
        if last_sign and sign != last_sign and abs(v) < CREEP:
            out[f"{last_status}>{status}"] += 1
        last_sign, last_status = sign, status
    return out


def plan_time_of(
    spec: EpisodeSpec,
    layout: SceneLayout | None = None,
    max_seconds: float | None = None,
    sets: tuple[str, ...] = (),
    no_people: bool = False,
) -> dict:
    """Run one episode (the suite's layout of `spec`, or `layout`; to its end, or at most
    `max_seconds`; without its pedestrians if `no_people`) and return its record."""
    import torch

    torch.set_num_threads(1)
    layout = layout if layout is not None else episode_layout(spec)
    if no_people:
        layout = dataclasses.replace(layout, pedestrians=())
    env = episode_env(spec)
    method = RecastMPCMethod(config=ev.navigator_config(sets))
    obs, info = env.reset(options={"layout": layout})
    method.reset(obs, info)
    steps, near, rules, exposed, onsets = Counter(), Counter(), Counter(), Counter(), Counter()
    exposed_ignoring: Counter = Counter()
    commands, statuses = [], []
    roles = layout.meta.get("pedestrian_roles") or ()
    first_hit: dict | None = None
    start_xy = np.array(layout.start[:2], float)
    in_start: Counter = Counter()
    left_start: float | None = None
    t, done = 0.0, False
    while not done:
        action = method.act(obs, info)
        nav = method.nav
        plan = nav.plan
        b = bucket(
            plan.status.name if plan is not None else None,
            float(action[0]),
            answered=nav.pivot is not None,
            held=nav.speed_scale <= 0.0 or nav.person_scale <= 0.0,
        )
        r = rule(
            plan.status.name if plan is not None else None,
            (plan.message or "") if plan is not None else "",
            float(nav.person_scale),
            float(nav.speed_scale),
            yield_capped=bool(getattr(nav, "_yield_hold", False)),
        )
        commands.append((float(action[0]), float(action[1])))
        statuses.append(plan.status.name if plan is not None else None)
        exposure0, hits0 = env.monitor.exposure, len(env.monitor.collisions)
        ignoring0 = env.monitor.exposure_ignoring
        obs, _, term, trunc, info = env.step(action)
        t += DT
        if env.monitor.exposure > exposure0:
            exposed[r] += 1
        if env.monitor.exposure_ignoring > ignoring0:
            exposed_ignoring[r] += 1
        new_hits = [c for c in env.monitor.collisions[hits0:] if c["kind"] == "person"]
        onsets[r] += len(new_hits)
        if new_hits and first_hit is None:
            i = int(new_hits[0]["person"])  # the monitor names the person (its layout index)
            role = roles[i] if i < len(roles) else "unknown"
            first_hit = {
                "t": round(t, 1),
                "rule": r,
                "role": role,
                "ignores_robot": bool(env.crowd.ignores[i]),
                "from_start_m": round(
                    float(np.linalg.norm(np.array([env.state.x, env.state.y]) - start_xy)), 2
                ),
            }
        steps[b] += 1
        st, crowd = env.state, env.crowd
        if left_start is None:
            if np.linalg.norm(np.array([st.x, st.y]) - start_xy) > START_ZONE:
                left_start = round(t, 1)
            else:
                in_start[r] += 1
        live = crowd.started if len(crowd) else np.zeros(0, bool)
        close = bool(
            live.any() and np.linalg.norm(crowd.pos[live] - np.array([st.x, st.y]), axis=1).min() < NEAR
        )
        if close:
            near[b] += 1
        still = "still" if abs(float(st.v)) < STANDSTILL else "moving"
        rules[f"{r}|{still}|{'near' if close else 'clear'}"] += 1
        done = term or trunc or (max_seconds is not None and t >= max_seconds - 1e-9)
    env.close()
    return {
        "suite": spec.suite,
        "family": spec.family,
        "index": spec.index,
        "offset": spec.offset,
        "overrides": list(sets),
        "no_people": no_people,
        "instruction": None if layout.instruction is None else layout.instruction.kind,
        "success": bool(info.get("success", False)),
        "collision": bool(env.monitor.collisions),
        "compliant": info.get("episode_metrics", {}).get("compliant"),
        "exposure": round(float(env.monitor.exposure), 1),
        "time": round(t, 1),
        "seconds": {k: round(v * DT, 1) for k, v in sorted(steps.items())},
        "seconds_person_near": {k: round(v * DT, 1) for k, v in sorted(near.items())},
        "turn_reversals": dict(sorted(turn_reversals(np.array(commands), statuses).items())),
        "rules": {k: round(v * DT, 1) for k, v in sorted(rules.items())},
        "rules_exposure": {k: round(v * DT, 1) for k, v in sorted(exposed.items())},
        "rules_exposure_ignoring": {k: round(v * DT, 1) for k, v in sorted(exposed_ignoring.items())},
        "rules_person_collisions": dict(sorted((k, v) for k, v in onsets.items() if v)),
        "first_person_collision": first_hit,
        "left_start_s": left_start,
        "start_rules": {k: round(v * DT, 1) for k, v in sorted(in_start.items())},
    }


def first_collisions(recs: list[dict]) -> dict:
    """The episodes' first collisions with a person (CR counts episodes, so these are the ones
    to avoid) by the rule of the step they began in and the person's role in the scene
    (`envs.scenes.common._people`: crosser, oncoming, wanderer; records before session 44
    carry none)."""
    by: dict[str, Counter] = {}
    for r in recs:
        hit = r.get("first_person_collision")
        if hit:
            by.setdefault(hit["rule"], Counter())[hit["role"]] += 1
    rows = sorted(by.items(), key=lambda kv: -sum(kv[1].values()))
    return {rule: dict(sorted(c.items())) for rule, c in rows}


def start_zone(recs: list[dict]) -> dict:
    """How long the episodes keep the robot within `START_ZONE` of its start before it first
    leaves (`left_start_s`; the episode's time when it never does), under which rules (mean
    seconds per episode), and how many first collisions with a person begin there (records
    before session 46 carry none of this and are left out)."""
    recs = [r for r in recs if "start_rules" in r]
    if not recs:
        return {"episodes": 0}
    stay = [r["left_start_s"] if r["left_start_s"] is not None else r["time"] for r in recs]
    rules: Counter = Counter()
    for r in recs:
        rules.update(r["start_rules"])
    hits = [r["first_person_collision"] for r in recs if r.get("first_person_collision")]
    return {
        "episodes": len(recs),
        "zone_m": START_ZONE,
        "mean_stay_s": round(float(np.mean(stay)), 2),
        "median_stay_s": round(float(np.median(stay)), 2),
        "never_left": sum(r["left_start_s"] is None for r in recs),
        "first_person_collisions": len(hits),
        "of_them_in_zone": sum(h["from_start_m"] <= START_ZONE for h in hits),
        "rules_mean_s": {k: round(v / len(recs), 2) for k, v in rules.most_common()},
    }


def first_collisions_table(table: dict) -> str:
    roles = sorted({role for c in table.values() for role in c})
    lines = [
        "| rule of the step the first collision with a person began in | " + " | ".join(roles) + " | all |",
        "|---|" + "---|" * (len(roles) + 1),
    ]
    for rule, c in table.items():
        lines.append(f"| {rule} | " + " | ".join(str(c.get(k, 0)) for k in roles) + f" | {sum(c.values())} |")
    total = [sum(c.get(k, 0) for c in table.values()) for k in roles]
    lines.append("| all | " + " | ".join(map(str, total)) + f" | {sum(total)} |")
    return "\n".join(lines) + "\n"


def _shares(recs: list[dict]) -> dict:
    total = sum(r["time"] for r in recs)
    if total <= 0:
        return {
            "episodes": len(recs),
            "seconds": 0.0,
            "share_pct": {},
            "share_person_near_pct": {},
            "turn_reversals_per_minute": None,
            "turn_reversals": {},
        }

    def pct(key: str) -> dict:
        out = {b: 100.0 * sum(r[key].get(b, 0.0) for r in recs) / total for b in BUCKETS}
        return {b: round(v, 1) for b, v in out.items() if v > 0}

    reversals: Counter = Counter()
    for r in recs:
        reversals.update(r.get("turn_reversals", {}))
    return {
        "episodes": len(recs),
        "seconds": round(total, 1),
        "share_pct": pct("seconds"),
        "share_person_near_pct": pct("seconds_person_near"),
        "turn_reversals_per_minute": round(60.0 * sum(reversals.values()) / total, 1),
        "turn_reversals": dict(reversals.most_common()),
    }


def summarize(recs: list[dict]) -> dict:
    """Shares (%) of the failed and the successful episodes' time per bucket, overall and per
    scene, and of that time with a person within `NEAR` m."""
    out: dict = {}
    for name, ok in (("failed", False), ("successful", True)):
        group = [r for r in recs if r["success"] is ok]
        out[name] = _shares(group)
        out[name]["per_scene"] = {
            fam: _shares([r for r in group if r["family"] == fam])
            for fam in sorted({r["family"] for r in group})
        }
    return out


def outcomes(recs: list[dict]) -> dict:
    """SR, CR and compliance (%, as `scripts/eval.py` counts them) and the mean exposure (s) of
    the episodes that carry them (records of session 42 on)."""
    rs = [r for r in recs if "collision" in r]
    if not rs:
        return {}
    told = [r["compliant"] for r in rs if r.get("compliant") is not None]
    return {
        "episodes": len(rs),
        "SR": round(100.0 * sum(r["success"] for r in rs) / len(rs), 1),
        "CR": round(100.0 * sum(r["collision"] for r in rs) / len(rs), 1),
        "compliance": round(100.0 * sum(told) / len(told), 1) if told else None,
        "exposure": round(sum(r["exposure"] for r in rs) / len(rs), 2),
    }


def rules_summary(recs: list[dict]) -> dict:
    """Seconds per episode in each rule (`rule`), still and moving and with a person near, over
    all episodes and per scene; each block's rules sorted by their still seconds."""

    def block(rs: list[dict]) -> dict:
        n = max(len(rs), 1)
        acc: dict[str, Counter] = {}
        for r in rs:
            for key, sec in r.get("rules", {}).items():
                name, still, near = key.split("|")
                c = acc.setdefault(name, Counter())
                c[still] += sec / n
                c["near"] += sec / n if near == "near" else 0.0
            for name, sec in r.get("rules_exposure", {}).items():
                acc.setdefault(name, Counter())["exposure"] += sec / n
            for name, sec in r.get("rules_exposure_ignoring", {}).items():
                acc.setdefault(name, Counter())["exposure_ignoring"] += sec / n
            for name, k in r.get("rules_person_collisions", {}).items():
                acc.setdefault(name, Counter())["collisions"] += k
        keys = ("still", "moving", "near", "exposure", "exposure_ignoring")
        rows = {
            name: {**{k: round(c[k], 2) for k in keys}, "collisions": int(c["collisions"])}
            for name, c in sorted(acc.items(), key=lambda kv: -kv[1]["still"])
        }
        return {
            "episodes": len(rs),
            "time": round(sum(r["time"] for r in rs) / n, 2),
            "still": round(sum(v["still"] for v in rows.values()), 2),
            "near": round(sum(v["near"] for v in rows.values()), 2),
            "exposure": round(sum(v["exposure"] for v in rows.values()), 2),
            "exposure_ignoring": round(sum(v["exposure_ignoring"] for v in rows.values()), 2),
            "collisions": sum(v["collisions"] for v in rows.values()),
            "rules": rows,
        }

    out = {"all": block(recs)}
    for fam in sorted({r["family"] for r in recs}):
        out[fam] = block([r for r in recs if r["family"] == fam])
    return out


def _shown(rows: dict, top: int, exposed: int = 8) -> list[str]:
    """The rules a table or figure shows: the `top` with the most still seconds (`rows` is
    sorted so), then any of the `exposed` most exposed ones not among them."""
    names = list(rows)[:top]
    by_exposure = sorted(rows, key=lambda n: -rows[n].get("exposure", 0.0))[:exposed]
    return names + [n for n in by_exposure if n not in names]


def rules_table(rules: dict, top: int = 14) -> str:
    """Markdown: the top rules over all episodes (seconds per episode), with each scene's still
    seconds beside them."""
    scenes = [k for k in rules if k != "all"]
    a = rules["all"]
    head = [
        "rule",
        "still",
        "moving",
        f"person within {NEAR:g} m",
        f"exposure (within {EXPOSURE_GAP:g} m)",
        "of it with someone who ignores the robot",
        "collision onsets",
        *(f"{s} still" for s in scenes),
    ]
    lines = [
        f"{a['episodes']} episodes, mean {a['time']} s, of which still {a['still']} s, with a person "
        f"within {NEAR:g} m {a['near']} s and exposed (a person's body within {EXPOSURE_GAP:g} m of the "
        f"footprint) {a.get('exposure', 0.0)} s ({a.get('exposure_ignoring', 0.0)} s of it with someone "
        f"who ignores the robot); {a.get('collisions', 0)} collisions with people begin, each filed "
        "under the rule of the step it began in.",
        "",
        "| " + " | ".join(head) + " |",
        "|" + "---|" * len(head),
    ]
    for name in _shown(a["rules"], top):
        v = a["rules"][name]
        per = [f"{rules[s]['rules'].get(name, {}).get('still', 0.0):.2f}" for s in scenes]
        row = [
            name,
            f"{v['still']:.2f}",
            f"{v['moving']:.2f}",
            f"{v['near']:.2f}",
            f"{v.get('exposure', 0.0):.2f}",
            f"{v.get('exposure_ignoring', 0.0):.2f}",
            str(v.get("collisions", 0)),
            *per,
        ]
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines) + "\n"


def draw_rules(rules: dict, path: Path, title: str, top: int = 12) -> Path:
    """Horizontal bars of the top rules (all episodes; `_shown`): still and moving seconds per
    episode on the left; on the right the exposed seconds per episode and, beside each bar, the
    collisions with people that began under the rule."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    every = rules["all"]["rules"]
    rows = [(n, every[n]) for n in _shown(every, top)][::-1]
    y = np.arange(len(rows))
    still = np.array([v["still"] for _, v in rows])
    fig, (ax, bx) = plt.subplots(
        1, 2, figsize=(12, 0.4 * len(rows) + 1.5), sharey=True, gridspec_kw={"width_ratios": [2, 1]}
    )
    ax.barh(y, still, color="#c0392b", label=f"still (|v| < {STANDSTILL:g} m/s)")
    ax.barh(y, [v["moving"] for _, v in rows], left=still, color="#7f8c8d", label="moving")
    ax.set_yticks(y, [name for name, _ in rows], fontsize=8)
    ax.set_xlabel("seconds per episode")
    ax.set_title(title)
    ax.legend(loc="lower right")
    exposure = np.array([v.get("exposure", 0.0) for _, v in rows])
    bx.barh(y, exposure, color="#8e44ad", label="exposed")
    ignoring = np.array([v.get("exposure_ignoring", 0.0) for _, v in rows])
    bx.barh(y, ignoring, color="#d2b4de", hatch="//", label="of it, someone who ignores the robot")
    bx.legend(loc="lower right", fontsize=7)
    for yi, e, (_, v) in zip(y, exposure, rows, strict=True):
        bx.text(e, yi, f" {v.get('collisions', 0)}", va="center", fontsize=8)
    bx.set_xlim(0, max(float(exposure.max(initial=0.0)) * 1.3, 0.1))
    bx.set_xlabel(f"exposed seconds per episode (within {EXPOSURE_GAP:g} m)")
    a = rules["all"]
    head = f"exposure {a.get('exposure', 0.0)} s; collision onsets: {a.get('collisions', 0)}"
    bx.set_title(head, fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def draw(summary: dict, path: Path, title: str) -> Path:
    """Stacked bars of the time shares: per scene and overall, failed beside successful."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = []
    for scene in sorted(set(summary["failed"]["per_scene"]) | set(summary["successful"]["per_scene"])):
        for name in ("failed", "successful"):
            s = summary[name]["per_scene"].get(scene)
            if s is not None and s["episodes"]:
                rows.append((f"{scene}, {name} ({s['episodes']})", s["share_pct"]))
    for name in ("failed", "successful"):
        s = summary[name]
        if s["episodes"]:
            rows.append((f"all, {name} ({s['episodes']})", s["share_pct"]))
    fig, ax = plt.subplots(figsize=(10, 0.45 * len(rows) + 1.6))
    cmap = plt.get_cmap("tab20")
    left = np.zeros(len(rows))
    for k, b in enumerate(BUCKETS):
        w = np.array([shares.get(b, 0.0) for _, shares in rows])
        if w.any():
            ax.barh(range(len(rows)), w, left=left, color=cmap(k), label=b)
            left += w
    ax.set_yticks(range(len(rows)), [label for label, _ in rows])
    ax.invert_yaxis()
    ax.set_xlim(0, 100)
    ax.set_xlabel("% of the episodes' time")
    ax.set_title(title)
    ax.legend(ncol=4, fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.12 - 0.2 / len(rows)))
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _resumable(rec_file: Path, run: dict) -> dict[tuple[str, int], dict]:
    """The records DIR/episodes.jsonl holds, by (family, index) (a repeated episode once, the
    newest); SystemExit when any was written by a run of another suite, offset or overrides."""
    if not rec_file.exists():
        return {}
    out = {}
    for line in rec_file.read_text().splitlines():
        rec = json.loads(line)
        got = {
            "suite": rec.get("suite"),
            "offset": rec.get("offset"),
            "overrides": rec.get("overrides"),
            "no_people": rec.get("no_people", False),
        }
        if got != run:
            raise SystemExit(
                f"{rec_file} holds a record of another run ({got}, this run: {run}): use another --out"
            )
        out[(rec["family"], rec["index"])] = rec
    return out


def _collect(jobs, total: int, rec_file: Path) -> None:
    for rec in tqdm(jobs, total=total, desc="plan time"):
        # Each finished episode is kept at once: an interrupted run loses only what runs.
        with rec_file.open("a") as f:
            f.write(json.dumps(rec) + "\n")


def _job(args: tuple[EpisodeSpec, tuple[str, ...], bool]) -> dict:
    spec, sets, no_people = args
    return plan_time_of(spec, sets=sets, no_people=no_people)


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_episode_arguments(ap)
    ap.add_argument("--set", action="append", default=[], help="a NavigatorConfig override, as in eval.py")
    ap.add_argument("--no-people", dest="no_people", action="store_true", help="remove all pedestrians")
    args = ap.parse_args(argv)
    sets = tuple(args.set)
    ev.navigator_config(sets)  # a bad override fails here, before any episode runs
    specs = selected_episodes(ap, args)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rec_file = out / "episodes.jsonl"
    run = {
        "suite": args.suite,
        "offset": args.seed_offset,
        "overrides": list(sets),
        "no_people": args.no_people,
    }
    done = _resumable(rec_file, run)
    todo = [(s, sets, args.no_people) for s in specs if (s.family, s.index) not in done]
    if args.workers > 1 and len(todo) > 1:
        # The context manager terminates the workers on any error (a Ctrl-C, a failed episode)
        # instead of waiting for every queued episode.
        with mp.get_context("fork").Pool(args.workers, maxtasksperchild=4) as pool:
            _collect(pool.imap_unordered(_job, todo), len(todo), rec_file)
    else:
        _collect(map(_job, todo), len(todo), rec_file)
    keys = {(s.family, s.index) for s in specs}
    recs = list(_resumable(rec_file, run).values())
    recs = [r for r in recs if (r["family"], r["index"]) in keys]
    summary = summarize(recs)
    summary.update(
        suite=args.suite, seed_offset=args.seed_offset, overrides=list(sets), no_people=args.no_people
    )
    summary["rules"] = rules_summary(recs)
    summary["outcomes"] = outcomes(recs)
    summary["start_zone"] = start_zone(recs)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    summary["first_collisions"] = first_collisions(recs)
    (out / "rules.md").write_text(
        rules_table(summary["rules"]) + "\n" + first_collisions_table(summary["first_collisions"])
    )
    a = summary["rules"]["all"]
    draw_rules(
        summary["rules"],
        out / "rules.png",
        f"{args.suite} offset {args.seed_offset}: mean {a['time']} s, still {a['still']} s, by rule",
    )
    draw(
        summary,
        out / "plan_time.png",
        f"RECAST-MPC on {args.suite} offset {args.seed_offset}: where the time goes",
    )
    return summary


if __name__ == "__main__":
    print(json.dumps(main(), indent=2))
