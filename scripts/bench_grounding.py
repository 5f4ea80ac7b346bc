"""Per-frame latency of the grounding backends, one thread (issue: grounding).

Simulator backends, on real env frames (a few per scene family), with the vocabulary a pivot
query would use (the frame's terrain labels for the segmenter; the visible object labels plus
the safety vocabulary for the detector): segment, detect, depth, segment + detect (the
grounding half of the "oracle judge + simulator grounding <= 5 ms" budget; target <= 2 ms),
and the current-frame path (segment + re-detection with matching to the pivot objects).

Transformers backends: CLIPSeg, OWLv2 and Depth Anything per-frame latency on the same frames.
By default these are the tiny random models of `recast_policy.grounding.tiny` (the code path
is real, the figure is an overhead floor, not a real model's speed); pass --clipseg, --owlv2,
--depth-anything with a folder or hub id to time real weights, and --device cuda for a GPU.

    python scripts/bench_grounding.py [--frames-per-scene 2] [--repeats 200] \
        [--out outputs/bench_grounding.json]
"""

from __future__ import annotations

import argparse
import itertools
import json
import logging
import platform
import statistics
import tempfile
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

from recast_policy.grounding import (
    SimDepthEstimator,
    SimDetector,
    SimSegmenter,
    redetect,
    redetection_labels,
    tiny,
)
from recast_policy.judge import JudgeRequest, OracleJudge
from recast_policy.perception import Frame, frame_from_env
from recast_policy.utils import timing

logger = logging.getLogger("bench_grounding")

SCENES = ("Hospital", "Office", "Warehouse", "Outdoor")


@dataclass
class Args:
    frames_per_scene: int = 2
    """Frames per scene family (one Delta = 5 env steps apart, driving forward)."""
    repeats: int = 200
    """Timed calls per frame for the simulator backends."""
    model_repeats: int = 10
    """Timed calls per frame for the transformers backends."""
    clipseg: str | None = None
    """CLIPSeg folder or hub id (default: a tiny random model)."""
    owlv2: str | None = None
    """OWLv2 folder or hub id (default: a tiny random model)."""
    depth_anything: str | None = None
    """Depth Anything V2 metric folder or hub id (default: a tiny random model)."""
    device: str = "cpu"
    """Device of the transformers backends."""
    skip_models: bool = False
    """Time the simulator backends only."""
    out: str = "outputs/bench_grounding.json"
    """Where the JSON figures go."""
    seed: int = 0
    """Episode seed of every scene."""


@dataclass
class Sample:
    """One benchmark frame with its query vocabulary and the following frame (current path)."""

    scene: str
    pivot: Frame
    current: Frame
    surfaces: list[str]
    objects: list[str]


def collect_frames(args: Args) -> list[Sample]:
    import gymnasium

    import envs  # noqa: F401  (registers the env ids)

    out = []
    for scene in SCENES:
        env = gymnasium.make(f"recast_nav/{scene}-v0")
        obs, info = env.reset(seed=args.seed)
        frames = [(frame_from_env(obs, info), info)]
        for _ in range(args.frames_per_scene):
            for _ in range(5):
                obs, _, _, _, info = env.step(np.array([0.6, 0.0], np.float32))
            frames.append((frame_from_env(obs, info), info))
        env.close()
        for (pv, info), (cur, _) in itertools.pairwise(frames):
            objects = redetection_labels(sorted({o["label"] for o in info["visible_objects"]}))
            out.append(Sample(scene.lower(), pv, cur, list(info["terrain_labels"]), objects))
    return out


def median_ms(fn: Callable[[], object], repeats: int, warmup: int = 3) -> float:
    return timing.median_ms(fn, repeats, warmup)


def summarise(per_frame: list[float]) -> dict[str, float]:
    return {"median_ms": statistics.median(per_frame), "max_ms": max(per_frame)}


def bench_sim(samples: list[Sample], repeats: int) -> dict[str, dict[str, float]]:
    seg, det, dep = SimSegmenter(), SimDetector(), SimDepthEstimator()
    judge = OracleJudge(seed=0)  # default noise: the evaluation's setting
    stages: dict[str, list[float]] = {}
    for s in samples:
        pivot_dets = det.detect(s.pivot, s.objects)
        scores = np.full(len(pivot_dets), 0.5)
        fns: dict[str, Callable[[], object]] = {
            "sim segment (surfaces)": lambda s=s: seg.segment(s.pivot, s.surfaces),
            "sim detect (objects + person)": lambda s=s: det.detect(s.pivot, s.objects),
            "sim depth": lambda s=s: dep.depth(s.pivot),
            "sim segment + detect (target <= 2 ms)": lambda s=s: (
                seg.segment(s.pivot, s.surfaces),
                det.detect(s.pivot, s.objects),
            ),
            "oracle judge (three queries)": lambda s=s, d=pivot_dets: judge.judge(JudgeRequest(s.pivot, d)),
            "pivot frame: detect + oracle judge + segment (target <= 5 ms)": lambda s=s: (
                judge.judge(JudgeRequest(s.pivot, det.detect(s.pivot, s.objects))),
                seg.segment(s.pivot, s.surfaces),
            ),
            "current frame: segment + re-detect + match": lambda s=s, d=pivot_dets, sc=scores: (
                seg.segment(s.current, s.surfaces),
                redetect(det, s.current, d, s.pivot.pose, sc),
            ),
        }
        for name, fn in fns.items():
            stages.setdefault(name, []).append(median_ms(fn, repeats))
    return {name: summarise(v) for name, v in stages.items()}


def bench_models(samples: list[Sample], args: Args, workdir: Path) -> dict[str, dict[str, float | str]]:
    from recast_policy.grounding.clipseg import ClipSegSegmenter
    from recast_policy.grounding.depth_anything import DepthAnythingEstimator
    from recast_policy.grounding.owlv2 import Owlv2Detector

    paths = {
        "clipseg": args.clipseg or tiny.build_clipseg(workdir),
        "owlv2": args.owlv2 or tiny.build_owlv2(workdir),
        "depth_anything": args.depth_anything or tiny.build_depth_anything(workdir),
    }
    out: dict[str, dict[str, float | str]] = {}
    t0 = time.perf_counter()
    cs = ClipSegSegmenter(paths["clipseg"], device=args.device)
    ow = Owlv2Detector(paths["owlv2"], device=args.device)
    da = DepthAnythingEstimator(paths["depth_anything"], device=args.device)
    logger.info("loaded the transformers backends in %.1f s", time.perf_counter() - t0)

    def sync() -> None:
        if torch.device(args.device).type == "cuda":
            torch.cuda.synchronize()

    stages = {
        "clipseg segment (surfaces)": ("clipseg", lambda s: (cs.segment(s.pivot, s.surfaces), sync())),
        "owlv2 detect (objects + person)": ("owlv2", lambda s: (ow.detect(s.pivot, s.objects), sync())),
        "depth_anything depth": ("depth_anything", lambda s: (da.depth(s.pivot), sync())),
    }
    for name, (key, fn) in stages.items():
        per = [median_ms(lambda s=s, fn=fn: fn(s), args.model_repeats, warmup=1) for s in samples]
        given = getattr(args, key) is not None
        out[name] = {**summarise(per), "model": str(paths[key]) if given else "tiny random"}
    return out


def main(args: Args) -> dict:
    torch.set_num_threads(1)
    try:
        from tqdm import tqdm  # optional progress over the two phases
    except ImportError:  # pragma: no cover
        tqdm = None
    phases = ["frames", "sim"] + ([] if args.skip_models else ["models"])
    bar = tqdm(total=len(phases), desc="bench_grounding") if tqdm else None
    samples = collect_frames(args)
    if bar:
        bar.update()
    results: dict = {
        "config": asdict(args),
        "machine": {"python": platform.python_version(), "torch": torch.__version__, "threads": 1},
        "frames": len(samples),
        "labels_per_frame": {
            "surfaces": statistics.mean(len(s.surfaces) for s in samples),
            "objects": statistics.mean(len(s.objects) for s in samples),
        },
    }
    results["sim"] = bench_sim(samples, args.repeats)
    if bar:
        bar.update()
    if not args.skip_models:
        with tempfile.TemporaryDirectory() as tmp:
            results["models"] = bench_models(samples, args, Path(tmp))
        if bar:
            bar.update()
    if bar:
        bar.close()
    print(
        f"Grounding latency per frame, 1 thread, {len(samples)} env frames "
        f"(median over frames of each frame's median; max over frames)"
    )
    for group in ("sim", "models"):
        for name, r in results.get(group, {}).items():
            extra = f"  [{r['model']}]" if "model" in r else ""
            print(f"  {name:<48s} {r['median_ms']:8.3f} ms   max {r['max_ms']:8.3f} ms{extra}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=2))
    logger.info("wrote %s", out)
    return results


def parse_args(argv: list[str] | None = None) -> Args:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    d = Args()
    p.add_argument("--frames-per-scene", type=int, default=d.frames_per_scene)
    p.add_argument("--repeats", type=int, default=d.repeats)
    p.add_argument("--model-repeats", type=int, default=d.model_repeats)
    p.add_argument("--clipseg", default=None, help="CLIPSeg folder or hub id (default: tiny random)")
    p.add_argument("--owlv2", default=None, help="OWLv2 folder or hub id (default: tiny random)")
    p.add_argument("--depth-anything", default=None, help="Depth Anything metric folder or hub id")
    p.add_argument("--device", default=d.device)
    p.add_argument("--skip-models", action="store_true")
    p.add_argument("--out", default=d.out)
    p.add_argument("--seed", type=int, default=d.seed)
    a = p.parse_args(argv)
    if a.frames_per_scene < 1 or a.repeats < 1 or a.model_repeats < 1:
        p.error("--frames-per-scene, --repeats and --model-repeats must be >= 1")
    return Args(**vars(a))


if __name__ == "__main__":
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    main(parse_args())
