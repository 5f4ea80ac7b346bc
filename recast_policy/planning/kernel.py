"""The MPPI rollout cost as one compiled loop (numba): rollout, footprint lookups, feasibility and
every cost term of `MPPIPlanner._evaluate_reference` for N command sequences in one pass.

Why: the torch expression of the cost (`MPPIPlanner._evaluate_reference`, kept as the readable
specification and the tests' reference) runs some 150 tensor operations per evaluation on
(F, N, T) = (3, 192, 50) arrays, and the planner evaluates four times per Delta. On one
thread each operation costs tens of microseconds of dispatch and memory traffic, so the plan
stage took 14 to 17 ms of the control step; the same arithmetic in one loop over samples and
steps keeps every intermediate in registers.

What is the same and what is not: the kernel follows the reference operation for operation
in float32 where the trajectory is built (the rate-limited commands, the heading and position
sums, accumulated in float64 as torch's CPU cumsum does) and reads the lookup table with
`grid_sample`'s own index formulas (nearest for the table, bilinear with border padding for
the route field). Two things differ by rounding only: sin/cos come from the C library, not
torch's vector library (at most an ulp apart), and the means and sums of the cost terms
accumulate in float64 in step order rather than in torch's reduction order. So costs agree
to about 1e-6 relative and feasibility agrees except where a disc centre lies within
rounding of a cell border; `tests/planning/test_kernel.py` checks both against the
reference. The planner's behaviour over an episode is therefore not bit-identical to the
torch version's (MPPI amplifies ulp differences through its softmax weights), which is why
the benchmark was rerun with it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["TERM_NAMES", "evaluate_rollouts", "grid_dijkstra", "mark_cells", "transport_nearest"]

TERM_NAMES = ("goal", "map", "smooth", "turn", "people", "clearance", "progress")
"""Row order of the kernel's `terms` output."""


@njit(cache=True, nogil=True, fastmath=False)
def _cell(x: float, y: float, x_min: float, y_min: float, sx: float, sy: float, nx: int, ny: int):
    """(row, col) of `grid_sample(mode="nearest", align_corners=False)` for the metric point
    (x, y) (float32 arithmetic as in `mpc._sample`), or (-1, -1) off the grid."""
    f32 = np.float32
    gx = f32(f32(f32(x) - f32(x_min)) * f32(sx)) - f32(1.0)
    gy = f32(f32(f32(y) - f32(y_min)) * f32(sy)) - f32(1.0)
    # ATen's vectorised CPU unnormalisation: (g + 1) * (size / 2) - 0.5, rounded half to even
    ix = np.rint(f32(f32(gx + f32(1.0)) * f32(nx / 2)) - f32(0.5))
    iy = np.rint(f32(f32(gy + f32(1.0)) * f32(ny / 2)) - f32(0.5))
    if ix < 0 or iy < 0 or ix >= nx or iy >= ny:
        return -1, -1
    return int(ix), int(iy)


@njit(cache=True, nogil=True, fastmath=False)
def _bilinear(field, x: float, y: float, x_min: float, y_min: float, sx: float, sy: float) -> float:
    """`grid_sample(mode="bilinear", padding_mode="border", align_corners=False)` of a field
    (nx, ny) at (x, y), as `mpc._field_at`."""
    f32 = np.float32
    nx, ny = field.shape
    gx = f32(f32(f32(x) - f32(x_min)) * f32(sx)) - f32(1.0)
    gy = f32(f32(f32(y) - f32(y_min)) * f32(sy)) - f32(1.0)
    fx = f32(f32(gx + f32(1.0)) * f32(nx / 2)) - f32(0.5)
    fy = f32(f32(gy + f32(1.0)) * f32(ny / 2)) - f32(0.5)
    fx = min(max(fx, f32(0.0)), f32(nx - 1))
    fy = min(max(fy, f32(0.0)), f32(ny - 1))
    x0, y0 = math.floor(fx), math.floor(fy)
    ax, ay = fx - f32(x0), fy - f32(y0)
    out = 0.0
    for dx in range(2):
        for dy in range(2):
            i, j = x0 + dx, y0 + dy
            if i < nx and j < ny:
                wx = ax if dx == 1 else f32(1.0) - ax
                wy = ay if dy == 1 else f32(1.0) - ay
                out += float(wx * wy) * float(field[i, j])
    return out


@njit(cache=True, nogil=True, fastmath=False)
def evaluate_rollouts(
    u,
    v0: float,
    w0: float,
    substeps: int,
    dt: float,
    a_max: float,
    alpha_max: float,
    offsets,
    centre: int,
    table,
    x_min: float,
    y_min: float,
    sx: float,
    sy: float,
    unknown_cost: float,
    unknown_max_range: float,
    unknown_steps: int,
    margin_free: float,
    depth,
    escape_bound: float,
    field,
    goal_x: float,
    goal_y: float,
    d0: float,
    weights,
    people_x,
    people_y,
    people_wt,
    xy,
    theta,
    vel,
    yaw,
    cost,
    feasible,
    terms,
) -> None:
    """Roll out, check and cost N command sequences u (N, H, 2) float32 (already clipped).

    Inputs beyond the dynamics: `table` (C, nx, ny) from `mpc._lookup_table` (C = 4 when the
    grid has a margin channel); `sx`, `sy` the normalisation factors 2 / (n res) of
    `mpc._sample`; `unknown_steps` the internal steps from the start over which the
    known-ground rule (`unknown_max_range`) holds (`MPCConfig.known_horizon`); `depth` (nx, ny)
    float32 the blocked cells' penetration (m, inf where no escape is allowed;
    `mpc._penetration`) for the escape rule (`MPCConfig.escape_slack`),
    or a (0, 0) array (off), and `escape_bound` the growth of penetration it allows
    (`mpc._escape_bound`); `field` (nx, ny) the route's cost-to-go or a (0, 0) array for the
    crow's-flight goal distance (d0 its value at the robot, or |goal|); `weights` float64
    (w_goal, w_goal_path, scale, w_map, w_smooth, a_max Delta, alpha_max Delta, w_turn, w_max,
    w_people, w_people_hard, people_soft, people_hard, footprint_radius + person_radius,
    w_clearance); `people_x`, `people_y` (T, P) predictions and `people_wt` (T,) their time
    weights (P = 0: no people).

    Outputs, written in place: xy (N, T, 2), theta, vel, yaw (N, T) float32 (the `Rollout`),
    cost (N,) float64, feasible (N,) bool and terms (7, N) float64 in `TERM_NAMES` order.
    """
    f32 = np.float32
    n, h = u.shape[0], u.shape[1]
    t_all = h * substeps
    n_off = offsets.shape[0]
    nx, ny = table.shape[1], table.shape[2]
    has_margin = table.shape[0] > 3
    has_field = field.shape[0] > 0
    n_people = people_x.shape[1]
    w_goal, w_goal_path, scale, w_map = weights[0], weights[1], weights[2], weights[3]
    w_smooth, a_scale, alpha_scale, w_turn, w_max = weights[4], weights[5], weights[6], weights[7], weights[8]
    w_people, w_people_hard, people_soft, people_hard = weights[9], weights[10], weights[11], weights[12]
    radii, w_clear = weights[13], weights[14]
    dt32 = f32(dt)
    max_off = 0.0
    for f in range(n_off):
        max_off = max(max_off, abs(float(offsets[f])))
    # squared centre distance beyond which no disc comes within people_soft (+ 1 cm of slack
    # for float32 rounding of the disc centres)
    reach_people = (max_off + max(people_soft, people_hard) + radii + 0.01) ** 2
    ramp_v, ramp_w = f32(a_max * dt), f32(alpha_max * dt)
    half = f32(0.5)
    # The escape rule: the discs that start on a blocked cell, and their start penetration.
    start_run = np.zeros(n_off, np.bool_)
    pen0 = np.zeros(n_off, np.float64)
    if depth.shape[0] > 0:
        for f in range(n_off):
            r, c = _cell(f32(offsets[f]), f32(0.0), x_min, y_min, sx, sy, nx, ny)
            if r >= 0 and table[1, r, c] > 2.5 and depth[r, c] < np.inf:
                start_run[f] = True
                pen0[f] = float(depth[r, c])
    # The margin's free zone (`MPCConfig.semantic_margin_free`) holds only for a robot whose
    # centre starts on a margin cell: one that stands outside the margin never needs to enter it.
    free_r = -1.0
    if has_margin:
        r, c = _cell(f32(0.0), f32(0.0), x_min, y_min, sx, sy, nx, ny)
        if r >= 0 and table[3, r, c] > 0.5:
            free_r = margin_free
    in_run = np.zeros(n_off, np.bool_)
    for i in range(n):
        in_run[:] = start_run
        sv, sw = f32(v0), f32(w0)
        th_acc, x_acc, y_acc = 0.0, 0.0, 0.0
        ok = True
        map_sum, turn_sum, people_sum, clear_sum = 0.0, 0.0, 0.0, 0.0
        path_sum, d_last = 0.0, 0.0
        smooth_sum = 0.0
        pv, pw = f32(v0), f32(w0)
        t = 0
        for k in range(h):
            cv, cw = u[i, k, 0], u[i, k, 1]
            dv, dw = float(cv - pv) / a_scale, float(cw - pw) / alpha_scale
            smooth_sum += dv * dv + dw * dw
            pv, pw = cv, cw
            base_v, base_w = sv, sw
            for j in range(1, substeps + 1):
                lim_v, lim_w = f32(j) * ramp_v, f32(j) * ramp_w
                v = min(max(cv - base_v, -lim_v), lim_v) + base_v
                w = min(max(cw - base_w, -lim_w), lim_w) + base_w
                th_acc += float(w * dt32)
                th = f32(th_acc)
                mid = th - f32(half * w) * dt32
                step = v * dt32
                x_acc += float(step * f32(math.cos(mid)))
                y_acc += float(step * f32(math.sin(mid)))
                px, py = f32(x_acc), f32(y_acc)
                xy[i, t, 0], xy[i, t, 1] = px, py
                theta[i, t], vel[i, t], yaw[i, t] = th, v, w
                c_th, s_th = f32(math.cos(th)), f32(math.sin(th))
                reach = math.hypot(float(px), float(py))
                for f in range(n_off):
                    fx = px + offsets[f] * c_th
                    fy = py + offsets[f] * s_th
                    r, c = _cell(fx, fy, x_min, y_min, sx, sy, nx, ny)
                    if r < 0:
                        flag = 0.0
                        prox = 0.0
                        cell_cost = unknown_cost
                        marg = 0.0
                    else:
                        cell_cost = float(table[0, r, c])
                        flag = float(table[1, r, c])
                        prox = float(table[2, r, c])
                        marg = float(table[3, r, c]) if has_margin else 0.0
                    clear_sum += prox
                    if flag > 2.5:
                        if not (in_run[f] and float(depth[r, c]) <= pen0[f] + escape_bound):
                            ok = False
                    else:
                        in_run[f] = False
                    if f == centre:
                        map_sum += cell_cost
                        if (
                            t < unknown_steps
                            and (flag < 0.5 or (flag > 1.5 and flag < 2.5))
                            and reach > unknown_max_range
                        ):
                            ok = False
                        if marg > 0.5 and reach > free_r:
                            ok = False
                if n_people > 0 and people_wt[t] > 0.0:
                    per = 0.0
                    for p in range(n_people):
                        # A person farther from the body centre than the farthest disc's
                        # offset + people_soft + both radii adds exactly 0: skip the discs.
                        ex, ey = float(px) - float(people_x[t, p]), float(py) - float(people_y[t, p])
                        if ex * ex + ey * ey > reach_people:
                            continue
                        gap = math.inf
                        for f in range(n_off):
                            fx = px + offsets[f] * c_th
                            fy = py + offsets[f] * s_th
                            d = float(math.hypot(f32(fx - people_x[t, p]), f32(fy - people_y[t, p])))
                            gap = min(gap, d)
                        gap -= radii
                        per += w_people * max(0.0, people_soft - gap) + w_people_hard * max(
                            0.0, people_hard - gap
                        )
                    people_sum += per * people_wt[t]
                turn_sum += (float(w) / w_max) ** 2
                t += 1
                if j == substeps:
                    sv, sw = v, w
            # waypoint k: the end of this Delta step
            if has_field:
                d = _bilinear(field, px, py, x_min, y_min, sx, sy)
            else:
                d = math.hypot(float(px) - goal_x, float(py) - goal_y)
            path_sum += d - d0
            d_last = d
        goal_term = w_goal * ((d_last - d0) + w_goal_path * path_sum / h) / scale
        map_term = w_map * map_sum / t_all
        smooth = w_smooth * smooth_sum / h
        turn = w_turn * turn_sum / t_all
        people_term = people_sum * dt
        clear_term = w_clear * clear_sum / (n_off * t_all)
        terms[0, i], terms[1, i], terms[2, i], terms[3, i] = goal_term, map_term, smooth, turn
        terms[4, i], terms[5, i], terms[6, i] = people_term, clear_term, d0 - d_last
        cost[i] = goal_term + map_term + smooth + turn + people_term + clear_term
        feasible[i] = ok


@njit(cache=True, nogil=True, fastmath=False)
def _heap_push(keys, vals, size: int, key: float, val: int) -> int:
    """Push (key, val) on the binary min-heap held in keys[:size], vals[:size]; new size."""
    k = size
    while k > 0:
        parent = (k - 1) >> 1
        if keys[parent] <= key:
            break
        keys[k], vals[k] = keys[parent], vals[parent]
        k = parent
    keys[k], vals[k] = key, val
    return size + 1


@njit(cache=True, nogil=True, fastmath=False)
def _heap_pop(keys, vals, size: int):
    """Pop the least key of the heap in keys[:size], vals[:size]: (key, val, new size)."""
    top_key, top_val = keys[0], vals[0]
    size -= 1
    key, val = keys[size], vals[size]
    k = 0
    while True:
        child = 2 * k + 1
        if child >= size:
            break
        if child + 1 < size and keys[child + 1] < keys[child]:
            child += 1
        if keys[child] >= key:
            break
        keys[k], vals[k] = keys[child], vals[child]
        k = child
    if size > 0:
        keys[k], vals[k] = key, val
    return top_key, top_val, size


@njit(cache=True, nogil=True, fastmath=False)
def grid_dijkstra(passable, weight, lengths, src: int):
    """Single-source Dijkstra on the route's 8-connected grid graph, without building it:
    the graph of `route.grid_graph(passable, weight, resolution)` (an edge joins two passable
    8-neighbours; its weight is its length times the mean of its ends' `weight`, computed as
    `grid_graph` computes it), searched undirected from the flat cell index `src`, as
    `scipy.sparse.csgraph.dijkstra(graph, directed=False, indices=src,
    return_predecessors=True)` does.

    `lengths` (2,) float64: the straight and diagonal edge lengths (resolution,
    hypot(1, 1) * resolution). Returns `(dist (h * w,) float64, inf where unreachable; pred
    (h * w,) int64, -9999 at src and unreachable cells)`. The distances equal scipy's (the
    same sums, min-reduced); where two routes tie exactly the predecessor may differ.
    """
    h, w = passable.shape
    n = h * w
    dist = np.full(n, np.inf)
    pred = np.full(n, -9999, np.int64)
    done = np.zeros(n, np.bool_)
    # A binary heap with lazy deletion: every improvement pushes, so at most 8 n + 1 entries.
    keys = np.empty(8 * n + 1)
    vals = np.empty(8 * n + 1, np.int64)
    dist[src] = 0.0
    size = _heap_push(keys, vals, 0, 0.0, src)
    while size > 0:
        d, v, size = _heap_pop(keys, vals, size)
        if done[v]:
            continue
        done[v] = True
        i, j = v // w, v % w
        if not passable[i, j]:  # an isolated source: no edges
            continue
        wv = weight[i, j]
        for di in range(-1, 2):
            a = i + di
            if a < 0 or a >= h:
                continue
            for dj in range(-1, 2):
                b = j + dj
                if (di == 0 and dj == 0) or b < 0 or b >= w or not passable[a, b]:
                    continue
                u = a * w + b
                if done[u]:
                    continue
                length = lengths[1] if di != 0 and dj != 0 else lengths[0]
                nd = d + length * 0.5 * (wv + weight[a, b])
                if nd < dist[u]:
                    dist[u] = nd
                    pred[u] = v
                    size = _heap_push(keys, vals, size, nd, u)
    return dist, pred


@njit(cache=True, nogil=True, fastmath=False)
def transport_nearest(
    values, cos_sin, pose_xy, cells, x_min: float, y_min: float, resolution: float, out
) -> None:
    """`grid.transport_grid`'s resampling, written into `out` (B, C, nx, ny) float32: every
    dst cell k reads the src cell holding its centre cells[k] (nx * ny, 2) carried by the pose
    (cos, sin) `cos_sin` (B, 2), translation `pose_xy` (B, 2), or 0 off the src grid.

    The same float32 operations as the torch expression it replaces (`se2_apply`, the
    normalisation, then `grid_sample(mode="nearest", align_corners=False)`'s vectorised
    unnormalisation and round-half-even), so the result is the same bit for bit; the cos and
    sin come from torch (`tests/planning/test_grid.py` compares the two).
    """
    f32 = np.float32
    b_n, c_n, nx, ny = values.shape
    sx = f32(nx * resolution)
    sy = f32(ny * resolution)
    for b in range(b_n):
        c, s = cos_sin[b, 0], cos_sin[b, 1]
        tx, ty = pose_xy[b, 0], pose_xy[b, 1]
        for k in range(nx * ny):
            px, py = cells[k, 0], cells[k, 1]
            x = f32(tx + f32(c * px)) - f32(s * py)
            y = f32(ty + f32(s * px)) + f32(c * py)
            gx = f32(f32(f32(y - f32(y_min)) / sy) * f32(2.0)) - f32(1.0)
            gy = f32(f32(f32(x - f32(x_min)) / sx) * f32(2.0)) - f32(1.0)
            col = np.rint(f32(f32(gx + f32(1.0)) * f32(ny / 2)) - f32(0.5))
            row = np.rint(f32(f32(gy + f32(1.0)) * f32(nx / 2)) - f32(0.5))
            i, j = k // ny, k % ny
            if row < 0 or col < 0 or row >= nx or col >= ny:
                for ch in range(c_n):
                    out[b, ch, i, j] = 0.0
            else:
                r, q = int(row), int(col)
                for ch in range(c_n):
                    out[b, ch, i, j] = values[b, ch, r, q]


@njit(cache=True, nogil=True, fastmath=False)
def mark_cells(pts, keep, x_min: float, y_min: float, resolution: float, out) -> None:
    """`grid._mark_cells` into `out` (B, nx, ny) bool (zeroed here): the cells holding at
    least one kept point of pts (B, P, 3) float32, cell = floor((p - min) / resolution) in
    float32 as the torch expression computes it."""
    f32 = np.float32
    b_n, nx, ny = out.shape
    out[:] = False
    res = f32(resolution)
    for b in range(b_n):
        for p in range(pts.shape[1]):
            if not keep[b, p]:
                continue
            i = math.floor(f32(pts[b, p, 0] - f32(x_min)) / res)
            j = math.floor(f32(pts[b, p, 1] - f32(y_min)) / res)
            if 0 <= i < nx and 0 <= j < ny:
                out[b, i, j] = True
