"""The benchmark protocol: suites of seeded episodes, the episode runner and the summary.

`dynanav85` mirrors DynaNav's 85 episodes: 25 hospital, 25 office, 25 warehouse and 10
outdoor, goals 8-16 m away, one timeout formula for every method (`timeout_seconds`). Episode
seeds derive from (suite, seed offset, family, index), so different offsets never share an
episode, and `--limit` keeps the scene mix (stratified); a suite that draws another's layouts
(`SUITE_LAYOUTS`: `dynanav85r1`, dynanav85's under the crowd's revision 1) takes that suite's
seeds. 70% of each family's episodes carry an instruction, the family's kinds cycling in a
fixed order.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from envs.layout import SceneLayout
from envs.methods import make_method
from envs.nav_env import RecastNavEnv
from envs.pedestrians import SocialForceParams
from envs.scenes import SPECS, generate
from envs.stats import wilson_interval

__all__ = [
    "FROZEN",
    "SUITES",
    "SUITE_LAYOUTS",
    "SUITE_PEDESTRIANS",
    "EpisodeSpec",
    "check_frozen",
    "dynamics_definition",
    "episode_env",
    "pedestrian_params",
    "run_episode",
    "suite_episodes",
    "suite_hash",
    "summarize",
]

SUITES: dict[str, dict[str, int]] = {
    "dynanav85": {"hospital": 25, "office": 25, "warehouse": 25, "outdoor": 10},
}
SUITES["dynanav85r1"] = SUITES["dynanav85"]  # the same episodes, so the same counts
SUITE_LAYOUTS: dict[str, str] = {"dynanav85r1": "dynanav85"}
"""Suites that draw another suite's layouts: their episodes' seeds are that suite's, so the two
compare episode by episode."""
SUITE_PEDESTRIANS: dict[str, int] = {"dynanav85r1": 1}
"""The pedestrians' `SocialForceParams.revision` of each suite (0 when not listed):
`dynanav85r1` is `dynanav85`'s 85 layouts per offset under revision 1, which fixes two defects
of the crowd model that the frozen `dynanav85` keeps (see `SocialForceParams.revision`)."""
FROZEN: dict[str, str] = {"dynanav85": "c8f50277ccdb38e3", "dynanav85r1": "baa880d128b911ca"}
"""Frozen suites and their `suite_hash` at seed offset 0 (dynanav85 frozen 2026-12-13,
dynanav85r1 on 2026-12-25). The hash covers every episode's layout and the parameters of the
dynamics and metrics they run under (`dynamics_definition`), so a change to the generators or
to those parameters changes it: such a change is a new suite name in `SUITES`, never a silent
edit of a frozen one (`check_frozen`).
The code of the dynamics is not hashed; `tests/envs/test_fingerprint.py` drives four episodes
and compares them with a stored fingerprint instead. One change to the metrics' bookkeeping
was made without a new suite, as it changes no outcome: the `collisions` list's event rule
(`envs.metrics.COLLISION_EVENTS`, session 55).

The value changed once without the suite changing: until session 13 the layout digest hashed
the floats' full precision, and dynanav85 hashed to ee76e497651cf640 on the machines it was
frozen on but to 5ab177988a50998a on an AMD EPYC (AVX2), where one episode's walkway patch
lengths (warehouse 0) came out a last bit apart. With the digest's numbers rounded to
`envs.layout.DIGEST_DECIMALS` places the suite hashes to the value above; its 85 layouts are
those it was frozen with (84 digests equal to the records' at full precision, and the
expert's run on warehouse 0 bit-identical to its record)."""
FAMILY_ORDER = ("hospital", "office", "warehouse", "outdoor")
KIND_ORDER = ("preferred_terrain", "pass_between", "forbidden_terrain", "keep_away", "yield")


@dataclass(frozen=True)
class EpisodeSpec:
    suite: str
    offset: int
    family: str
    index: int
    seed: int
    instruction: str | None


def _seed(suite: str, offset: int, family: str, index: int) -> int:
    suite = SUITE_LAYOUTS.get(suite, suite)
    h = hashlib.sha256(f"{suite}|{offset}|{family}|{index}".encode()).hexdigest()
    return int(h[:8], 16) % (2**31 - 1)


def suite_episodes(suite: str, offset: int = 0, limit: int | None = None) -> list[EpisodeSpec]:
    """The suite's episodes in a fixed order; `limit` keeps each family's share (stratified)."""
    if suite not in SUITES:
        raise ValueError(f"unknown suite {suite!r}; valid: {', '.join(SUITES)}")
    counts = SUITES[suite]
    total = sum(counts.values())
    if limit is not None:
        if limit < 1:
            raise ValueError(f"limit must be >= 1, got {limit}")
        share = {f: counts[f] * min(limit, total) / total for f in counts}
        take = {f: math.floor(share[f]) for f in counts}
        for f in sorted(counts, key=lambda f: share[f] - take[f], reverse=True)[
            : min(limit, total) - sum(take.values())
        ]:
            take[f] += 1
    else:
        take = dict(counts)
    out = []
    for fam in FAMILY_ORDER:
        kinds = [k for k in KIND_ORDER if k in SPECS[fam].kinds]
        n_instructed = 0
        for i in range(counts.get(fam, 0)):
            instructed = (i % 10) < 7
            kind = kinds[n_instructed % len(kinds)] if instructed else None
            n_instructed += instructed
            if i < take.get(fam, 0):
                out.append(EpisodeSpec(suite, offset, fam, i, _seed(suite, offset, fam, i), kind))
    return out


def episode_layout(spec: EpisodeSpec) -> SceneLayout:
    return generate(spec.family, spec.seed, spec.instruction)


def pedestrian_params(suite: str) -> SocialForceParams:
    """The pedestrians' parameters a suite's episodes run under (`SUITE_PEDESTRIANS`; revision
    0, the environment's default, for a suite not listed there or a hand-built spec's name)."""
    return SocialForceParams(revision=SUITE_PEDESTRIANS.get(suite, 0))


def episode_env(spec: EpisodeSpec, **kwargs: Any) -> RecastNavEnv:
    """A `RecastNavEnv` for one of a suite's episodes, under that suite's dynamics; reset it with
    `options={"layout": episode_layout(spec)}`."""
    return RecastNavEnv(spec.family, pedestrians=pedestrian_params(spec.suite), **kwargs)


def dynamics_definition(suite: str = "dynanav85") -> dict:
    """Everything besides the layouts that decides an episode's outcome: the step, the robot's
    limits, the pedestrians' model, the metrics' thresholds, the camera and the timeout."""
    from envs import pedestrians
    from envs.metrics import MetricParams
    from envs.nav_env import DT, timeout_seconds
    from envs.robot import RobotLimits
    from envs.world import EgoCamera

    people = asdict(pedestrian_params(suite))
    out = {
        "dt": DT,
        "robot": asdict(RobotLimits()),
        "pedestrians": people,
        "pedestrian_radius": pedestrians.PEDESTRIAN_RADIUS,
        "spawn_clearance": pedestrians.SPAWN_CLEARANCE,
        "metrics": asdict(MetricParams()),
        "camera": {**EgoCamera().intrinsics(), **EgoCamera().extrinsics()},
        "timeout_10m": timeout_seconds(10.0),
    }
    if people["revision"] == 0:  # the dynamics dynanav85 was frozen with, before the field
        del people["revision"]
    else:
        out["spawn_person_gap"] = pedestrians.SPAWN_PERSON_GAP
    return out


def suite_hash(suite: str, offset: int = 0) -> str:
    """Hash of the full suite's definition at `offset`: every episode's spec and layout, and
    the dynamics they run under (`dynamics_definition`)."""
    h = hashlib.sha256(suite.encode())
    h.update(json.dumps(dynamics_definition(suite), sort_keys=True, default=str).encode())
    for spec in suite_episodes(suite, offset):
        h.update(json.dumps(asdict(spec), sort_keys=True).encode())
        h.update(episode_layout(spec).digest().encode())
    return h.hexdigest()[:16]


def check_frozen(suite: str) -> str:
    """Return the suite's hash at offset 0; raise if a frozen suite's definition has changed."""
    got = suite_hash(suite, 0)
    want = FROZEN.get(suite)
    if want is not None and got != want:
        raise RuntimeError(
            f"suite {suite!r} is frozen at hash {want}, but this code defines it as {got}: a change "
            "to its generators, dynamics or metrics must go under a new suite name in "
            "envs.protocol.SUITES, never into a frozen suite"
        )
    return got


def episode_record(spec: EpisodeSpec, layout: SceneLayout, method: str, info_end: dict, steps: int) -> dict:
    """The common fields of one episode's record (a line of episodes.jsonl)."""
    return {
        "suite": spec.suite,
        "offset": spec.offset,
        "family": spec.family,
        "index": spec.index,
        "seed": spec.seed,
        "method": method,
        "instruction_text": None if layout.instruction is None else layout.instruction.text,
        **info_end["episode_metrics"],
        "steps": steps,
    }


def run_episode(
    spec: EpisodeSpec,
    method_name: str,
    video: str | None = None,
    remove_people: bool = False,
    method_kwargs: dict | None = None,
) -> dict:
    """Run one episode and return its record (one line of episodes.jsonl)."""
    import dataclasses

    layout = episode_layout(spec)
    if remove_people:
        layout = dataclasses.replace(layout, pedestrians=())
    method = make_method(method_name, **(method_kwargs or {}))
    env = episode_env(spec, render_mode="rgb_array" if video else None)
    try:
        obs, info = env.reset(options={"layout": layout})
        method.reset(obs, info, env if method.privileged else None)
        frames, env_time, steps, done, info_end = [], 0.0, 0, False, {}
        ped_tracks, robot_path = [], []
        while not done:
            action = method.act(obs, info)
            t0 = time.perf_counter()
            obs, _, term, trunc, info = env.step(action)
            env_time += time.perf_counter() - t0
            steps += 1
            done = term or trunc
            robot_path.append((env.state.x, env.state.y))
            ped_tracks.append([p[:2] for p in info["people"]])
            if video:
                frames.append(_video_frame(obs, env))
            if done:
                info_end = info
    finally:
        env.close()
    rec = {
        **episode_record(spec, layout, method_name, info_end, steps),
        "env_steps_per_s": steps / max(env_time, 1e-9),
        "layout_digest": layout.digest(),
        "ped_near_path": _ped_near_path(np.array(robot_path), ped_tracks),
    }
    if video:
        _write_video(video, frames)
    return rec


def _ped_near_path(path: np.ndarray, tracks: list, radius: float = 1.0) -> bool:
    """Did any pedestrian come within `radius` of the robot's path (at any time)?"""
    pts = [np.asarray(t, float).reshape(-1, 2) for t in tracks if len(t)]
    if not pts or len(path) == 0:
        return False
    ped = np.unique(np.round(np.concatenate(pts) / 0.1).astype(np.int64), axis=0) * 0.1
    robot = np.unique(np.round(path / 0.1).astype(np.int64), axis=0) * 0.1
    for k in range(0, len(ped), 2000):
        if (np.linalg.norm(ped[k : k + 2000, None] - robot[None], axis=2) < radius).any():
            return True
    return False


def _video_frame(obs: dict, env: RecastNavEnv) -> np.ndarray:
    import cv2

    top = cv2.resize(env.render(), (obs["rgb"].shape[0], obs["rgb"].shape[0]))
    frame = np.concatenate([obs["rgb"], top], axis=1)
    text = obs["instruction"] or "(no instruction)"
    cv2.putText(
        frame,
        text[:60],
        (4, frame.shape[0] - 6),
        cv2.FONT_HERSHEY_SIMPLEX,
        0.38,
        (255, 255, 255),
        1,
        cv2.LINE_AA,
    )
    return frame


def _write_video(path: str, frames: list[np.ndarray], fps: int = 10) -> None:
    import cv2

    Path(path).parent.mkdir(parents=True, exist_ok=True)
    h, w = frames[0].shape[:2]
    out = cv2.VideoWriter(path, cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
    for f in frames:
        out.write(f[..., ::-1])
    out.release()


def load_records(path: str | Path) -> dict[tuple, dict]:
    """The episode records of a run (an eval output folder or its episodes.jsonl) by (suite,
    offset, family, index)."""
    p = Path(path)
    if p.is_dir():
        p = p / "episodes.jsonl"
    if not p.is_file():
        raise FileNotFoundError(f"no episodes.jsonl at {path}")
    out: dict[tuple, dict] = {}
    for n, line in enumerate(p.read_text().splitlines(), 1):
        if not line.strip():
            continue
        try:
            r = json.loads(line)
            key = (r["suite"], r["offset"], r["family"], r["index"])
        except (json.JSONDecodeError, KeyError) as e:
            raise ValueError(f"{p}, line {n} is not an episode record ({e})") from e
        if key in out and out[key].get("method") != r.get("method"):
            raise ValueError(
                f"{p}, line {n}: {key[2]} {key[3]} of offset {key[1]} again, by method {r.get('method')!r} "
                f"after {out[key].get('method')!r}: a file of two runs"
            )
        out[key] = r
    return out


def _mean(xs: list[float]) -> float | None:
    xs = [x for x in xs if x is not None]
    return float(np.mean(xs)) if xs else None


def _block(recs: list[dict]) -> dict:
    n = len(recs)
    if n == 0:
        return {"episodes": 0}
    ins = [r for r in recs if r["instruction"] is not None]
    ins_ok = [r for r in ins if r["success"]]
    pct = lambda xs: 100.0 * float(np.mean(xs)) if xs else None  # noqa: E731
    rates = [r["env_steps_per_s"] for r in recs]
    return {
        "episodes": n,
        "SR": pct([r["success"] for r in recs]),
        "NE": _mean([r["NE"] for r in recs]),
        "SPL": pct([r["SPL"] for r in recs]),
        "CR": pct([r["collision"] for r in recs]),
        "compliance": pct([r["compliant"] for r in ins]),
        "compliance_success": pct([r["compliant"] for r in ins_ok]),
        "clean_SR": pct([r["clean_success"] for r in recs]),
        "instructed": len(ins),
        "path_length": _mean([r["path_length"] for r in recs]),
        "time": _mean([r["time"] for r in recs]),
        "min_person_dist": _mean([r["min_person_dist"] for r in recs]),
        # records written before the exposure metric have none: their mean is None
        "exposure": _mean([r.get("exposure") for r in recs]),
        "exposure_ignoring": _mean([r.get("exposure_ignoring") for r in recs]),
        "env_steps_per_s_median": float(np.median(rates)),
        "env_steps_per_s_p5": float(np.percentile(rates, 5)),
        # 95 % Wilson intervals, in percent (`envs.stats`): one episode of 85 is 1.2 points.
        "SR_ci95": _ci([r["success"] for r in recs]),
        "CR_ci95": _ci([r["collision"] for r in recs]),
        "compliance_ci95": _ci([r["compliant"] for r in ins]) if ins else None,
    }


def _ci(outcomes: list[bool]) -> list[float]:
    lo, hi = wilson_interval(int(sum(bool(x) for x in outcomes)), len(outcomes))
    return [100.0 * lo, 100.0 * hi]


def summarize(method: str, suite: str, offset: int, recs: list[dict], suite_hash_value: str) -> dict:
    fams = [f for f in FAMILY_ORDER if any(r["family"] == f for r in recs)]
    return {
        "method": method,
        "suite": suite,
        "seed_offset": offset,
        "episodes": len(recs),
        "suite_hash": suite_hash_value,
        "overall": _block(recs),
        "per_scene": {f: _block([r for r in recs if r["family"] == f]) for f in fams},
    }


def summary_markdown(summary: dict) -> str:
    cols = [
        "episodes",
        "SR",
        "NE",
        "SPL",
        "CR",
        "compliance",
        "compliance_success",
        "clean_SR",
        "path_length",
        "time",
        "min_person_dist",
        "exposure",
        "exposure_ignoring",
    ]
    fmt = lambda v: "-" if v is None else (f"{v:.1f}" if isinstance(v, float) else str(v))  # noqa: E731
    lines = [
        f"# {summary['method']} on {summary['suite']} "
        f"(offset {summary['seed_offset']}, hash {summary['suite_hash']})",
        "",
        "| scene | " + " | ".join(cols) + " |",
        "|---" * (len(cols) + 1) + "|",
    ]
    for name, block in [*summary["per_scene"].items(), ("overall", summary["overall"])]:
        lines.append(f"| {name} | " + " | ".join(fmt(block.get(c)) for c in cols) + " |")
    overall = summary["overall"]
    ci = [
        f"{key} [{overall[f'{key}_ci95'][0]:.1f}, {overall[f'{key}_ci95'][1]:.1f}]"
        for key in ("SR", "CR", "compliance")
        if overall.get(f"{key}_ci95") is not None
    ]
    if ci:
        lines += ["", "95 % Wilson intervals, overall: " + ", ".join(ci) + "."]
    return "\n".join(lines) + "\n"
