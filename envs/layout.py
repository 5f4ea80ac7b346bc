"""Plain-data description of an episode: bodies, terrain, people, start, goal, instruction.

A `SceneLayout` is what the procedural generators produce and what the scenario API takes,
so tests and demos can build an episode by hand. Everything here is plain data.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, field
from typing import Literal

import numpy as np

from envs.geometry import Footprints

__all__ = ["DIGEST_DECIMALS", "Body", "Instruction", "Pedestrian", "SceneLayout", "TerrainPatch", "canonical"]

DIGEST_DECIMALS = 6
"""Decimal places a layout's numbers keep in its digest (metres, seconds, m/s: 1 micrometre,
1 microsecond). The generators' arithmetic is not bit-identical across CPUs: numpy's
`linalg.norm` (BLAS) gave warehouse 0's walkway patch lengths of dynanav85 (offset 0) a
last-bit difference on an AMD EPYC (AVX2) against the machines the suite was frozen on, and
the unrounded digest, hence the suite hash, differed there although the expert's run on the
episode was bit-identical (session 13)."""


def canonical(value: object) -> object:
    """`value` (nested dicts, lists, tuples, numbers, strings) with every float rounded to
    `DIGEST_DECIMALS` places (-0.0 as 0.0) and numpy scalars as Python ones: a form whose JSON
    is the same wherever the last bits of the floats came out differently."""
    if isinstance(value, dict):
        return {str(k): canonical(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [canonical(v) for v in value]
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        return round(float(value), DIGEST_DECIMALS) + 0.0
    if value is None or isinstance(value, str):
        return value
    raise TypeError(f"cannot put a {type(value).__name__} into a layout digest")


Rgba = tuple[float, float, float, float]


@dataclass(frozen=True)
class Body:
    """A static object: a vertical box (size = full x, y, z extents) or cylinder (radius, height).

    `parts` optionally lists extra visual boxes (dx, dy, dz, sx, sy, sz) relative to the body
    (e.g. a bed's headboard); they never widen the footprint beyond `size`.
    """

    label: str
    x: float
    y: float
    yaw: float = 0.0
    shape: Literal["box", "cylinder"] = "box"
    size: tuple[float, float, float] = (0.5, 0.5, 1.0)
    color: Rgba = (0.6, 0.6, 0.6, 1.0)
    parts: tuple[tuple[float, float, float, float, float, float], ...] = ()
    name: str = ""
    """Optional unique name instructions refer to ("the red cone")."""

    @property
    def height(self) -> float:
        return self.size[2] if self.shape == "box" else self.size[1]


@dataclass(frozen=True)
class TerrainPatch:
    """A labelled rectangle of ground (painted onto the plane z = 0), later patches on top."""

    label: str
    x: float
    y: float
    sx: float
    sy: float
    yaw: float = 0.0
    color: Rgba = (0.5, 0.5, 0.5, 1.0)


@dataclass(frozen=True)
class Pedestrian:
    """A person walking a route of waypoints at `speed`, starting after `delay` seconds."""

    route: tuple[tuple[float, float], ...]
    speed: float = 1.1
    ignores_robot: bool = False
    delay: float = 0.0
    loop: bool = True
    """Walk the route back and forth (True) or stop at its end (False)."""


InstructionKind = Literal["forbidden_terrain", "preferred_terrain", "keep_away", "pass_between", "yield"]


@dataclass(frozen=True)
class Instruction:
    """A language instruction with the structured constraint the simulator checks.

    kind: forbidden_terrain (never enter `terrain`), preferred_terrain (stay on `terrain`;
    violated when more than `tolerance` of the path is off it), keep_away (stay `distance`
    metres from the bodies named in `objects`), pass_between (cross the segment between the
    two `objects`), yield (stop for people: within `distance` metres of a person ahead, the
    robot's speed must stay below 0.2 m/s).
    """

    kind: InstructionKind
    text: str
    terrain: str | None = None
    objects: tuple[str, ...] = ()
    distance: float = 0.0
    tolerance: float = 0.1


@dataclass(frozen=True)
class SceneLayout:
    """One episode's world. Units: metres, radians; world frame z up."""

    family: str
    bounds: tuple[float, float, float, float]  # xmin, xmax, ymin, ymax
    ground_label: str
    ground_color: Rgba
    bodies: tuple[Body, ...]
    terrain: tuple[TerrainPatch, ...]
    pedestrians: tuple[Pedestrian, ...]
    start: tuple[float, float, float]
    goal: tuple[float, float]
    instruction: Instruction | None = None
    seed: int = 0
    meta: dict = field(default_factory=dict, compare=False)

    def footprints(self, inflate: float = 0.0) -> Footprints:
        boxes, discs = [], []
        for b in self.bodies:
            if b.shape == "box":
                boxes.append((b.x, b.y, b.size[0] / 2 + inflate, b.size[1] / 2 + inflate, b.yaw))
            else:
                discs.append((b.x, b.y, b.size[0] + inflate))
        return Footprints(np.array(boxes, float).reshape(-1, 5), np.array(discs, float).reshape(-1, 3))

    def body_named(self, name: str) -> Body:
        for b in self.bodies:
            if b.name == name:
                return b
        raise KeyError(f"no body named {name!r}")

    def terrain_label_at(self, pts: np.ndarray) -> np.ndarray:
        """Terrain label index per point (N, 2) into `terrain_labels()`; the topmost patch wins."""
        labels = self.terrain_labels()
        lut = np.array([0] + [labels.index(p.label) for p in self.terrain], dtype=np.int64)
        return lut[self.terrain_patch_at(pts) + 1]

    def terrain_patch_at(self, pts: np.ndarray) -> np.ndarray:
        """Index of the topmost terrain patch under each point (N, 2); -1 for bare ground."""
        pts = np.asarray(pts, float).reshape(-1, 2)
        out = np.full(len(pts), -1, dtype=np.int64)
        for k, p in enumerate(self.terrain):
            d = pts - [p.x, p.y]
            c, s = np.cos(p.yaw), np.sin(p.yaw)
            lx, ly = c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]
            out[(np.abs(lx) <= p.sx / 2) & (np.abs(ly) <= p.sy / 2)] = k
        return out

    def terrain_labels(self) -> list[str]:
        labels = [self.ground_label]
        for p in self.terrain:
            if p.label not in labels:
                labels.append(p.label)
        return labels

    def digest(self) -> str:
        """A stable hash of everything that defines the episode, its numbers rounded to
        `DIGEST_DECIMALS` places (`canonical`): the same layout hashes the same on every CPU."""
        d = asdict(self)
        d.pop("meta", None)
        return hashlib.sha256(json.dumps(canonical(d), sort_keys=True).encode()).hexdigest()[:16]
