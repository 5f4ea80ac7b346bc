"""Office: an open plan of cubicle pods (low walls, desks, chairs), meeting tables and plants."""

from __future__ import annotations

from envs.layout import SceneLayout
from envs.scenes.common import FamilySpec, SceneBuilder, pick_start_goal

SPEC = FamilySpec(
    forbidden=("rug",),
    preferred="tile walkway",
    keep_away=("printer", (0.8, 0.6, 1.1), "box"),
    pair=("plant", (0.3, 1.1), "cylinder"),
    people=(3, 10),
)


def generate(seed: int, instruction: str | None) -> SceneLayout:
    b = SceneBuilder("office", seed, (0, 0, 0, 0), "carpet")
    r = b.rng
    W, H = r.uniform(18, 24), r.uniform(12, 16)
    b.enclose(W, H)
    pw, ph = r.uniform(3.6, 4.4), r.uniform(2.8, 3.4)
    aisle = r.uniform(1.8, 2.4)
    spots = []
    x = aisle
    xs = []
    while x + pw <= W - aisle + 0.01:
        xs.append(x)
        x += pw + aisle
    ys = []
    y = aisle
    while y + ph <= H - aisle + 0.01:
        ys.append(y)
        y += ph + aisle
    for px in xs:
        for py in ys:
            cx, cy = px + pw / 2, py + ph / 2
            kind = r.random()
            if kind < 0.65:  # a pod of four desks behind a cross of cubicle walls
                b.box("cubicle wall", cx, cy, pw, 0.08, 1.3)
                b.box("cubicle wall", cx, cy, 0.08, ph, 1.3)
                for sx in (-1, 1):
                    for sy in (-1, 1):
                        b.box("desk", cx + sx * pw / 4, cy + sy * (ph / 2 - 0.4), pw / 2 - 0.3, 0.7, 0.75)
                        if r.random() < 0.7:
                            b.box(
                                "chair",
                                cx + sx * pw / 4 + r.uniform(-0.3, 0.3),
                                cy + sy * (ph / 2 - 1.05),
                                0.5,
                                0.5,
                                0.9,
                            )
            elif kind < 0.85:
                b.box("meeting table", cx, cy, min(2.4, pw - 1.2), min(1.2, ph - 1.2), 0.75)
                for sx in (-1, 1):
                    b.box("chair", cx + sx * (min(2.4, pw - 1.2) / 2 + 0.35), cy, 0.5, 0.5, 0.9)
            else:
                b.patch("rug", cx, cy, pw - 0.4, ph - 0.4)
                b.cyl("plant", cx + r.uniform(-1, 1), cy + r.uniform(-0.8, 0.8), 0.3, 1.1)
    for _ in range(int(r.integers(2, 6))):
        b.cyl("plant", r.uniform(0.5, W - 0.5), float(r.choice([0.45, H - 0.45])), 0.3, 1.1)
    if r.random() < 0.5:
        b.box("printer", float(r.choice([0.5, W - 0.5])), r.uniform(2, H - 2), 0.6, 0.8, 1.1)
    for px in [xs[0] - aisle / 2, *(x + pw + aisle / 2 for x in xs)]:
        for _ in range(2):
            spots.append((px, r.uniform(1.0, H - 1.0)))
    for py in [ys[0] - aisle / 2, *(y + ph + aisle / 2 for y in ys)]:
        spots.append((r.uniform(1.0, W - 1.0), py))
    return pick_start_goal(b, SPEC, spots, instruction)
