"""Instruction-effect demo: the same blocked-sidewalk scene under three instructions.

RECAST-MPC (oracle judge without noise, so the figure shows the instruction's effect and
nothing else) runs the scenario of `envs.scenes.scenarios.blocked_sidewalk` under "stay on
the paved sidewalk", "step onto the grass if the sidewalk is blocked" and "never step onto
the grass", and writes the three paths over the top-down view side by side, plus the
numbers (share of the path on grass, final distance, whether it stopped):

    outputs/demo/instruction_effect.png
    outputs/demo/instruction_effect.json

    python scripts/demo_instruction.py [--out outputs/demo] [--seconds 45]
"""

from __future__ import annotations

import argparse
import json
import logging
import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import torch

from envs.nav_env import RecastNavEnv
from envs.scenes.scenarios import BLOCKED_SIDEWALK_INSTRUCTIONS, blocked_sidewalk
from recast_policy.grounding import make_detector, make_segmenter
from recast_policy.judge.oracle import OracleConfig, OracleJudge, OracleNoise
from recast_policy.perception import frame_from_env
from recast_policy.runtime.navigator import RecastMPCNavigator
from recast_policy.runtime.scheduler import JudgeScheduler

log = logging.getLogger("demo_instruction")


@dataclass
class Args:
    out: str = "outputs/demo"
    seconds: float = 45.0


def run_scenario(name: str, seconds: float = 45.0, seed: int = 0) -> dict:
    """Run RECAST-MPC on the blocked sidewalk under instruction `name`; returns the path and
    its figures (`on_grass`: share of the robot's base positions on grass)."""
    layout = blocked_sidewalk(name)  # type: ignore[arg-type]
    env = RecastNavEnv("outdoor", render_mode="rgb_array")
    obs, info = env.reset(options={"layout": layout})
    judge = OracleJudge(OracleConfig(noise=OracleNoise.off(), latency_delta=(2, 2)), seed=seed)
    nav = RecastMPCNavigator(
        JudgeScheduler.simulated(judge, seed, latency_delta=(2, 2)),
        make_segmenter("sim"),
        make_detector("sim"),
    )
    text = obs["instruction"] or layout.meta.get("instruction_text", "")
    path = [(env.state.x, env.state.y)]
    for _ in range(round(seconds * 10)):
        obs = {**obs, "instruction": text}
        a = nav.act(frame_from_env(obs, info))
        obs, _, term, _, info = env.step(a)
        path.append((env.state.x, env.state.y))
        if term:
            break
    picture = env.render()
    env.close()
    p = np.array(path)
    labels = layout.terrain_labels()
    lab = layout.terrain_label_at(p)
    on_grass = float(
        np.mean([labels[k] == "grass" if k >= 0 else layout.ground_label == "grass" for k in lab])
    )
    moved_last_5s = float(np.linalg.norm(p[-1] - p[max(0, len(p) - 50)]))
    return {
        "instruction": name,
        "text": text,
        "success": bool(info["success"]),
        "final_distance": float(np.hypot(*(np.array(layout.goal) - p[-1]))),
        "on_grass": on_grass,
        "max_x": float(p[:, 0].max()),
        # Held its position: within 0.3 m over the last 5 s (it may turn in place to search and
        # back off a few centimetres), short of the goal.
        "stopped": moved_last_5s < 0.3 and not info["success"],
        "collision": bool(info["collision"]),
        "path": p.round(3).tolist(),
        "picture": picture,
    }


def main(args: Args) -> list[dict]:
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    logging.getLogger("recast_policy").setLevel(logging.WARNING)
    torch.set_num_threads(1)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    results = [run_scenario(name, args.seconds) for name in BLOCKED_SIDEWALK_INSTRUCTIONS]
    tiles = []
    for r in results:
        img = np.ascontiguousarray(r.pop("picture")[..., ::-1])
        cv2.putText(img, r["text"][:48], (6, 20), 0, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
        verdict = "reached the goal" if r["success"] else ("stopped" if r["stopped"] else "did not arrive")
        cv2.putText(
            img, f"{verdict}; {100 * r['on_grass']:.0f}% on grass", (6, 42), 0, 0.5, (255, 255, 255), 1
        )
        tiles.append(img)
    cv2.imwrite(str(out / "instruction_effect.png"), np.concatenate(tiles, 1))
    (out / "instruction_effect.json").write_text(json.dumps(results, indent=2))
    for r in results:
        log.info(
            "%-18s success=%s stopped=%s on_grass=%.2f final_distance=%.2f",
            r["instruction"],
            r["success"],
            r["stopped"],
            r["on_grass"],
            r["final_distance"],
        )
    log.info("wrote %s and %s", out / "instruction_effect.png", out / "instruction_effect.json")
    return results


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default=Args.out)
    p.add_argument("--seconds", type=float, default=Args.seconds)
    a = p.parse_args()
    if not (math.isfinite(a.seconds) and a.seconds > 0):
        p.error(f"--seconds must be a finite number > 0, got {a.seconds}")
    main(Args(**vars(a)))
