"""Hospital: a corridor with side rooms behind doors; beds, wheelchairs, carts and benches."""

from __future__ import annotations

from envs.layout import SceneLayout
from envs.scenes.common import FamilySpec, SceneBuilder, pick_start_goal

SPEC = FamilySpec(
    forbidden=("wet floor",),
    preferred="linoleum",
    keep_away=("medical cart", (0.9, 0.6, 1.0), "box"),
    pair=("bench", (1.4, 0.5, 0.45), "box"),
    people=(3, 10),
    # One corridor: no detour to pass a pair on or to lay a preferred lane along.
    kinds=("forbidden_terrain", "keep_away", "yield"),
    keep_distance=(0.8, 1.0),
)


def generate(seed: int, instruction: str | None) -> SceneLayout:
    b = SceneBuilder("hospital", seed, (0, 0, 0, 0), "tile")
    r = b.rng
    length, w, depth = r.uniform(20, 26), r.uniform(2.6, 3.2), r.uniform(4.0, 5.0)
    y_c, y_o = w / 2, w / 2 + depth
    b.bounds = (-0.6, length + 0.6, -y_o - 0.6, y_o + 0.6)
    for y in (-y_o, y_o):
        b.wall(-0.1, y, length + 0.1, y)
    for x in (0.0, length):
        b.wall(x, -y_o, x, y_o)
    spots, doors = [], []
    for side in (1, -1):
        n_rooms = max(2, round(length / r.uniform(3.8, 4.6)))
        widths = r.uniform(0.85, 1.15, n_rooms)
        widths = widths / widths.sum() * length
        x = 0.0
        for rw in widths:
            door = x + r.uniform(0.9, rw - 0.9)
            doors.append(door)
            b.wall(x, side * y_c, door - 0.6, side * y_c)
            b.wall(door + 0.6, side * y_c, x + rw, side * y_c)
            if x + rw < length - 0.01:
                b.wall(x + rw, side * y_c, x + rw, side * y_o)
            b.patch("linoleum", x + rw / 2, side * (y_c + depth / 2), rw - 0.2, depth - 0.2)
            bx = x + r.uniform(1.2, rw - 1.2)
            if rw > 2.6:
                b.box(
                    "bed",
                    bx,
                    side * (y_o - 1.1),
                    0.95,
                    2.0,
                    0.6,
                    parts=((0, side * 0.95, 0.3, 0.95, 0.08, 0.6),),
                )
            cx = x + r.uniform(0.5, rw - 0.5)
            if r.random() < 0.5 and abs(cx - door) > 1.2:
                b.box(str(r.choice(["chair", "cart", "wheelchair"])), cx, side * (y_c + 0.5), 0.6, 0.6, 0.9)
            spots.append((x + rw / 2 + r.uniform(-0.6, 0.6), side * (y_c + r.uniform(1.2, 1.6))))
            x += rw
    for _ in range(int(r.integers(3, 7))):
        label, (sx, sy, sz) = [
            ("bench", (1.6, 0.5, 0.45)),
            ("cart", (0.9, 0.6, 1.0)),
            ("wheelchair", (0.7, 0.7, 0.9)),
        ][int(r.integers(3))]
        x = r.uniform(1.0, length - 1.0)
        if min(abs(x - d) for d in doors) < 1.1:
            continue
        side = 1 if r.random() < 0.5 else -1
        b.box(label, x, side * (y_c - sy / 2 - 0.1), sx, sy, sz)
    if r.random() < 0.6:
        b.patch("carpet", r.uniform(3, length - 3), 0.0, r.uniform(2.0, 4.0), w - 0.3)
    for x in (1.2, length - 1.2):
        spots.append((x, r.uniform(-0.5, 0.5)))
    spots += [(r.uniform(1.5, length - 1.5), r.uniform(-0.4, 0.4)) for _ in range(4)]
    return pick_start_goal(b, SPEC, spots, instruction)
