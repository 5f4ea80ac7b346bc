"""RECAST demo: build an AC map from a synthetic scene and pick a trajectory on it.

It fabricates the grounding outputs of one frame (a
sidewalk with grass on both sides, two stones with a passable gap, a cone, a bench and a
person), builds the pivot AC map (all four components, Eq. 1-2), then a current frame half a
second later (M^T and M^C only, with the pivot's labels, robot moved by odometry), scores a fan
of K = 10 candidate trajectories on both maps (Eq. 5-8) and writes:

    outputs/demo_acmap/acmap_pivot.png     the four components, the composite and M_score
    outputs/demo_acmap/acmap_current.png   the current-frame rebuild with the candidates
    outputs/demo_acmap/selection.json      per-candidate r_cur, r_pv, r_align, score, decision

    python scripts/demo_acmap.py [--out outputs/demo_acmap]
"""

from __future__ import annotations

import argparse
import json
import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from recast_policy.acmap import ACMapConfig, ObjectSet, build_frame_maps
from recast_policy.acmap.synthetic import synthetic_scene
from recast_policy.geometry import se2_apply, se2_inverse
from recast_policy.selection import select_mode
from recast_policy.viz import plot_acmap_panel

log = logging.getLogger("demo")

PALETTE = np.array([[170, 170, 170], [60, 160, 60], [150, 120, 80], [90, 90, 140]], dtype=np.uint8)


@dataclass
class Args:
    out: str = "outputs/demo_acmap"


def fan(k: int, h: int, spread: float = 0.7, length: float = 5.0) -> torch.Tensor:
    ang = torch.linspace(-spread, spread, k)
    r = torch.linspace(length / h, length, h)
    return torch.stack([r[None] * torch.cos(ang[:, None]), r[None] * torch.sin(ang[:, None])], -1)[None]


def main(args: Args) -> None:
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    out = Path(args.out)
    cfg = ACMapConfig.preset("sim")
    sc = synthetic_scene(cfg)
    labels_img = PALETTE[sc.probs[0].argmax(0).numpy()]

    pivot = build_frame_maps(
        sc.probs, sc.label_scores, sc.objects, cfg, zone_scores=sc.zone_scores, gaps=sc.gaps
    )
    p1 = plot_acmap_panel(
        pivot,
        cfg.bev,
        out / "acmap_pivot.png",
        labels_image=labels_img,
        title="Pivot frame: all four judgments",
    )

    # Half a second later the robot has moved 0.4 m and turned slightly; the current frame
    # re-detects the objects (their ground points move in the body frame) and keeps the
    # pivot's labels and scores. The same synthetic surfaces stand in for the new segmentation.
    pose_pv_cur = torch.tensor([[0.4, 0.0, 0.05]])
    moved = se2_apply(se2_inverse(pose_pv_cur), sc.objects.ground_xy)
    o = sc.objects
    cur_objects = ObjectSet(o.boxes, moved, o.scores, o.obstacle, o.radius, o.mask)
    current = build_frame_maps(sc.probs, sc.label_scores, cur_objects, cfg)
    goal_cur = se2_apply(se2_inverse(pose_pv_cur), sc.goal[:, None])[:, 0]

    cand = fan(cfg.num_modes, cfg.horizon)
    res = select_mode(
        cand,
        goal_cur,
        current.score,
        current.coverage,
        pivot.score,
        pivot.coverage,
        pose_pv_cur,
        cfg.bev,
        cfg.selection,
    )
    chosen = int(res.index[0])
    reason = res.reasons()[0].name
    p2 = plot_acmap_panel(
        current,
        cfg.bev,
        out / "acmap_current.png",
        labels_image=labels_img,
        candidates=cand[0],
        chosen=chosen if chosen >= 0 else None,
        title=f"Current frame (M^T, M^C only): decision {reason}, k* = {chosen}",
    )
    table = {
        "decision": reason,
        "chosen": chosen,
        "candidates": [
            {
                "k": k,
                "r_cur": float(res.r_cur[0, k]),
                "r_pv": float(res.r_pv[0, k]),
                "r_align": float(res.r_align[0, k]),
                "vetoed": bool(res.vetoed[0, k]),
                "score": float(res.scores[0, k]),
            }
            for k in range(cand.shape[1])
        ],
    }
    (out / "selection.json").write_text(json.dumps(table, indent=2))
    log.info("candidate  r_cur  r_pv  r_align  score  vetoed")
    for row in table["candidates"]:
        r = row
        log.info(
            f"  {r['k']:>2d}      {r['r_cur']:.2f}  {r['r_pv']:.2f}  {r['r_align']:.2f}     "
            f"{r['score']:.3f}  {r['vetoed']}"
        )
    log.info(f"decision: {reason}, chosen candidate {chosen}")
    log.info(f"wrote {p1}, {p2} and {out / 'selection.json'}")


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", default=Args.out)
    main(Args(**vars(p.parse_args())))
