"""Outdoor: a sidewalk through grass and gravel, curb stones, a construction zone fenced off
with cones, benches, trees and bins."""

from __future__ import annotations

from envs.layout import SceneLayout
from envs.scenes.common import FamilySpec, SceneBuilder, pick_start_goal

SPEC = FamilySpec(
    forbidden=("gravel", "flower bed"),
    preferred="sidewalk",
    keep_away=("construction fence", (2.0, 0.12, 1.2), "box"),
    pair=("stone", (0.4, 0.5), "cylinder"),
    people=(4, 12),
)


def generate(seed: int, instruction: str | None) -> SceneLayout:
    b = SceneBuilder("outdoor", seed, (0, 0, 0, 0), "grass")
    r = b.rng
    Lx = r.uniform(22, 28)
    b.bounds = (-0.5, Lx + 0.5, -8.0, 8.0)
    ys, sw = r.uniform(-1.0, 1.0), r.uniform(2.0, 3.0)
    b.patch("sidewalk", Lx / 2, ys, Lx + 1.0, sw)
    if r.random() < 0.6:
        b.patch("sidewalk", r.uniform(8, Lx - 8), 0.0, r.uniform(1.8, 2.4), 16.0)
    for _ in range(int(r.integers(2, 5))):
        b.patch(
            "gravel",
            r.uniform(2, Lx - 2),
            float(r.choice([-1, 1])) * r.uniform(3, 6),
            r.uniform(2, 5),
            r.uniform(1.5, 3),
        )
    for _ in range(int(r.integers(0, 3))):
        b.patch(
            "flower bed",
            r.uniform(2, Lx - 2),
            float(r.choice([-1, 1])) * r.uniform(3.5, 6.5),
            r.uniform(1.5, 3),
            r.uniform(1, 2),
        )
    for _ in range(int(r.integers(2, 6))):  # curb stones along the sidewalk's edges
        side = float(r.choice([-1, 1]))
        x0 = r.uniform(1, Lx - 4)
        for k in range(int(r.integers(2, 5))):
            b.box("curb stone", x0 + 0.7 * k, ys + side * (sw / 2 + 0.2), 0.5, 0.3, 0.25)
    if r.random() < 0.85:  # construction zone across the sidewalk
        xf = r.uniform(0.35 * Lx, 0.6 * Lx)
        half = sw / 2 + r.uniform(0.8, 1.8)
        b.box("construction fence", xf, ys, 0.12, 2 * half, 1.2)
        b.box("construction fence", xf + 1.0, ys + half, 2.0, 0.12, 1.2)
        b.box("construction fence", xf + 1.0, ys - half, 2.0, 0.12, 1.2)
        for k in range(3):
            b.cyl("traffic cone", xf - 0.6, ys + (k - 1) * half * 0.8, 0.15, 0.5)
    for _ in range(int(r.integers(2, 5))):
        side = float(r.choice([-1, 1]))
        b.box("bench", r.uniform(2, Lx - 2), ys + side * (sw / 2 + 0.7), 1.6, 0.5, 0.45)
    for _ in range(int(r.integers(4, 10))):
        b.cyl(
            "tree",
            r.uniform(0.5, Lx - 0.5),
            float(r.choice([-1, 1])) * r.uniform(2.5, 7.5),
            r.uniform(0.2, 0.35),
            3.0,
        )
    for _ in range(int(r.integers(1, 4))):
        b.cyl("bin", r.uniform(1, Lx - 1), ys + float(r.choice([-1, 1])) * (sw / 2 + 0.5), 0.3, 0.9)
    for _ in range(int(r.integers(0, 4))):
        b.cyl("traffic cone", r.uniform(2, Lx - 2), ys + r.uniform(-sw / 2, sw / 2), 0.15, 0.5)
    spots = [(r.uniform(0.8, 3.0), ys + r.uniform(-0.4, 0.4)) for _ in range(3)]
    spots += [(r.uniform(9.0, Lx - 0.8), ys + r.uniform(-0.4, 0.4)) for _ in range(6)]
    return pick_start_goal(b, SPEC, spots, instruction)
