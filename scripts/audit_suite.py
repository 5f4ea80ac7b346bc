"""Audit: instruction objects that a suite's generator placed outside the scene's outer walls.

    python scripts/audit_suite.py --suite=dynanav85 --seed-offsets=0-9 [--out=FILE.json]

The benchmark is a measuring instrument, so its episodes are checked, not only the methods on
them. An object an instruction names (a pass-between member, a keep-away object) that stands
outside the room cannot be seen from inside it, and a pass-between pair with one member
outside makes the instruction's gap run through the wall: the robot complies only by passing
between the inside member and the wall, which nothing in view tells it. Scenes without outer
walls (outdoor) are skipped.

Found on dynanav85 offsets 0-9 (session 31): 3 of the 100 pass-between episodes have a member
outside the outer wall (warehouse 14 of offset 0, warehouse 22 of offsets 3 and 9). The suite
is frozen (`envs.protocol.FROZEN`), so they stay in it; their compliance is read with this in
mind.

Prints one line per flagged episode and the counts; `--out` writes them as JSON.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from envs.layout import SceneLayout
from envs.protocol import SUITES, episode_layout, suite_episodes

log = logging.getLogger("audit_suite")


def interior(layout: SceneLayout) -> tuple[float, float, float, float] | None:
    """(xmin, xmax, ymin, ymax) between the inner faces of the outermost walls, or None for a
    scene without walls on all four sides. Walls are boxes labelled "wall", axis-aligned
    (yaw 0: along x; yaw pi/2: along y), with their thickness as size[1]."""
    walls = [b for b in layout.bodies if b.label == "wall" and b.shape == "box"]
    along_x = [b for b in walls if abs(b.yaw) < 0.1]
    along_y = [b for b in walls if abs(abs(b.yaw) - 1.5707963) < 0.1]
    if len(along_x) < 2 or len(along_y) < 2:
        return None
    lo_y, hi_y = min(along_x, key=lambda b: b.y), max(along_x, key=lambda b: b.y)
    lo_x, hi_x = min(along_y, key=lambda b: b.x), max(along_y, key=lambda b: b.x)
    return (
        lo_x.x + lo_x.size[1] / 2,
        hi_x.x - hi_x.size[1] / 2,
        lo_y.y + lo_y.size[1] / 2,
        hi_y.y - hi_y.size[1] / 2,
    )


def named_outside(layout: SceneLayout) -> list[dict]:
    """The instruction's named objects whose centre lies outside `interior` (none without an
    instruction, named objects or outer walls)."""
    ins = layout.instruction
    box = interior(layout)
    if ins is None or not ins.objects or box is None:
        return []
    xmin, xmax, ymin, ymax = box
    out = []
    for b in layout.bodies:
        if b.name in ins.objects and not (xmin < b.x < xmax and ymin < b.y < ymax):
            out.append({"object": b.name, "xy": [round(b.x, 3), round(b.y, 3)], "interior": box})
    return out


def _offsets(text: str) -> list[int]:
    """ "0-2,5" -> [0, 1, 2, 5]."""
    out: list[int] = []
    try:
        for part in text.split(","):
            a, _, b = part.partition("-")
            out.extend(range(int(a), int(b or a) + 1))
    except ValueError:
        out = []
    if not out:
        raise argparse.ArgumentTypeError(f"offsets must be non-negative integers or ranges a-b, got {text!r}")
    return out


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--suite", default="dynanav85", choices=sorted(SUITES))
    ap.add_argument("--seed-offsets", type=_offsets, default=[0], help="e.g. 0-9 or 0,2,5")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    flagged, counts = [], {}
    specs = [(o, s) for o in args.seed_offsets for s in suite_episodes(args.suite, o)]
    for offset, spec in tqdm(specs, desc="layouts", unit="ep"):
        layout = episode_layout(spec)
        kind = layout.instruction.kind if layout.instruction is not None else "none"
        counts.setdefault(kind, [0, 0])[0] += 1
        bad = named_outside(layout)
        if bad:
            counts[kind][1] += 1
            row = {"offset": offset, "family": spec.family, "index": spec.index, "instruction": kind}
            flagged.append({**row, "outside": bad})
            log.info("offset %d %s %d (%s): %s outside the walls", offset, spec.family, spec.index, kind,
                     ", ".join(o["object"] for o in bad))  # fmt: skip
    for kind, (n, k) in sorted(counts.items()):
        log.info("%s: %d of %d episodes with a named object outside the walls", kind, k, n)
    result = {"suite": args.suite, "offsets": args.seed_offsets, "counts": counts, "flagged": flagged}
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(result, indent=1))
        log.info("wrote %s", args.out)
    return result


if __name__ == "__main__":
    main()
