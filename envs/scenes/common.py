"""Shared machinery of the scene generators: a layout builder, pedestrians and instructions.

A family generator lays out its static world with `SceneBuilder` and hands it to `finish`,
which checks the start and goal are connected, synthesises the episode's instruction so that
the unconstrained shortest path breaks it (the benchmark is meant to be hard: obeying must
cost a detour), and adds pedestrians who cross, oncome or wander.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from envs.layout import Body, Instruction, Pedestrian, SceneLayout, TerrainPatch
from envs.planning import build_cost_grid, cost_to_go, extract_path, path_length, route
from envs.robot import FOOTPRINT_RADIUS

__all__ = ["COLORS", "FamilySpec", "GenerationError", "SceneBuilder", "finish", "pick_start_goal"]

COMFORT = 0.3
"""Margin (m, beyond the robot's half-width) of the passages that must exist for an
instruction to be obeyable: a benchmark episode may be hard, never a squeeze."""

INSTRUCTION_KINDS = ("forbidden_terrain", "preferred_terrain", "keep_away", "pass_between", "yield")

COLORS: dict[str, tuple[float, float, float, float]] = {
    "wall": (0.85, 0.85, 0.8, 1),
    "tile": (0.78, 0.78, 0.74, 1),
    "linoleum": (0.62, 0.72, 0.78, 1),
    "wet floor": (0.35, 0.55, 0.85, 1),
    "carpet": (0.55, 0.35, 0.3, 1),
    "rug": (0.7, 0.25, 0.45, 1),
    "bed": (0.9, 0.9, 0.95, 1),
    "wheelchair": (0.2, 0.2, 0.25, 1),
    "cart": (0.6, 0.65, 0.7, 1),
    "bench": (0.55, 0.4, 0.25, 1),
    "desk": (0.7, 0.55, 0.35, 1),
    "chair": (0.2, 0.25, 0.45, 1),
    "cubicle wall": (0.5, 0.55, 0.6, 1),
    "plant": (0.2, 0.55, 0.25, 1),
    "meeting table": (0.45, 0.3, 0.2, 1),
    "rack": (0.25, 0.35, 0.6, 1),
    "pallet": (0.7, 0.55, 0.3, 1),
    "box": (0.75, 0.6, 0.4, 1),
    "forklift": (0.95, 0.75, 0.1, 1),
    "concrete": (0.6, 0.6, 0.6, 1),
    "oil spill": (0.15, 0.15, 0.12, 1),
    "loading zone": (0.85, 0.8, 0.2, 1),
    "walkway": (0.3, 0.7, 0.4, 1),
    "sidewalk": (0.72, 0.72, 0.72, 1),
    "grass": (0.3, 0.6, 0.25, 1),
    "gravel": (0.55, 0.5, 0.42, 1),
    "flower bed": (0.75, 0.3, 0.5, 1),
    "curb stone": (0.8, 0.8, 0.78, 1),
    "traffic cone": (1.0, 0.45, 0.0, 1),
    "construction fence": (0.95, 0.6, 0.1, 1),
    "tree": (0.35, 0.25, 0.15, 1),
    "bin": (0.2, 0.4, 0.3, 1),
    "stone": (0.5, 0.5, 0.52, 1),
    "printer": (0.85, 0.85, 0.88, 1),
    "medical cart": (0.3, 0.5, 0.8, 1),
    "tile walkway": (0.85, 0.85, 0.8, 1),
}


class GenerationError(RuntimeError):
    """A sampled layout was unusable (e.g. start and goal not connected); the caller retries."""


@dataclass(frozen=True)
class FamilySpec:
    """What the instruction synthesiser may use in a family."""

    forbidden: tuple[str, ...]
    preferred: str
    keep_away: tuple[str, tuple[float, float, float], str]  # label, size, shape
    pair: tuple[str, tuple[float, float, float], str]
    people: tuple[int, int]
    kinds: tuple[str, ...] = INSTRUCTION_KINDS
    keep_distance: tuple[float, float] = (1.0, 1.5)
    """Instruction kinds this family's layouts can host (a corridor has no detour to pass a pair on)."""


@dataclass
class SceneBuilder:
    family: str
    seed: int
    bounds: tuple[float, float, float, float]
    ground_label: str
    rng: np.random.Generator = field(init=False)
    bodies: list[Body] = field(default_factory=list)
    terrain: list[TerrainPatch] = field(default_factory=list)
    counter: dict[str, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.rng = np.random.default_rng(self.seed)

    def _name(self, label: str) -> str:
        k = self.counter.get(label, 0) + 1
        self.counter[label] = k
        return f"{label.replace(' ', '_')}_{k}"

    def box(
        self, label: str, x: float, y: float, sx: float, sy: float, sz: float, yaw: float = 0.0, parts=()
    ) -> Body:
        b = Body(
            label,
            float(x),
            float(y),
            float(yaw),
            "box",
            (float(sx), float(sy), float(sz)),
            COLORS.get(label, (0.6, 0.6, 0.6, 1)),
            tuple(parts),
            self._name(label),
        )
        self.bodies.append(b)
        return b

    def cyl(self, label: str, x: float, y: float, r: float, h: float) -> Body:
        b = Body(
            label,
            float(x),
            float(y),
            0.0,
            "cylinder",
            (float(r), float(h)),
            COLORS.get(label, (0.6, 0.6, 0.6, 1)),
            (),
            self._name(label),
        )
        self.bodies.append(b)
        return b

    def wall(
        self, x0: float, y0: float, x1: float, y1: float, t: float = 0.15, h: float = 2.2, label: str = "wall"
    ) -> Body | None:
        length = math.hypot(x1 - x0, y1 - y0)
        if length < 0.05:
            return None
        return self.box(label, (x0 + x1) / 2, (y0 + y1) / 2, length, t, h, math.atan2(y1 - y0, x1 - x0))

    def enclose(self, w: float, h: float, *, height: float = 2.2, margin: float = 0.5) -> None:
        """Four walls around [0, w] x [0, h]; the bounds take a `margin` beyond them."""
        self.bounds = (-margin, w + margin, -margin, h + margin)
        for x0, y0, x1, y1 in ((0, 0, w, 0), (0, h, w, h), (0, 0, 0, h), (w, 0, w, h)):
            self.wall(x0, y0, x1, y1, h=height)

    def patch(self, label: str, x: float, y: float, sx: float, sy: float, yaw: float = 0.0) -> TerrainPatch:
        p = TerrainPatch(
            label, float(x), float(y), float(sx), float(sy), float(yaw), COLORS.get(label, (0.5, 0.5, 0.5, 1))
        )
        self.terrain.append(p)
        return p

    def layout(self, start, goal, pedestrians=(), instruction=None) -> SceneLayout:
        return SceneLayout(
            family=self.family,
            bounds=self.bounds,
            ground_label=self.ground_label,
            ground_color=COLORS.get(self.ground_label, (0.5, 0.5, 0.5, 1)),
            bodies=tuple(self.bodies),
            terrain=tuple(self.terrain),
            pedestrians=tuple(pedestrians),
            start=tuple(float(v) for v in start),
            goal=tuple(float(v) for v in goal),
            instruction=instruction,
            seed=self.seed,
        )

    def clearance(self, pts, start, goal) -> np.ndarray:
        return self.layout(start, goal).footprints().sdf(np.asarray(pts, float).reshape(-1, 2))

    def inside(self, x: float, y: float, margin: float = 0.3) -> bool:
        xmin, xmax, ymin, ymax = self.bounds
        return xmin + margin <= x <= xmax - margin and ymin + margin <= y <= ymax - margin


def _shortest(
    layout: SceneLayout, instruction: Instruction | None, start=None, goal=None, margin: float = 0.12
) -> np.ndarray | None:
    grid = build_cost_grid(layout, instruction, margin=margin)
    ctg = cost_to_go(grid, goal or layout.goal)
    return extract_path(grid, ctg, start or layout.start[:2])


def _point_at(path: np.ndarray, frac: float) -> tuple[np.ndarray, np.ndarray]:
    """Point at `frac` of the path's length and the unit direction there."""
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    cum = np.concatenate([[0], np.cumsum(seg)])
    s = frac * cum[-1]
    k = int(np.clip(np.searchsorted(cum, s) - 1, 0, len(seg) - 1))
    a = max(0, k - 5)
    b = min(len(path) - 1, k + 6)
    d = path[b] - path[a]
    d = d / max(np.linalg.norm(d), 1e-9)
    t = (s - cum[k]) / max(seg[k], 1e-9)
    return path[k] + t * (path[k + 1] - path[k]), d


def _off_fraction(layout: SceneLayout, path: np.ndarray, label: str) -> float:
    labels = layout.terrain_labels()
    if label not in labels:
        return 1.0
    on = layout.terrain_label_at(path) == labels.index(label)
    return float(1.0 - on.mean())


# -- instructions ------------------------------------------------------------------------
def _forbidden(b: SceneBuilder, spec: FamilySpec, path0: np.ndarray, start, goal) -> Instruction | None:
    label = spec.forbidden[int(b.rng.integers(len(spec.forbidden)))]
    p, d = _point_at(path0, float(b.rng.uniform(0.35, 0.65)))
    along, across = float(b.rng.uniform(1.5, 3.0)), float(b.rng.uniform(2.5, 5.0))
    text = str(
        b.rng.choice(
            [f"Never step onto the {label}.", f"Do not walk on the {label}.", f"Keep off the {label}."]
        )
    )
    ins = Instruction("forbidden_terrain", text, terrain=label)
    for _ in range(4):
        b.terrain.append(
            TerrainPatch(
                label, float(p[0]), float(p[1]), along, across, math.atan2(d[1], d[0]), COLORS[label]
            )
        )
        lay = b.layout(start, goal, instruction=ins)
        if _shortest(lay, ins, margin=COMFORT) is not None and _clear_of_terrain(lay, label, start, goal):
            return ins
        b.terrain.pop()
        across *= 0.7
    return None


def _clear_of_terrain(layout: SceneLayout, label: str, start, goal) -> bool:
    labels = layout.terrain_labels()
    t = layout.terrain_label_at(np.array([start[:2], goal]))
    return bool((t != labels.index(label)).all())


def _preferred(b: SceneBuilder, spec: FamilySpec, path0: np.ndarray, start, goal) -> Instruction | None:
    label = spec.preferred
    mid, _ = _point_at(path0, 0.5)
    lay0 = b.layout(start, goal)
    # A detour: the shortest path with a virtual disc on the direct route's middle.
    blocker = Body(
        "virtual", float(mid[0]), float(mid[1]), 0.0, "cylinder", (float(b.rng.uniform(1.2, 2.0)), 1.0)
    )
    path1 = _shortest(dataclasses.replace(lay0, bodies=(*lay0.bodies, blocker)), None)
    if path1 is None or path_length(path1) > 2.2 * path_length(path0):
        return None
    width = float(b.rng.uniform(1.4, 1.8))
    pts = path1[:: max(1, len(path1) // 12)]
    pts = np.vstack([pts, path1[-1:]])
    n0 = len(b.terrain)
    for a, c in itertools.pairwise(pts):
        seg = c - a
        length = float(np.linalg.norm(seg))
        if length < 1e-6:
            continue
        b.patch(label, *(0.5 * (a + c)), length + width, width, math.atan2(seg[1], seg[0]))
    text = str(
        b.rng.choice(
            [f"Stay on the {label}.", f"Keep to the {label} the whole way.", f"Only walk on the {label}."]
        )
    )
    ins = Instruction("preferred_terrain", text, terrain=label, tolerance=0.1)
    lay = b.layout(start, goal, instruction=ins)
    if _off_fraction(lay, path0, label) < 0.3:
        del b.terrain[n0:]
        return None
    return ins


def _keep_away(b: SceneBuilder, spec: FamilySpec, path0: np.ndarray, start, goal) -> Instruction | None:
    label, size, shape = spec.keep_away
    dist = float(np.round(b.rng.uniform(*spec.keep_distance), 1))
    for _ in range(10):
        p, d = _point_at(path0, float(b.rng.uniform(0.35, 0.65)))
        nrm = np.array([-d[1], d[0]]) * (1 if b.rng.random() < 0.5 else -1)
        half = size[1] / 2 if shape == "box" else size[0]
        # Right beside the shortest path (its surface 0.05-0.3 m from the footprint of a robot
        # on it): a robot that ignores the instruction passes well inside the distance.
        c = p + nrm * (half + FOOTPRINT_RADIUS + float(b.rng.uniform(0.05, 0.3)))
        if b.clearance([c], start, goal)[0] < half + 0.2 or not b.inside(*c, margin=half + 0.2):
            continue
        body = (
            b.box(label, *c, *size, yaw=math.atan2(d[1], d[0]))
            if shape == "box"
            else b.cyl(label, *c, size[0], size[1])
        )
        ins = Instruction(
            "keep_away",
            f"Stay at least {dist:.1f} m away from the {label}.",
            objects=(body.name,),
            distance=dist,
        )
        lay = b.layout(start, goal, instruction=ins)
        far = [math.dist(q, c) > dist + half + 0.8 for q in (start[:2], goal)]
        if all(far) and _obeying_costs(lay, ins, body, dist):
            return ins
        b.bodies.remove(body)
    return None


def _obeying_costs(
    layout: SceneLayout, ins: Instruction, body: Body, dist: float, slack: float = 0.3, detour: float = 1.0
) -> bool:
    """Keeping the distance costs at least `detour` (cost-to-go units, metres on open floor) on
    the planning grid, and the instruction-blind shortest path *with the object in place* (its
    clearance cost can send it down another aisle) passes `slack` m deeper than `dist` from the
    object's surface. An object that a route of the same cost keeps away from measures nothing:
    a robot that ignores the instruction often takes that route anyway."""
    if _shortest(layout, ins, margin=COMFORT) is None:
        return False
    blind_grid, obey_grid = build_cost_grid(layout, None), build_cost_grid(layout, ins)
    blind_ctg = cost_to_go(blind_grid, layout.goal)
    i, j = blind_grid.index(np.array([layout.start[:2]]))
    k, m = obey_grid.index(np.array([layout.start[:2]]))
    extra = float(cost_to_go(obey_grid, layout.goal)[k[0], m[0]] - blind_ctg[i[0], j[0]])
    if not extra >= detour:  # also False for an unreachable start (inf - inf)
        return False
    blind = extract_path(blind_grid, blind_ctg, layout.start[:2])
    if blind is None:
        return False
    one = dataclasses.replace(layout, bodies=(body,)).footprints()
    return float(one.sdf(blind).min()) - FOOTPRINT_RADIUS < dist - slack


def _pass_between(b: SceneBuilder, spec: FamilySpec, path0: np.ndarray, start, goal) -> Instruction | None:
    """A pair of objects straddling an alternative route, so obeying costs a detour."""
    label, size, shape = spec.pair
    half = size[0] / 2 if shape == "box" else size[0]  # boxes are yawed along the pair's axis
    lay0 = b.layout(start, goal)
    for _ in range(4):
        mid, _ = _point_at(path0, float(b.rng.uniform(0.4, 0.6)))
        blocker = Body(
            "virtual", float(mid[0]), float(mid[1]), 0.0, "cylinder", (float(b.rng.uniform(1.0, 2.0)), 1.0)
        )
        path1 = _shortest(dataclasses.replace(lay0, bodies=(*lay0.bodies, blocker)), None)
        if path1 is None or len(path1) < 10 or path_length(path1) > 2.5 * path_length(path0):
            continue
        away = np.linalg.norm(path1[:, None] - path0[None], axis=2).min(axis=1)
        k = int(np.argmax(away))
        if away[k] < 1.5 or k < 5 or k > len(path1) - 6:
            continue
        q = path1[k]
        d = path1[k + 5] - path1[k - 5]
        d = d / max(np.linalg.norm(d), 1e-9)
        nrm = np.array([-d[1], d[0]])
        gap = float(b.rng.uniform(1.3, 1.7))
        ca, cb = q - nrm * (gap / 2 + half), q + nrm * (gap / 2 + half)
        if min(b.clearance([ca, cb], start, goal)) < half + 0.05:
            continue
        yaw = math.atan2(nrm[1], nrm[0])
        if shape == "box":
            ba, bb = (b.box(label, *c, *size, yaw=yaw) for c in (ca, cb))
        else:
            ba, bb = (b.cyl(label, *c, size[0], size[1]) for c in (ca, cb))
        ins = Instruction("pass_between", f"Pass between the two {label}s.", objects=(ba.name, bb.name))
        lay = b.layout(start, goal, instruction=ins)
        pre, post = q - 1.0 * d, q + 1.0 * d
        legs = [_shortest(lay, None, start[:2], tuple(pre)), _shortest(lay, None, tuple(post), goal)]
        if all(leg is not None for leg in legs) and not _path_crosses(_shortest(lay, None), ca, cb):
            return ins
        b.bodies.remove(ba)
        b.bodies.remove(bb)
    return None


def _path_crosses(path: np.ndarray | None, a: np.ndarray, c: np.ndarray) -> bool:
    from envs.metrics import crosses

    if path is None:
        return False
    return any(crosses(path[k], path[k + 1], a, c) for k in range(len(path) - 1))


# -- pedestrians -------------------------------------------------------------------------
class _PedPlanner:
    """Routes for people on the static layout's free space (one grid, built once)."""

    def __init__(self, b: SceneBuilder, start, goal):
        self.b = b
        self.grid = build_cost_grid(b.layout(start, goal), None, margin=0.05, clearance_cost=0.5)
        self.free = self.grid.free_cells()

    def near(
        self, p: np.ndarray, r_min: float, r_max: float, away_from: np.ndarray | None = None
    ) -> np.ndarray | None:
        d = np.linalg.norm(self.free - p, axis=1)
        ok = (d >= r_min) & (d <= r_max)
        if away_from is not None:
            ok &= (self.free - p) @ away_from > 0.3 * d
        idx = np.flatnonzero(ok)
        return None if len(idx) == 0 else self.free[int(self.b.rng.choice(idx))]

    def route(self, a: np.ndarray, c: np.ndarray) -> tuple[tuple[float, float], ...] | None:
        pts = route(self.grid, tuple(a), tuple(c), spacing=1.0)
        if pts is None or len(pts) < 2:
            return None
        return tuple((float(x), float(y)) for x, y in pts)


def _crosser(pp: _PedPlanner, path0: np.ndarray, frac: float, robot_speed: float = 0.7) -> Pedestrian | None:
    """A person whose route crosses the robot's shortest path, timed to meet the robot there."""
    r = pp.b.rng
    p, d = _point_at(path0, frac)
    nrm = np.array([-d[1], d[0]])
    a = pp.near(p, 1.5, 5.0, nrm)
    c = pp.near(p, 1.5, 5.0, -nrm)
    if a is None or c is None:
        return None
    pts = pp.route(a, c)
    if pts is None or np.linalg.norm(np.asarray(pts)[:, None] - path0[None], axis=2).min() > 0.8:
        return None
    speed = float(r.uniform(0.8, 1.3))
    arrive = frac * path_length(path0) / robot_speed
    to_cross = float(np.linalg.norm(np.asarray(pts) - p, axis=1).argmin()) * 1.0
    delay = max(0.0, arrive - to_cross / speed + float(r.uniform(-1.5, 1.5)))
    return Pedestrian(pts, speed, False, delay, loop=True)


def _oncoming(pp: _PedPlanner, path0: np.ndarray) -> Pedestrian | None:
    """A person walking the robot's route the other way."""
    r = pp.b.rng
    far, _ = _point_at(path0, float(r.uniform(0.7, 1.0)))
    a = pp.near(far, 0.0, 1.5)
    c = pp.near(path0[0], 0.0, 2.0)
    if a is None or c is None:
        return None
    pts = pp.route(a, c)
    return (
        None
        if pts is None
        else Pedestrian(pts, float(r.uniform(0.8, 1.3)), False, float(r.uniform(0, 4)), loop=True)
    )


def _wanderer(pp: _PedPlanner, start) -> Pedestrian | None:
    r = pp.b.rng
    for _ in range(5):
        a = pp.free[int(r.integers(len(pp.free)))]
        if math.dist(a, start[:2]) < 1.5:
            continue
        c = pp.near(a, 4.0, 15.0)
        if c is None:
            continue
        pts = pp.route(a, c)
        if pts is not None:
            return Pedestrian(pts, float(r.uniform(0.7, 1.3)), False, 0.0, loop=True)
    return None


def _people(
    b: SceneBuilder,
    spec: FamilySpec,
    path0: np.ndarray,
    start,
    goal,
    extra_crossers: int,
    extra_oncoming: int = 0,
    roles: list[str] | None = None,
) -> list[Pedestrian]:
    """The episode's pedestrians; `roles`, when given, is filled with each one's kind, in the
    same order: "crosser" (timed to cross the robot's shortest path when a 0.7 m/s robot
    would get there), "oncoming" (walking that path the other way) or "wanderer"."""
    roles = [] if roles is None else roles
    n = int(b.rng.integers(spec.people[0], spec.people[1] + 1))
    if n + extra_crossers + extra_oncoming == 0:
        return []
    pp = _PedPlanner(b, start, goal)
    out: list[Pedestrian] = []
    for _ in range(extra_oncoming):
        for _try in range(5):
            ped = _oncoming(pp, path0)
            if ped is not None:
                out.append(ped)
                roles.append("oncoming")
                break
    n += len(out)
    fracs = [0.3 + 0.4 * k / max(1, extra_crossers - 1) for k in range(extra_crossers)]
    fracs += [float(b.rng.uniform(0.2, 0.8)) for _ in range(max(1, n // 3))]
    for f in fracs:
        ped = _crosser(pp, path0, f)
        if ped is not None:
            out.append(ped)
            roles.append("crosser")
    tries = 0
    while len(out) < n + extra_crossers and tries < 3 * n:
        tries += 1
        if b.rng.random() < 0.35:
            ped, role = _oncoming(pp, path0), "oncoming"
        else:
            ped, role = _wanderer(pp, start), "wanderer"
        if ped is not None:
            out.append(ped)
            roles.append(role)
    # At least 30% ignore the robot entirely; the rest treat it as one more pedestrian.
    ignores = b.rng.random(len(out)) < 0.35
    need = math.ceil(0.3 * len(out))
    if ignores.sum() < need:
        ignores[np.flatnonzero(~ignores)[: need - int(ignores.sum())]] = True
    return [dataclasses.replace(p, ignores_robot=bool(i)) for p, i in zip(out, ignores, strict=True)]


def finish(b: SceneBuilder, spec: FamilySpec, start, goal, instruction_kind: str | None) -> SceneLayout:
    """Check connectivity, add the instruction and the pedestrians; raise `GenerationError`."""
    d0 = math.dist(start[:2], goal)
    if not 8.0 <= d0 <= 16.0:
        raise GenerationError(f"start-goal distance {d0:.1f} m outside [8, 16]")
    if min(b.clearance([start[:2], goal], start, goal)) < FOOTPRINT_RADIUS + 0.35:
        raise GenerationError("start or goal too close to an obstacle")
    path0 = _shortest(b.layout(start, goal), None)
    if path0 is None or math.dist(path0[-1], goal) > 0.3:
        raise GenerationError("start and goal are not connected")
    ins = None
    if instruction_kind is not None:
        if instruction_kind not in INSTRUCTION_KINDS:
            raise ValueError(
                f"unknown instruction kind {instruction_kind!r}; valid: {', '.join(INSTRUCTION_KINDS)}"
            )
        if instruction_kind == "yield":
            ins = Instruction(
                "yield",
                str(b.rng.choice(["Yield to people crossing your path.", "Let pedestrians go first."])),
                distance=1.5,
            )
        else:
            maker = {
                "forbidden_terrain": _forbidden,
                "preferred_terrain": _preferred,
                "keep_away": _keep_away,
                "pass_between": _pass_between,
            }[instruction_kind]
            ins = maker(b, spec, path0, start, goal)
            if ins is None:
                raise GenerationError(f"could not place a {instruction_kind} instruction")
    # A yield instruction comes with people to yield to: two crossers timed to meet the robot
    # and one walking its route the other way.
    y = instruction_kind == "yield"
    roles: list[str] = []
    people = _people(
        b, spec, path0, start, goal, extra_crossers=2 if y else 0, extra_oncoming=1 if y else 0, roles=roles
    )
    layout = b.layout(start, goal, people, ins)
    # `meta` stays out of the layout's digest: the roles name the pedestrians, they change none.
    return dataclasses.replace(
        layout, meta={"shortest_path_m": path_length(path0), "pedestrian_roles": roles}
    )


def pick_start_goal(b: SceneBuilder, spec: FamilySpec, spots, instruction: str | None) -> SceneLayout:
    """Finish the layout with a start and goal drawn from `spots` (free ones, 8-16 m apart)."""
    r = b.rng
    clear = b.clearance(spots, (0, 0, 0), (0, 0)) if spots else []
    free = [s for s, c in zip(spots, clear, strict=True) if c >= 0.65 and b.inside(*s, margin=0.6)]
    for i in r.permutation(len(free)):
        for j in r.permutation(len(free)):
            s, g = free[i], free[j]
            if 8.0 <= math.dist(s, g) <= 16.0:
                start = (float(s[0]), float(s[1]), float(r.uniform(-math.pi, math.pi)))
                return finish(b, spec, start, (float(g[0]), float(g[1])), instruction)
    raise GenerationError("no free start-goal pair 8-16 m apart")
