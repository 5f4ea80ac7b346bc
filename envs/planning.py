"""Grid search on the known occupancy and terrain-cost grid (the expert's global planner).

The grid is built from the layout's exact footprints inflated by the robot's half-width plus a
margin; the instruction's constraint becomes cost (forbidden terrain and keep-away zones are
impassable, terrain off a preferred surface costs more). `cost_to_go` runs Dijkstra from a
target over the 8-connected grid (scipy's compiled csgraph), so any point's remaining cost
is one lookup.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from envs.layout import Instruction, SceneLayout
from envs.robot import FOOTPRINT_RADIUS

__all__ = ["CostGrid", "build_cost_grid", "cost_to_go", "extract_path", "path_length", "route"]

OFF_PREFERRED_COST = 8.0


@dataclass
class CostGrid:
    """Per-cell traversal cost (inf = impassable) on a grid over the layout's bounds."""

    cost: np.ndarray  # (ny, nx)
    x0: float
    y0: float
    res: float
    _graph: object = None

    def graph(self):
        """The 8-connected grid graph (CSR), built once per cost array."""
        if self._graph is None:
            self._graph = _grid_graph(self)
        return self._graph

    def free_cells(self) -> np.ndarray:
        """(N, 2) world centres of traversable cells."""
        i, j = np.nonzero(np.isfinite(self.cost))
        return np.stack([self.x0 + (j + 0.5) * self.res, self.y0 + (i + 0.5) * self.res], 1)

    @property
    def shape(self) -> tuple[int, int]:
        return self.cost.shape

    def centres(self) -> np.ndarray:
        ny, nx = self.cost.shape
        xs = self.x0 + (np.arange(nx) + 0.5) * self.res
        ys = self.y0 + (np.arange(ny) + 0.5) * self.res
        gx, gy = np.meshgrid(xs, ys)
        return np.stack([gx, gy], -1)

    def index(self, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pts = np.asarray(pts, float).reshape(-1, 2)
        ny, nx = self.cost.shape
        j = np.clip(((pts[:, 0] - self.x0) / self.res).astype(int), 0, nx - 1)
        i = np.clip(((pts[:, 1] - self.y0) / self.res).astype(int), 0, ny - 1)
        return i, j


def build_cost_grid(
    layout: SceneLayout,
    instruction: Instruction | None,
    *,
    res: float = 0.1,
    margin: float = 0.12,
    clearance_cost: float = 2.0,
) -> CostGrid:
    """Cost grid for the robot centre: obstacles inflated by half-width + `margin`.

    Cells near obstacles (within 0.5 m beyond the inflation) cost up to `clearance_cost`
    extra so paths keep a little distance when they can.
    """
    xmin, xmax, ymin, ymax = layout.bounds
    nx, ny = int(np.ceil((xmax - xmin) / res)), int(np.ceil((ymax - ymin) / res))
    grid = CostGrid(np.ones((ny, nx)), xmin, ymin, res)
    pts = grid.centres().reshape(-1, 2)
    d = layout.footprints().distance_grid(xmin, ymin, res, (ny, nx))
    infl = FOOTPRINT_RADIUS + margin
    cost = 1.0 + clearance_cost * np.clip(1.0 - (d - infl) / 0.5, 0.0, 1.0)
    cost[d < infl] = np.inf
    ins = instruction
    if ins is not None:
        labels = layout.terrain_labels()
        if ins.kind in ("forbidden_terrain", "preferred_terrain") and ins.terrain in labels:
            lab = layout.terrain_label_at(pts).reshape(ny, nx)
            tidx = labels.index(ins.terrain)
            if ins.kind == "forbidden_terrain":
                # Keep the whole footprint off it: the centre keeps the half-width away.
                on = lab == tidx
                near = _dilate(on, int(np.ceil(0.15 / res)))
                cost[near] = np.inf
            else:
                cost[lab != tidx] *= OFF_PREFERRED_COST
        elif ins.kind == "keep_away":
            named = [layout.body_named(n) for n in ins.objects]
            sub = dataclasses.replace(layout, bodies=tuple(named))
            dn = sub.footprints().distance_grid(xmin, ymin, res, (ny, nx))
            # The metric measures from the footprint discs; the local planner checks them exactly.
            cost[dn < ins.distance + FOOTPRINT_RADIUS + 0.2] = np.inf
    grid.cost = cost
    return grid


def _dilate(mask: np.ndarray, r: int) -> np.ndarray:
    from scipy.ndimage import binary_dilation

    if r <= 0:
        return mask
    yy, xx = np.mgrid[-r : r + 1, -r : r + 1]
    return binary_dilation(mask, structure=(xx**2 + yy**2) <= r * r)


_NEIGHBOURS = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]


def _grid_graph(grid: CostGrid):
    ny, nx = grid.shape
    c = grid.cost
    free = np.isfinite(c)
    idx = np.arange(ny * nx).reshape(ny, nx)
    rows, cols, w = [], [], []
    for di, dj in _NEIGHBOURS:
        a = (slice(max(0, -di), ny - max(0, di)), slice(max(0, -dj), nx - max(0, dj)))
        b = (slice(max(0, di), ny - max(0, -di)), slice(max(0, dj), nx - max(0, -dj)))
        ok = free[a] & free[b]
        if di and dj:  # no corner cutting
            ok &= free[a[0], b[1]] & free[b[0], a[1]]
        step = grid.res * (np.sqrt(2.0) if di and dj else 1.0)
        rows.append(idx[a][ok])
        cols.append(idx[b][ok])
        w.append((step * 0.5 * (c[a] + c[b]))[ok])
    n = ny * nx
    return coo_matrix((np.concatenate(w), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)).tocsr()


def _node(grid: CostGrid, pt: tuple[float, float]) -> int:
    """Grid node of a point, moved to the nearest free cell when it lies in an obstacle."""
    nx = grid.shape[1]
    i, j = (int(v[0]) for v in grid.index(np.array([pt])))
    if not np.isfinite(grid.cost[i, j]):
        fi, fj = np.nonzero(np.isfinite(grid.cost))
        if len(fi) == 0:
            return -1
        k = int(np.argmin((fi - i) ** 2 + (fj - j) ** 2))
        i, j = int(fi[k]), int(fj[k])
    return i * nx + j


def cost_to_go(grid: CostGrid, target: tuple[float, float]) -> np.ndarray:
    """(ny, nx) cost of the cheapest path from each cell to `target` (inf: unreachable)."""
    src = _node(grid, target)
    if src < 0:
        return np.full(grid.shape, np.inf)
    return dijkstra(grid.graph(), directed=False, indices=src).reshape(grid.shape)


def route(
    grid: CostGrid, a: tuple[float, float], b: tuple[float, float], spacing: float = 1.0
) -> np.ndarray | None:
    """Shortest grid path a -> b as waypoints about `spacing` apart, or None."""
    src, dst = _node(grid, a), _node(grid, b)
    if src < 0 or dst < 0:
        return None
    dist, pred = dijkstra(grid.graph(), directed=False, indices=src, return_predecessors=True)
    if not np.isfinite(dist[dst]):
        return None
    nodes = [dst]
    while nodes[-1] != src:
        nodes.append(int(pred[nodes[-1]]))
    nodes = np.array(nodes[::-1])
    nx = grid.shape[1]
    pts = np.stack([grid.x0 + (nodes % nx + 0.5) * grid.res, grid.y0 + (nodes // nx + 0.5) * grid.res], 1)
    step = max(1, round(spacing / grid.res))
    keep = np.unique(np.r_[np.arange(0, len(pts), step), len(pts) - 1])
    return pts[keep]


def extract_path(
    grid: CostGrid, ctg: np.ndarray, start: tuple[float, float], max_steps: int = 5000
) -> np.ndarray | None:
    """Steepest descent on `ctg` from `start`: (N, 2) world points, or None if unreachable."""
    ny, nx = ctg.shape
    i, j = (int(v[0]) for v in grid.index(np.array([start])))
    if not np.isfinite(ctg[i, j]):
        return None
    out = [(i, j)]
    for _ in range(max_steps):
        best, bi, bj = ctg[i, j], i, j
        for di, dj in _NEIGHBOURS:
            a, b = i + di, j + dj
            if 0 <= a < ny and 0 <= b < nx and ctg[a, b] < best:
                best, bi, bj = ctg[a, b], a, b
        if (bi, bj) == (i, j):
            break
        i, j = bi, bj
        out.append((i, j))
    ij = np.array(out)
    return np.stack([grid.x0 + (ij[:, 1] + 0.5) * grid.res, grid.y0 + (ij[:, 0] + 0.5) * grid.res], 1)


def path_length(path: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum()) if len(path) > 1 else 0.0
