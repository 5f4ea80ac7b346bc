"""Diagnostic: RECAST-MPC whose route memory knows the scene's true static geometry.

    python scripts/diag_true_map.py --method=mpc_true_map --suite=dynanav85 --workers=2 \\
        --out=outputs/eval/mpc_true_map [every other scripts/eval.py flag]
    python scripts/diag_true_map.py --method=mpc_true_map_people ...   # and true people
    python scripts/diag_true_map.py --method=mpc_no_phantoms ...       # phantoms forgotten only

**Not a method, and it breaks the data-flow rule on purpose.** After every frame the navigator
records, the route memory (`recast_policy.planning.route.RouteMemory`) is corrected from the
layout's footprints:

* every world cell whose robot-centre position is truly blocked (at least `blocked_share` of
  its fine cells within the robot's half-width plus the depth margin of a footprint, the very
  rule the memory applies to a depth frame) is BLOCKED, seen or not;
* every other cell inside the scene's bounds that is BLOCKED by depth alone (not by the map:
  forbidden terrain, a keep-away zone and object holes stay as perceived) becomes FREE: a
  pedestrian the detector missed, remembered as an obstacle, is forgotten;
* cells never seen stay UNKNOWN (routed at the cost of unseen ground, as always), but the
  route's crop spans the whole scene, so it may plan round every true wall.

A forgotten phantom gets the route's cost of unseen ground (`RouteConfig.unknown_cost`): its
terrain is not judged. Only the route memory is corrected.

`mpc_true_map_model_people` also predicts those people by the crowd model
(`diag_true_people.ModelPeopleMPC`).

`mpc_no_phantoms` applies the second rule only: the memory still explores and learns the walls
from the camera, but forgets what depth recorded where nothing static stands.

The MPC's own grid, the safety veto and every stop rule still read the camera's maps, and
people come from the tracker (`mpc_true_map`, `mpc_no_phantoms`) or from the simulator's truth
as in `diag_true_people.py` (`mpc_true_map_people`). It measures how much of the success rate
is lost to perceiving the static scene (exploring, phantom obstacles) rather than to what the
navigator does near people and walls it sees.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import eval as ev  # registers mpc
from diag_true_people import ModelPeopleMPC, TruePeopleMPC

from recast_policy.planning.route import BLOCKED, FREE, RouteMemory
from recast_policy.runtime.method import RecastMPCMethod

FINE = 4
"""Fine cells per memory cell side when rasterising the footprints' distance."""


def true_blocked(layout: Any, origin: np.ndarray, n: int, resolution: float, inflate: float, share: float):
    """(n, n) bool memory cells (row: world x, column: world y, from `origin`) that a perfect
    depth frame would record as blocked: `share` of their fine cells within `inflate` m of a
    footprint."""
    fine = resolution / FINE
    d = layout.footprints().distance_grid(float(origin[0]), float(origin[1]), fine, (n * FINE, n * FINE))
    near = (d < inflate).T.reshape(n, FINE, n, FINE).mean(axis=(1, 3))  # (x, y) cells
    return near >= share


def inside_bounds(layout: Any, origin: np.ndarray, n: int, resolution: float) -> np.ndarray:
    """(n, n) bool memory cells whose centre lies inside the layout's bounds."""
    xmin, xmax, ymin, ymax = layout.bounds
    c = origin[None] + (np.arange(n)[:, None] + 0.5) * resolution  # (n, 2) centres of rows / cols
    return ((c[:, 0] > xmin) & (c[:, 0] < xmax))[:, None] & ((c[:, 1] > ymin) & (c[:, 1] < ymax))[None, :]


def install_true_map(method: RecastMPCMethod, env: Any, phantoms_only: bool = False) -> None:
    """Correct `method`'s route memory from `env.layout` after every update (module docstring);
    `phantoms_only`: only forget depth obstacles where nothing static stands."""
    memory: RouteMemory | None = method.nav.memory
    if memory is None:
        raise RuntimeError("mpc_true_map needs the navigator's route memory (route=None)")
    layout = env.layout
    cfg = method.nav.cfg
    inflate = cfg.acmap.robot_half_width + cfg.mpc.depth_margin
    cache: dict[str, np.ndarray | None] = {}
    original = memory.update  # every episode's navigator builds its own memory
    unknown_cost = memory.cfg.unknown_cost  # the true terrain's cost is not known

    def update(pose: np.ndarray, *args: Any, **kwargs: Any) -> int:
        written = original(pose, *args, **kwargs)
        if memory.origin is None:
            return written
        if "blocked" not in cache:
            res, share = memory.cfg.resolution, memory.cfg.blocked_share
            cache["blocked"] = true_blocked(layout, memory.origin, memory.n, res, inflate, share)
            cache["inside"] = inside = inside_bounds(layout, memory.origin, memory.n, res)
            rows, cols = np.nonzero(inside)
            box = np.array([[rows.min(), cols.min()], [rows.max(), cols.max()]]) if len(rows) else None
            cache["box"] = box
        truth, inside, box = cache["blocked"], cache["inside"], cache["box"]
        assert truth is not None and inside is not None
        phantom = inside & ~truth & (memory.state == BLOCKED) & ~memory.semantic
        memory.state[phantom] = FREE
        memory.cost[phantom] = unknown_cost
        if phantoms_only:
            return written
        memory.state[truth] = BLOCKED
        memory.stamp[truth] = memory.updates  # observed now: never stale (`RouteConfig.stale_after`)
        if box is not None:
            memory._lo = np.minimum(memory._lo, box[0])
            memory._hi = np.maximum(memory._hi, box[1])
        return written

    memory.update = update  # type: ignore[method-assign]


class TrueMapMPC(RecastMPCMethod):
    name = "mpc_true_map"
    privileged = True
    phantoms_only = False

    def reset(self, obs: dict, info: dict, env: Any = None) -> None:
        if env is None:
            raise RuntimeError(f"{self.name} needs the environment (privileged)")
        super().reset(obs, info)
        install_true_map(self, env, phantoms_only=self.phantoms_only)


class NoPhantomsMPC(TrueMapMPC):
    name = "mpc_no_phantoms"
    phantoms_only = True


class TrueMapPeopleMPC(TruePeopleMPC):
    name = "mpc_true_map_people"

    def reset(self, obs: dict, info: dict, env: Any = None) -> None:
        super().reset(obs, info, env)
        install_true_map(self, env)


class TrueMapModelPeopleMPC(ModelPeopleMPC):
    """`mpc_true_map_people` whose MPC predicts the people by the crowd model
    (`diag_true_people.ModelPeopleMPC`)."""

    name = "mpc_true_map_model_people"

    def reset(self, obs: dict, info: dict, env: Any = None) -> None:
        super().reset(obs, info, env)
        install_true_map(self, env)


if __name__ == "__main__":
    names = ("mpc_true_map", "mpc_true_map_people", "mpc_no_phantoms", "mpc_true_map_model_people")
    classes = (TrueMapMPC, TrueMapPeopleMPC, NoPhantomsMPC, TrueMapModelPeopleMPC)
    ev.METHODS.update(dict(zip(names, classes, strict=True)))
    ev.RECAST_METHODS = (*ev.RECAST_METHODS, *names)
    ev.main(ev.cli(description=__doc__))
