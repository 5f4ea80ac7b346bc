"""RECAST demo (the README's main job): the training-free navigator on one `dynanav85`
episode per scene, with the embedded defaults (oracle judge with its default noise and a
latency of 2-6 Δ, simulator grounding, AC map + MPC).

Writes to `--out` (default outputs/demo/):

    <scene>_NN.mp4        ego view with the current AC map overlaid, the MPC's candidate
                          trajectories in grey and the chosen one in green, a top-down inset
                          and the instruction as a caption (NN: the episode's index in its
                          scene, e.g. hospital_00.mp4)
    <scene>_NN_acmap.png  the first pivot's four components (M^T, M^C, M^H, M^P), the
                          composite M_in and the BEV scoring map, in the style of the paper's
                          Fig. 4
    results.md/.json      the episodes' metrics table (the benchmark's own per-episode records)

    python scripts/demo.py [--out outputs/demo] [--episodes 1] [--seed-offset 0]
"""

from __future__ import annotations

import argparse
import json
import logging
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import torch
from tqdm import tqdm

from envs.nav_env import RecastNavEnv
from envs.protocol import (
    episode_env,
    episode_layout,
    episode_record,
    suite_episodes,
    suite_hash,
    summarize,
    summary_markdown,
)
from recast_policy.acmap.camera import project_points
from recast_policy.acmap.config import CameraConfig
from recast_policy.perception import frame_from_env
from recast_policy.runtime.method import RecastMPCMethod
from recast_policy.viz import plot_acmap_panel

log = logging.getLogger("demo")

SCENES = ("hospital", "office", "warehouse", "outdoor")


@dataclass
class Args:
    out: str = "outputs/demo"
    episodes: int = 1
    """Episodes per scene (the first of each scene in the suite order)."""
    seed_offset: int = 0


def _project(cam: CameraConfig, xy: np.ndarray) -> np.ndarray | None:
    """Body-frame ground points (N, 2) -> pixel polyline (M, 2) int32 of those in front."""
    if len(xy) == 0:
        return None
    pts = torch.as_tensor(np.concatenate([np.zeros((1, 2)), xy], 0), dtype=torch.float32)
    uv, z = project_points(torch.cat([pts, torch.zeros(len(pts), 1)], 1), cam)
    keep = (z > 0.05).numpy()
    if keep.sum() < 2:
        return None
    return uv.numpy()[keep].round().astype(np.int32)


def _frame(
    env: RecastNavEnv, obs: dict, method: RecastMPCMethod, caption: str, size: int = 448
) -> np.ndarray:
    """One video frame: the annotated ego view with a top-down inset and a caption band."""
    nav = method.nav
    cam = nav.cfg.acmap.camera
    rgb = obs["rgb"].copy()
    rec = nav.record
    if rec.current is not None:
        m = rec.current.m_in[0].numpy()
        heat = cv2.applyColorMap((255 * (1.0 - m)).astype(np.uint8), cv2.COLORMAP_JET)[..., ::-1]
        rgb = cv2.addWeighted(rgb, 0.6, heat, 0.4, 0.0)
    plan = rec.plan
    img = cv2.resize(rgb, (size, size), interpolation=cv2.INTER_LINEAR)
    scale = size / cam.width
    if plan is not None and plan.solution is not None and plan.solution.candidates is not None:
        for cand in plan.solution.candidates.numpy():
            line = _project(cam, cand)
            if line is not None:
                cv2.polylines(img, [(line * scale).astype(np.int32)], False, (150, 150, 150), 1, cv2.LINE_AA)
    if plan is not None and plan.status.name == "GO":
        line = _project(cam, plan.waypoints.numpy())
        if line is not None:
            cv2.polylines(img, [(line * scale).astype(np.int32)], False, (40, 220, 40), 3, cv2.LINE_AA)
    inset = cv2.resize(env.render(), (size // 3, size // 3), interpolation=cv2.INTER_AREA)
    img[: inset.shape[0], -inset.shape[1] :] = inset
    status = "" if plan is None else plan.status.name
    lag = rec.tick.lag if rec.tick is not None else None
    cv2.putText(
        img, f"t={env.steps / 10:.1f}s  {status}  lag={lag}", (6, size - 8), 0, 0.5, (255, 255, 255), 1
    )
    band = np.zeros((36, size, 3), np.uint8)
    cv2.putText(band, caption[:70], (6, 24), 0, 0.55, (255, 255, 255), 1, cv2.LINE_AA)
    return np.concatenate([img, band], 0)


def run_demo_episode(spec, out: Path) -> dict:
    layout = episode_layout(spec)
    env = episode_env(spec, render_mode="rgb_array")
    method = RecastMPCMethod()
    obs, info = env.reset(options={"layout": layout})
    method.reset(obs, info)
    caption = layout.instruction.text if layout.instruction is not None else "(no instruction)"
    frames, panel_done, done, env_time = [], False, False, 0.0
    name = f"{spec.family}_{spec.index:02d}"
    while not done:
        action = method.nav.act(frame_from_env(obs, info))
        t_env = time.perf_counter()
        obs, _, term, trunc, info = env.step(action)
        env_time += time.perf_counter() - t_env
        done = term or trunc
        frames.append(_frame(env, obs, method, caption))
        pv = method.nav.pivot
        if not panel_done and pv is not None and pv.maps.heading is not None:
            plot_acmap_panel(
                pv.maps,
                method.nav.cfg.acmap.bev,
                out / f"{name}_acmap.png",
                labels_image=method.nav.scheduler.pivot.frame.rgb,
                title=f"{name}: {caption}",
            )
            panel_done = True
    env.close()
    _write_mp4(out / f"{name}.mp4", frames)
    rec = {
        **episode_record(spec, layout, "mpc", info, env.steps),
        "env_steps_per_s": env.steps / max(env_time, 1e-9),
        "layout_digest": layout.digest(),
    }
    return rec


def _write_mp4(path: Path, frames: list[np.ndarray], fps: int = 10) -> None:
    h, w = frames[0].shape[:2]
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
    for f in frames:
        writer.write(np.ascontiguousarray(f[..., ::-1]))
    writer.release()


def main(args: Args) -> dict:
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    logging.getLogger("recast_policy").setLevel(logging.WARNING)
    torch.set_num_threads(1)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    specs = suite_episodes("dynanav85", args.seed_offset)
    chosen = [s for fam in SCENES for s in [x for x in specs if x.family == fam][: args.episodes]]
    t0 = time.time()
    recs = [run_demo_episode(s, out) for s in tqdm(chosen, desc="RECAST-MPC demo")]
    summary = summarize("mpc", "dynanav85", args.seed_offset, recs, suite_hash("dynanav85", args.seed_offset))
    summary["note"] = "demo subset: the first episode(s) of each scene, not the full suite"
    (out / "results.json").write_text(json.dumps({"summary": summary, "episodes": recs}, indent=2))
    (out / "results.md").write_text(summary_markdown(summary))
    log.info(summary_markdown(summary))
    log.info("wrote %s: %s (%.0f s)", out, ", ".join(sorted(p.name for p in out.iterdir())), time.time() - t0)
    return summary


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default=Args.out)
    p.add_argument("--episodes", type=int, default=Args.episodes)
    p.add_argument("--seed-offset", dest="seed_offset", type=int, default=Args.seed_offset)
    a = p.parse_args()
    if a.episodes < 1:
        p.error(f"--episodes must be >= 1, got {a.episodes}")
    main(Args(**vars(a)))
