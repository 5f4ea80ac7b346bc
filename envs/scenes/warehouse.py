"""Warehouse: long rack aisles the robot must not bump, pallets, boxes and parked forklifts."""

from __future__ import annotations

from envs.layout import SceneLayout
from envs.scenes.common import FamilySpec, SceneBuilder, pick_start_goal

SPEC = FamilySpec(
    forbidden=("oil spill",),
    preferred="walkway",
    keep_away=("forklift", (2.2, 1.1, 2.0), "box"),
    pair=("box", (0.5, 0.5, 0.8), "box"),
    people=(2, 8),
)


def generate(seed: int, instruction: str | None) -> SceneLayout:
    b = SceneBuilder("warehouse", seed, (0, 0, 0, 0), "concrete")
    r = b.rng
    Lx, Ly = r.uniform(22, 28), r.uniform(14, 18)
    b.enclose(Lx, Ly, height=4.0)
    aisle, depth, end = r.uniform(2.4, 3.0), 1.1, r.uniform(2.6, 3.4)
    cross = r.random() < 0.6
    xc = r.uniform(0.4 * Lx, 0.6 * Lx)
    rows = []
    y = aisle + depth / 2
    while y + depth / 2 <= Ly - aisle:
        rows.append(y)
        y += depth + aisle
    for y in rows:
        if cross:
            b.box("rack", (end + xc - 1.25) / 2, y, xc - 1.25 - end, depth, 2.6)
            b.box("rack", (xc + 1.25 + Lx - end) / 2, y, Lx - end - xc - 1.25, depth, 2.6)
        else:
            b.box("rack", Lx / 2, y, Lx - 2 * end, depth, 2.6)
    aisles_y = [rows[0] - depth / 2 - aisle / 2] + [y + depth / 2 + aisle / 2 for y in rows]
    for _ in range(int(r.integers(3, 8))):
        ay = float(r.choice(aisles_y))
        label, (sx, sy, sz) = [
            ("pallet", (1.2, 0.8, 0.4)),
            ("box", (0.6, 0.6, 0.6)),
            ("box", (0.8, 0.6, 1.1)),
        ][int(r.integers(3))]
        side = 1 if r.random() < 0.5 else -1
        b.box(label, r.uniform(end + 1, Lx - end - 1), ay + side * (aisle / 2 - sy / 2 - 0.05), sx, sy, sz)
    if r.random() < 0.7:
        ay = float(r.choice(aisles_y))
        b.box(
            "forklift",
            r.uniform(end + 2, Lx - end - 2),
            ay + (aisle / 2 - 0.6),
            2.2,
            1.0,
            2.0,
            parts=((0.9, 0.0, 0.5, 0.1, 0.9, 1.0),),
        )
    for _ in range(int(r.integers(0, 3))):
        b.patch("loading zone", r.uniform(0.5, end), r.uniform(1, Ly - 1), end - 0.4, r.uniform(1.5, 3))
    spots = []
    for ay in aisles_y:
        spots += [
            (r.uniform(end + 0.5, Lx - end - 0.5), ay),
            (r.uniform(0.8, end - 0.8), ay),
            (Lx - r.uniform(0.8, end - 0.8), ay),
        ]
    return pick_start_goal(b, SPEC, spots, instruction)
