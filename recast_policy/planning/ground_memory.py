"""Ground memory: judged-forbidden ground, kept at the map's own resolution after it leaves the view.

**A named addition to the method.** The paper's current-frame refresh holds only what the
current frame sees; outside it the MPC grid falls back to the carried pivot map or to unknown
ground (DESIGN.md). The sim camera sees the ground only from ~0.56 m ahead and within its
90 degrees, so a forbidden surface the robot approaches at an angle, or turns beside, leaves
the view just before the robot's centre reaches it. Traced on dynanav85 (session 24):

* office 10 of offset 0 ("never step onto the rug"): the rug's corner, seen in the current
  frames 1 s earlier at 0.8 m, lay in the blind zone while the robot turned round it; the
  grid held it as unknown (cost 0.5, not blocked) and the robot's centre crossed 2 cm of it;
* outdoor 2 of offset 0 ("do not walk on the flower bed"): the bed's edge, blocked in the
  current frames (M_score,cur 0.18-0.22 < tau), fell back to the pivot map once it left the
  view, where its carried score was above the pivot's hard threshold (0.05): the robot
  drove 0.4 m over it.

`GroundMemory` records, in a world grid at the BEV resolution anchored at the first pose, the
time each cell was last *judged* forbidden by a current frame: covered, named by the pivot's
categories (so not the unnamed ground Eq. (1) also scores 0, which the runtime keeps out of
every memory), with no depth obstacle, BEV(M^T) below tau and a share of its P_c mass on
surfaces the judge forbids (the runtime decides which cells: `RecastMPCNavigator._ground_memory`,
`NavigatorConfig.ground_memory_score`). A later current frame that judges the cell
traversable clears it. `body_mask` returns the cells remembered forbidden
within `max_age` seconds, in the current body frame; `grid.with_ground_memory` blocks them
where the current frame does not cover the ground (what the camera sees now always wins).
A cell still remembered when a frame is recorded with the robot within `hold_radius` of it has
its time renewed, so it does not expire while the robot stands by it: the camera cannot judge
the ground round the robot's base again (its blind zone), so the last verdict there stands
until the robot moves off (and then ages as usual) or a frame sees it; a verdict that has
already expired is not brought back (traced in session 28: on hospital 6 of dynanav85
offset 3 the robot stood 25 s beside the wet floor, the edge it had seen expired after 10 s,
and its centre then drove onto it). Only the terrain map M^T is remembered: M^C's holes
(people, objects) move or have their own memories (the keep-away zones), and the route
memory's coarse 0.2 m cells would wall off corridors (`NavigatorConfig.memory_in_grid`).
"""

from __future__ import annotations

import math

import numpy as np
import torch

from recast_policy.acmap.bev import bev_cell_centres
from recast_policy.acmap.config import BEVConfig

__all__ = ["GroundMemory"]


class GroundMemory:
    """World-frame memory of judged-forbidden ground (module docstring). One per episode.

    Args:
        bev: the BEV grid (its resolution is the memory's).
        extent: side of the square world grid, m, centred on the first pose.
        max_age: seconds a cell stays remembered after it was last judged forbidden.
        hold_radius: metres round the robot within which `update` renews the time of every
            cell still remembered (0: every cell expires `max_age` after it was last judged).
    """

    def __init__(
        self,
        bev: BEVConfig | None = None,
        extent: float = 60.0,
        max_age: float = 10.0,
        hold_radius: float = 0.0,
    ) -> None:
        if not extent > 0:
            raise ValueError(f"GroundMemory extent must be > 0 m, got {extent}")
        if not max_age > 0:
            raise ValueError(f"GroundMemory max_age must be > 0 s, got {max_age}")
        if not (math.isfinite(hold_radius) and hold_radius >= 0):
            raise ValueError(f"GroundMemory hold_radius must be a finite distance >= 0 m, got {hold_radius}")
        self.bev = bev or BEVConfig()
        self.extent = float(extent)
        self.max_age = float(max_age)
        self.hold_radius = float(hold_radius)
        self.n = math.ceil(self.extent / self.bev.resolution)
        cells = bev_cell_centres(self.bev).reshape(-1, 2).numpy()
        self._near = np.hypot(cells[:, 0], cells[:, 1]) < self.hold_radius
        cells = cells / self.bev.resolution
        self._px, self._py = cells[:, 0].astype(np.float32), cells[:, 1].astype(np.float32)
        self.reset()

    def reset(self) -> None:
        """Forget everything (a new episode)."""
        self.origin: np.ndarray | None = None
        self.seen = np.full(self.n * self.n, -np.inf, np.float64)
        """Time (s) each world cell (row-major, flat) was last judged forbidden; -inf: never, or
        judged free since."""

    def _world_index(self, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Flat world cells of the body-frame BEV cell centres at `pose` (N,), and which lie on
        the grid (N,) bool."""
        if self.origin is None:
            self.origin = np.asarray(pose[:2], float) - self.n * self.bev.resolution / 2.0
        x, y, yaw = (float(v) for v in pose[:3])
        c, s = np.float32(math.cos(yaw)), np.float32(math.sin(yaw))
        fx = np.float32((x - self.origin[0]) / self.bev.resolution)
        fy = np.float32((y - self.origin[1]) / self.bev.resolution)
        i = np.floor(fx + c * self._px - s * self._py).astype(np.int64)
        j = np.floor(fy + s * self._px + c * self._py).astype(np.int64)
        ok = (i >= 0) & (i < self.n) & (j >= 0) & (j < self.n)
        return np.where(ok, i * self.n + j, 0), ok

    def update(
        self, pose: np.ndarray, forbidden: torch.Tensor, judged: torch.Tensor, now: float
    ) -> torch.Tensor:
        """Record one current frame at world `pose` (x, y, yaw) and time `now` (s), and return
        `body_mask` at the same pose and time.

        Args:
            forbidden: (nx, ny) bool body-frame cells judged forbidden (see the module).
            judged: (nx, ny) bool cells the frame judged at all (forbidden or not): the judged
                cells that are not forbidden are cleared.
        """
        shape = (self.bev.nx, self.bev.ny)
        for name, m in (("forbidden", forbidden), ("judged", judged)):
            if tuple(m.shape) != shape:
                raise ValueError(f"GroundMemory.update: {name} must be {shape}, got {tuple(m.shape)}")
        flat, ok = self._world_index(np.asarray(pose, float))
        forb = forbidden.reshape(-1).numpy().astype(bool) & ok
        free = judged.reshape(-1).numpy().astype(bool) & ok & ~forb
        self.seen[flat[free]] = -np.inf
        self.seen[flat[forb]] = float(now)
        if self.hold_radius > 0:  # what is still remembered round the robot is held from now
            held = flat[ok & self._near & (float(now) - self.seen[flat] <= self.max_age)]
            self.seen[held] = float(now)
        return self._mask(flat, ok, now)

    def body_mask(self, pose: np.ndarray, now: float) -> torch.Tensor:
        """(nx, ny) bool body-frame cells at world `pose` remembered forbidden within `max_age`."""
        if self.origin is None:
            return torch.zeros((self.bev.nx, self.bev.ny), dtype=torch.bool)
        return self._mask(*self._world_index(np.asarray(pose, float)), now)

    def _mask(self, flat: np.ndarray, ok: np.ndarray, now: float) -> torch.Tensor:
        out = ok & (float(now) - self.seen[flat] <= self.max_age)
        return torch.from_numpy(out.reshape(self.bev.nx, self.bev.ny))
