"""Diagnostic: how well the person tracker estimates the people the camera shows.

    python scripts/diag_tracker.py --suite=dynanav85 [--seed-offset=0] [--every=2] [--workers=2] \\
        [--set KEY=VALUE ...] --out=DIR

Runs RECAST-MPC (the defaults, or the `--set` overrides) on every `--every`-th episode and
records, at every control tick, the person ground points the runtime's detector gives on that
frame (world frame, as `RecastMPCNavigator._track` computes them), the camera's view, and the
simulator's truth about every pedestrian. Then, offline, it feeds the *same* detections to
tracker variants and scores each at every decision (every 5th tick) against the truth:

* recall: the share of the people within `NEAR` m of the robot and in the camera's 90 degrees
  (no occlusion test) that some track lies within `MATCH` m of;
* the matched tracks' position and velocity errors (m, m/s);
* the constant-velocity prediction error 1 s and 2 s ahead (m), against where the person
  really walked: what the MPC's people term reads;
* false tracks: tracks farther than `MATCH` from every started person.

Simulator truth enters only the scoring: the tracks are built from the detector's output
alone. Writes DIR/diag_tracker.json and prints a table.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parent))
import eval as ev

from envs.nav_env import DT
from envs.protocol import episode_env, episode_layout, suite_episodes
from recast_policy.grounding.geometry import box_surface_points, camera_for_frame
from recast_policy.perception import frame_from_env
from recast_policy.planning.route import body_to_world
from recast_policy.runtime.method import RecastMPCMethod
from recast_policy.runtime.people import PersonTracker, TrackerConfig, _Track, person_centres

NEAR = 5.0
"""Metres: the people scored are within this of the robot (the ones the MPC acts on)."""
MATCH = 0.8
"""Metres: a track within this of a person stands for them."""
HALF_FOV = math.radians(45.0)
STEPS_PER_DECISION = 5


def record(args: tuple[Any, tuple[str, ...]]) -> dict:
    """One episode's per-tick detections (world), views, robot poses and the truth."""
    spec, overrides = args
    torch.set_num_threads(1)
    lay = episode_layout(spec)
    env = episode_env(spec)
    method = RecastMPCMethod(config=ev.navigator_config(overrides))
    obs, info = env.reset(options={"layout": lay})
    method.reset(obs, info)
    nav = method.nav
    ticks: list[dict] = []
    done = False
    while not done:
        frame = frame_from_env(obs, info)
        dets = nav.detector.detect(frame, ["person"])
        pts = [d.ground_xy for d in dets if d.ground_xy is not None]
        cfg = nav.cfg
        ground = np.array(pts, float).reshape(-1, 2)
        centres = person_centres(ground, cfg.acmap.camera.mount_x, cfg.person_depth)
        world = body_to_world(np.asarray(frame.pose, float), centres)
        surface = np.zeros((0, 2))
        if dets and frame.depth is not None:
            h, w = np.asarray(frame.depth).shape
            cam = camera_for_frame(None, frame.sim, h, w)
            xy, ok = box_surface_points(np.array([d.box for d in dets], float), frame.depth, cam)
            surface = body_to_world(np.asarray(frame.pose, float), xy[ok])
        cam, half = nav._camera_view(frame)
        crowd = env.crowd
        ticks.append(
            {
                "t": frame.step * cfg.env_dt,
                "pose": np.asarray(frame.pose, float),
                "det": np.asarray(world, float).reshape(-1, 2),
                "det_surface": np.asarray(surface, float).reshape(-1, 2),
                "view": (np.asarray(cam, float), float(half)),
                "pos": crowd.pos.copy() if crowd is not None else np.zeros((0, 2)),
                "vel": crowd.vel.copy() if crowd is not None else np.zeros((0, 2)),
                "started": crowd.started.copy() if crowd is not None else np.zeros(0, bool),
            }
        )
        action = method.act(obs, info)
        obs, _, term, trunc, info = env.step(action)
        done = term or trunc
    env.close()
    return {"family": spec.family, "index": spec.index, "ticks": ticks}


class WindowTracker(PersonTracker):
    """The runtime's tracker with each track's velocity a least-squares slope over its
    detections of the last `window` seconds (at least two), instead of the smoothed one."""

    def __init__(self, cfg: TrackerConfig | None = None, window: float = 0.8) -> None:
        self.window = window
        super().__init__(cfg)

    def reset(self) -> None:
        super().reset()
        self._hist: dict[int, list[tuple[float, np.ndarray]]] = {}

    def update(self, points_world: np.ndarray, t: float, view: Any = None) -> None:
        before = {id(tr) for tr in self.tracks}  # alive until the update ends: ids stay unique
        super().update(points_world, t, view)
        hist: dict[int, list[tuple[float, np.ndarray]]] = {}
        for tr in self.tracks:
            key = id(tr)
            h = list(self._hist.get(key, [])) if key in before else []
            if tr.unseen == 0.0:  # matched, or new: a detection at t
                h.append((float(t), tr.pos.copy()))
            h = [(ti, q) for ti, q in h if ti >= float(t) - self.window - 1e-9]
            if len(h) >= 2:
                ts = np.array([ti for ti, _ in h])
                ps = np.stack([q for _, q in h])
                tc = ts - ts.mean()
                den = float((tc**2).sum())
                if den > 1e-9:
                    v = (tc[:, None] * (ps - ps.mean(0))).sum(0) / den
                    speed = float(np.linalg.norm(v))
                    if speed > self.cfg.max_speed:
                        v *= self.cfg.max_speed / speed
                    tr.vel = v
            hist[key] = h
        self._hist = hist


class KalmanTracker(PersonTracker):
    """Nearest-neighbour association as the runtime's tracker, each track a constant-velocity
    Kalman filter (white acceleration of `accel` m/s^2 rms, detections `noise` m rms) instead
    of the smoothed displacement."""

    def __init__(self, cfg: TrackerConfig | None = None, noise: float = 0.15, accel: float = 1.0) -> None:
        self.noise, self.accel = noise, accel
        super().__init__(cfg)

    def reset(self) -> None:
        super().reset()
        self._cov: dict[int, np.ndarray] = {}

    def update(self, points_world: np.ndarray, t: float, view: Any = None) -> None:
        pts = np.asarray(points_world, float).reshape(-1, 2)
        pts = pts[np.isfinite(pts).all(1)]
        dt = 0.0 if self._time is None else max(float(t) - self._time, 0.0)
        self._time = float(t)
        cfg = self.cfg
        f = np.eye(4)
        f[0, 2] = f[1, 3] = dt
        q1 = self.accel**2 * np.array([[dt**4 / 4, dt**3 / 2], [dt**3 / 2, dt**2]])
        q = np.zeros((4, 4))
        q[np.ix_([0, 2], [0, 2])] = q1
        q[np.ix_([1, 3], [1, 3])] = q1
        r = self.noise**2 * np.eye(2)
        h = np.eye(2, 4)
        states, covs = [], []
        for tr in self.tracks:
            x = f @ np.concatenate([tr.pos, tr.vel])
            states.append(x)
            covs.append(f @ self._cov[id(tr)] @ f.T + q)
        used = np.zeros(len(pts), bool)
        pairs: list[tuple[int, int]] = []
        if states and len(pts):
            pred = np.array([x[:2] for x in states])
            d = np.linalg.norm(pred[:, None] - pts[None], axis=-1)
            for flat in np.argsort(d, axis=None):
                i, j = divmod(int(flat), len(pts))
                if d[i, j] > cfg.gate:
                    break
                if used[j] or any(pi == i for pi, _ in pairs):
                    continue
                pairs.append((i, j))
                used[j] = True
        matched = dict(pairs)
        kept, cov = [], {}
        for i, tr in enumerate(self.tracks):
            x, pcov = states[i], covs[i]
            if i in matched:
                innov = pts[matched[i]] - h @ x
                s_mat = h @ pcov @ h.T + r
                gain = pcov @ h.T @ np.linalg.inv(s_mat)
                x = x + gain @ innov
                pcov = (np.eye(4) - gain @ h) @ pcov
                tr.unseen, tr.age = 0.0, tr.age + 1
            else:
                tr.unseen += dt
            speed = float(np.linalg.norm(x[2:]))
            if speed > cfg.max_speed:
                x[2:] *= cfg.max_speed / speed
            tr.pos, tr.vel = x[:2].copy(), x[2:].copy()
            if tr.unseen <= cfg.max_unseen + 1e-9:
                kept.append(tr)
                cov[id(tr)] = pcov
        for j in np.flatnonzero(~used):
            tr = _Track(pts[j].copy(), np.zeros(2))
            kept.append(tr)
            cov[id(tr)] = np.diag([self.noise**2, self.noise**2, 1.0, 1.0])  # walking speed unknown
        self.tracks, self._cov = kept, cov


def shifted(ep: dict, depth: float) -> dict:
    """`ep` with every detection pushed `depth` m on along the ray from the camera (the
    runtime's `person_depth`, applied offline)."""
    ticks = []
    for tk in ep["ticks"]:
        cam = tk["view"][0][:2]
        d = tk["det"] - cam
        n = np.linalg.norm(d, axis=1, keepdims=True)
        det = np.where(n > 1e-6, tk["det"] + depth * d / np.maximum(n, 1e-6), tk["det"])
        ticks.append({**tk, "det": det})
    return {**ep, "ticks": ticks}


def velocity_change(ep: dict, seconds: float = 1.0) -> list[float]:
    """How much the scored people's own velocity changes (m/s) over `seconds`, from the
    simulator's truth every decision: the floor under any estimate of their present velocity
    used as a constant-velocity prediction."""
    ticks, k = ep["ticks"], round(seconds / DT)
    out = []
    for j in range(0, len(ticks) - k, STEPS_PER_DECISION):
        a, b = ticks[j], ticks[j + k]
        rel = a["pos"] - a["pose"][:2]
        dist = np.linalg.norm(rel, axis=1)
        bearing = np.abs(np.angle(np.exp(1j * (np.arctan2(rel[:, 1], rel[:, 0]) - a["pose"][2]))))
        n = min(len(a["vel"]), len(b["vel"]))
        ok = (a["started"] & (dist < NEAR) & (bearing <= HALF_FOV))[:n] & b["started"][:n]
        out += np.linalg.norm(b["vel"][:n][ok] - a["vel"][:n][ok], axis=1).tolist()
    return out


def surface(ep: dict) -> dict:
    """`ep` with the detections replaced by `box_surface_points`' (the torso band's nearest
    surface instead of the box's bottom row; recorded beside them)."""
    return {**ep, "ticks": [{**tk, "det": tk["det_surface"]} for tk in ep["ticks"]]}


def raw_errors(ep: dict) -> dict:
    """The detections themselves, no tracker: for each scored person the nearest detection of
    that tick within `MATCH` m, its distance and its offset along the camera's ray."""
    out = {"n": 0, "hit": 0, "pos": [], "ray": []}
    for tk in ep["ticks"]:
        started, pos, det = tk["started"], tk["pos"], tk["det"]
        rel = pos - tk["pose"][:2]
        dist = np.linalg.norm(rel, axis=1)
        bearing = np.abs(np.angle(np.exp(1j * (np.arctan2(rel[:, 1], rel[:, 0]) - tk["pose"][2]))))
        for i in np.flatnonzero(started & (dist < NEAR) & (bearing <= HALF_FOV)):
            out["n"] += 1
            if not len(det):
                continue
            d = np.linalg.norm(det - pos[i], axis=1)
            j = int(d.argmin())
            if d[j] > MATCH:
                continue
            out["hit"] += 1
            out["pos"].append(float(d[j]))
            out["ray"].append(float((det[j] - pos[i]) @ (rel[i] / max(float(dist[i]), 1e-6))))
    return out


def score(ep: dict, make: Callable[[], PersonTracker], every: int) -> dict:
    """The tracker's errors on one recorded episode, fed a detection every `every` ticks."""
    ticks = ep["ticks"]
    tr = make()
    out = {"n": 0, "hit": 0, "pos": [], "ray": [], "vel": [], "p1": [], "p2": [], "false": 0, "tracks": 0}
    k1, k2 = round(1.0 / DT), round(2.0 / DT)
    for k, tk in enumerate(ticks):
        if k % every == 0:
            tr.update(tk["det"], tk["t"], view=tk["view"])
        if k % STEPS_PER_DECISION != 0:
            continue
        pose = tk["pose"]
        est = tr.state_body(np.array([0.0, 0.0, 0.0]), tk["t"])  # world frame at this time
        started, pos, vel = tk["started"], tk["pos"], tk["vel"]
        rel = pos - pose[:2]
        dist = np.linalg.norm(rel, axis=1)
        bearing = np.abs(np.angle(np.exp(1j * (np.arctan2(rel[:, 1], rel[:, 0]) - pose[2]))))
        scored = started & (dist < NEAR) & (bearing <= HALF_FOV)
        out["tracks"] += len(est)
        if len(est):
            live = pos[started]
            if len(live):
                d_any = np.linalg.norm(est[:, None, :2] - live[None], axis=-1).min(1)
                out["false"] += int((d_any > MATCH).sum())
            else:
                out["false"] += len(est)
        for i in np.flatnonzero(scored):
            out["n"] += 1
            if not len(est):
                continue
            d = np.linalg.norm(est[:, :2] - pos[i], axis=1)
            j = int(d.argmin())
            if d[j] > MATCH:
                continue
            out["hit"] += 1
            out["pos"].append(float(d[j]))
            ray = rel[i] / max(float(dist[i]), 1e-6)
            out["ray"].append(float((est[j, :2] - pos[i]) @ ray))
            out["vel"].append(float(np.linalg.norm(est[j, 2:] - vel[i])))
            for key, kk in (("p1", k1), ("p2", k2)):
                if k + kk < len(ticks) and i < len(ticks[k + kk]["pos"]):
                    fut = ticks[k + kk]["pos"][i]
                    out[key].append(float(np.linalg.norm(est[j, :2] + est[j, 2:] * kk * DT - fut)))
    return out


VARIANTS: dict[str, tuple[Callable[[], PersonTracker], int]] = {
    "default (every decision, smoothed)": (lambda: PersonTracker(TrackerConfig()), STEPS_PER_DECISION),
    "every tick, smoothed": (lambda: PersonTracker(TrackerConfig()), 1),
    "every tick, unsmoothed": (lambda: PersonTracker(TrackerConfig(smoothing=1.0)), 1),
    "every decision, window 1.0 s": (lambda: WindowTracker(TrackerConfig(), 1.0), STEPS_PER_DECISION),
    "every tick, window 0.5 s": (lambda: WindowTracker(TrackerConfig(), 0.5), 1),
    "every tick, window 0.8 s": (lambda: WindowTracker(TrackerConfig(), 0.8), 1),
    "every tick, window 1.2 s": (lambda: WindowTracker(TrackerConfig(), 1.2), 1),
    "every decision, Kalman": (lambda: KalmanTracker(TrackerConfig()), STEPS_PER_DECISION),
    "every tick, Kalman": (lambda: KalmanTracker(TrackerConfig()), 1),
    "every tick, Kalman, noise 0.25 m": (lambda: KalmanTracker(TrackerConfig(), noise=0.25), 1),
    "every tick, Kalman, accel 2": (lambda: KalmanTracker(TrackerConfig(), accel=2.0), 1),
}
SHIFTED = ("default (every decision, smoothed)", "every tick, smoothed", "every tick, Kalman")
"""Variants also scored with the detections pushed `SHIFT` m along the camera's ray."""
SHIFT = 0.2


def summarise(parts: Sequence[dict]) -> dict:
    n = sum(p["n"] for p in parts)
    hit = sum(p["hit"] for p in parts)

    def mean(key: str) -> float:
        vals = [v for p in parts for v in p[key]]
        return float(np.mean(vals)) if vals else float("nan")

    return {
        "scored": n,
        "recall": hit / n if n else float("nan"),
        "pos_err_m": mean("pos"),
        "pos_along_ray_m": mean("ray"),
        "vel_err_mps": mean("vel"),
        "pred_1s_m": mean("p1"),
        "pred_2s_m": mean("p2"),
        "tracks": sum(p["tracks"] for p in parts),
        "false": sum(p["false"] for p in parts),
    }


def main(argv: Sequence[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--suite", default="dynanav85")
    p.add_argument("--seed-offset", type=int, default=0)
    p.add_argument("--every", type=int, default=2, help="record every k-th episode")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--out", required=True)
    a = p.parse_args(argv)
    if a.every < 1 or a.workers < 1:
        raise SystemExit("--every and --workers must be >= 1")
    specs = list(suite_episodes(a.suite, a.seed_offset))[:: a.every]
    jobs = [(s, tuple(a.overrides)) for s in specs]
    with ProcessPoolExecutor(a.workers) as pool:
        eps = list(tqdm(pool.map(record, jobs), total=len(jobs), desc="recording"))
    rows = {}
    for name, (make, every) in VARIANTS.items():
        rows[name] = summarise([score(ep, make, every) for ep in eps])
    moved = [shifted(ep, SHIFT) for ep in eps]
    for name in SHIFTED:
        make, every = VARIANTS[name]
        rows[f"{name}, +{SHIFT:g} m along the ray"] = summarise([score(ep, make, every) for ep in moved])
    surf = [shifted(surface(ep), SHIFT) for ep in eps]
    for name in SHIFTED:
        make, every = VARIANTS[name]
        rows[f"{name}, torso surface +{SHIFT:g} m"] = summarise([score(ep, make, every) for ep in surf])
    raw = {}
    for label, group in (
        ("bottom row", eps),
        (f"bottom row +{SHIFT:g} m", moved),
        ("torso surface", [surface(ep) for ep in eps]),
        (f"torso surface +{SHIFT:g} m", surf),
    ):
        parts = [raw_errors(ep) for ep in group]
        n = sum(p["n"] for p in parts)
        pos = [v for p in parts for v in p["pos"]]
        ray = [v for p in parts for v in p["ray"]]
        raw[label] = {
            "scored": n,
            "detected": sum(p["hit"] for p in parts) / n if n else float("nan"),
            "pos_err_m": float(np.mean(pos)) if pos else float("nan"),
            "pos_err_median_m": float(np.median(pos)) if pos else float("nan"),
            "along_ray_m": float(np.mean(ray)) if ray else float("nan"),
            "along_ray_sd_m": float(np.std(ray)) if ray else float("nan"),
        }
    change = [v for ep in eps for v in velocity_change(ep)]
    raw["people's own velocity change over 1 s"] = {
        "samples": len(change),
        "mean_mps": float(np.mean(change)) if change else float("nan"),
        "median_mps": float(np.median(change)) if change else float("nan"),
        "p90_mps": float(np.percentile(change, 90)) if change else float("nan"),
    }
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    meta = {
        "suite": a.suite,
        "offset": a.seed_offset,
        "every": a.every,
        "episodes": len(eps),
        "overrides": a.overrides,
    }
    (out / "diag_tracker.json").write_text(json.dumps({"meta": meta, "variants": rows, "raw": raw}, indent=2))
    print(f"{len(eps)} episodes; people within {NEAR} m in the camera's 90 degrees, scored every decision")
    print("| variant | recall | position | along the ray | velocity | CV at 1 s | CV at 2 s | false tracks |")
    print("|---|---|---|---|---|---|---|---|")
    for name, r in rows.items():
        print(
            f"| {name} | {100 * r['recall']:.1f} % | {r['pos_err_m']:.3f} m | "
            f"{r['pos_along_ray_m']:+.3f} m | {r['vel_err_mps']:.3f} m/s | "
            f"{r['pred_1s_m']:.3f} m | {r['pred_2s_m']:.3f} m | {r['false']} of {r['tracks']} |"
        )

    print("\n| detections (no tracker) | detected | position (mean) | median | along the ray | its s.d. |")
    print("|---|---|---|---|---|---|")
    for name, r in raw.items():
        if "samples" in r:
            continue
        print(
            f"| {name} | {100 * r['detected']:.1f} % | {r['pos_err_m']:.3f} m | "
            f"{r['pos_err_median_m']:.3f} m | "
            f"{r['along_ray_m']:+.3f} m | {r['along_ray_sd_m']:.3f} m |"
        )
    ch = raw["people's own velocity change over 1 s"]
    print(
        f"\nthe scored people's own velocity changes over 1 s: mean {ch['mean_mps']:.3f} m/s, "
        f"median {ch['median_mps']:.3f}, 90th percentile {ch['p90_mps']:.3f} ({ch['samples']} samples)"
    )


if __name__ == "__main__":
    main()
