"""The MPC's BEV cost grid: the pivot map carried by odometry, overwritten by the current map.

DESIGN.md "MPC grid": a world BEV grid built from the pivot map carried by odometry and
overwritten by the current map inside the current coverage; no long-term memory. Section III-C
(training-free variant): metric depth lifts the maps into that grid. Here:

* the semantic layer is M_score of each frame (Eq. 5, BEV by ground-plane projection, exactly
  what mode selection scores): the pivot's M_score,pv in [0, gamma] is resampled into the
  current body frame with the SE(2) odometry (`transport_grid`) and replaced by M_score,cur in
  [0, 1] wherever the current camera covers the ground;
* the depth layer (`depth_obstacles`) lifts every depth pixel to a metric 3-D point and marks
  the cells under obstacle surfaces (points between a minimum and a maximum height), dilated
  by the robot half-width, so an obstacle seen in depth is blocked even where the semantic map
  missed it. The pivot's layer is carried with the pivot map; the current one overrides it
  inside the current coverage.

Cells neither map covers are *unknown*: they are not forbidden (the robot's own blind zone is
unknown), and the planner bounds how far it may go into them (`MPCConfig.unknown_max_range`).
Both layers use the same grid layout as the AC map core: (nx, ny), row i grows with x
(forward), column j with y (left); a metric point (x, y) falls in cell
(floor((x - x_min) / res), floor((y - y_min) / res)), as in `bev_lookup`.
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import logging
import math
from dataclasses import dataclass

import cv2
import numpy as np
import torch

from recast_policy.acmap._checks import check_finite, check_shape
from recast_policy.acmap.bev import bev_cell_centres, rasterize_depth, rasterize_ground
from recast_policy.acmap.camera import camera_rotation, lift_depth, pixel_centres
from recast_policy.acmap.config import ACMapConfig, BEVConfig, CameraConfig
from recast_policy.planning.config import MPCConfig
from recast_policy.planning.kernel import mark_cells, transport_nearest

__all__ = [
    "CostGrid",
    "GridSource",
    "build_cost_grid",
    "carry_pivot",
    "depth_ground",
    "depth_obstacles",
    "dilate",
    "escapable_near",
    "lift_depth_strided",
    "merge_maps",
    "person_cells",
    "person_points",
    "select_memory",
    "transport_grid",
    "with_ground_memory",
    "with_memory",
    "with_zones",
    "zone_depth",
]

logger = logging.getLogger(__name__)

_FAR_DEPTH = 1.0e4  # invalid depth pixels are pushed here: far beyond any grid, never an obstacle


class GridSource(enum.IntEnum):
    """Which map a cell of the cost grid comes from."""

    UNKNOWN = 0
    PIVOT = 1
    CURRENT = 2
    MEMORY = 3
    """Remembered forbidden ground beside the view (`with_ground_memory`)."""
    ROUTE_MEMORY = 4
    """Seen earlier by a current frame, recalled from the route memory (`with_memory`)."""


@functools.lru_cache(maxsize=4)
def _cell_centres_flat(bev: BEVConfig) -> torch.Tensor:
    return bev_cell_centres(bev, torch.float32).reshape(-1, 2)


def _expand_mask(mask: torch.Tensor, b: int, bev: BEVConfig, name: str) -> torch.Tensor:
    """(nx, ny) or (B, nx, ny) -> (B, nx, ny) bool."""
    if mask.ndim == 2:
        mask = mask[None]
    check_shape(mask, name, 3, (bev.nx, bev.ny))
    if mask.shape[0] not in (1, b):
        raise ValueError(f"{name} batch {mask.shape[0]} != {b}")
    return mask.to(torch.bool).expand(b, -1, -1)


def transport_grid(values: torch.Tensor, pose_src_dst: torch.Tensor, bev: BEVConfig) -> torch.Tensor:
    """Resample grids anchored in body frame src into body frame dst (nearest cell).

    Each dst cell reads the src cell that contains its centre carried into src,
    p_src = T_src_dst p_dst. Identity motion returns the input exactly; a translation by k
    cells shifts the grid by k cells. Cells whose point falls off the src grid read 0, so
    transporting a validity channel (1 = valid) yields the carried validity.

    Args:
        values: (B, C, nx, ny) float grids in frame src.
        pose_src_dst: (B, 3) SE(2) pose (x, y, theta) of dst expressed in src; for the pivot map
            this is `pose_pv_cur`, the current body pose in the pivot body frame.
        bev: the grid.
    Returns:
        (B, C, nx, ny) grids in frame dst.
    """
    check_shape(values, "values", 4, (bev.nx, bev.ny))
    check_shape(pose_src_dst, "pose_src_dst", 2, (3,))
    if pose_src_dst.shape[0] != values.shape[0]:
        raise ValueError(f"pose_src_dst batch {pose_src_dst.shape[0]} != values batch {values.shape[0]}")
    check_finite(pose_src_dst, "pose_src_dst")
    # Compiled (`kernel.transport_nearest`): the operations of se2_apply, the normalisation
    # to grid_sample's [-1, 1] (-1 and 1 the grid's outer edges) and its nearest lookup
    # (align_corners=False, zero padding), bit for bit; cos and sin from torch.
    pose = pose_src_dst.to(torch.float32)
    cos_sin = torch.stack([torch.cos(pose[:, 2]), torch.sin(pose[:, 2])], -1)
    src = np.ascontiguousarray(values.to(torch.float32).numpy())
    out = np.empty_like(src)
    transport_nearest(
        src,
        cos_sin.numpy(),
        np.ascontiguousarray(pose[:, :2].numpy()),
        _cell_centres_flat(bev).numpy(),
        bev.x_min,
        bev.y_min,
        bev.resolution,
        out,
    )
    return torch.from_numpy(out)


def carry_pivot(
    score_pv: torch.Tensor,
    coverage_pv: torch.Tensor,
    pose_pv_cur: torch.Tensor,
    bev: BEVConfig,
    obstacles_pv: torch.Tensor | None = None,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor | None]:
    """Carry the pivot's BEV maps into the current body frame by the SE(2) odometry.

    Args:
        score_pv: (B, nx, ny) M_score,pv in [0, gamma], pivot body frame.
        coverage_pv: (nx, ny) or (B, nx, ny) bool pivot coverage.
        pose_pv_cur: (B, 3) current body pose in the pivot body frame.
        bev: the grid.
        obstacles_pv: optional (B, nx, ny) bool depth obstacle layer of the pivot frame.
    Returns:
        `(score (B, nx, ny), valid (B, nx, ny) bool, obstacles (B, nx, ny) bool or None)` in the
        current body frame; invalid cells (not covered by the pivot, or off its grid) read 0.
    """
    score, valid, obstacles, _ = _carry_pivot(score_pv, coverage_pv, pose_pv_cur, bev, obstacles_pv)
    return score, valid, obstacles


def _carry_pivot(
    score_pv: torch.Tensor,
    coverage_pv: torch.Tensor,
    pose_pv_cur: torch.Tensor,
    bev: BEVConfig,
    obstacles_pv: torch.Tensor | None = None,
    preference_pv: torch.Tensor | None = None,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor | None, torch.Tensor | None]:
    """`carry_pivot`, plus the carried preference (B, nx, ny) (1 off the pivot's grid) when
    `preference_pv` is given: every layer in one transport (nearest cells are copied, so a
    layer reads the same whichever others travel with it)."""
    check_shape(score_pv, "score_pv", 3, (bev.nx, bev.ny))
    check_finite(score_pv, "score_pv")
    b = score_pv.shape[0]
    chans = [score_pv.to(torch.float32), _expand_mask(coverage_pv, b, bev, "coverage_pv").to(torch.float32)]
    if obstacles_pv is not None:
        chans.append(_expand_mask(obstacles_pv, b, bev, "obstacles_pv").to(torch.float32))
    if preference_pv is not None:
        check_shape(preference_pv, "preference_pv", 3, (bev.nx, bev.ny))
        check_finite(preference_pv, "preference_pv")
        # Carry (pref - 1): cells off the pivot's grid pad with 0, i.e. preference 1.
        chans.append(preference_pv.to(torch.float32) - 1.0)
    out = transport_grid(torch.stack(chans, dim=1), pose_pv_cur, bev)
    valid = out[:, 1] > 0.5
    score = torch.where(valid, out[:, 0], torch.zeros_like(out[:, 0]))
    obstacles = out[:, 2] > 0.5 if obstacles_pv is not None else None
    preference = out[:, -1] + 1.0 if preference_pv is not None else None
    return score, valid, obstacles, preference


def merge_maps(
    score_pv: torch.Tensor, valid_pv: torch.Tensor, score_cur: torch.Tensor, coverage_cur: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Overwrite the carried pivot map with the current map inside the current coverage.

    All inputs (B, nx, ny) in the current body frame. Returns `(score, source)`: the merged
    M_score (current value where covered, else carried pivot value, else 0) and the
    `GridSource` code (uint8) of every cell.
    """
    cur = coverage_cur.to(torch.bool)
    pv = valid_pv.to(torch.bool) & ~cur
    score = torch.where(cur, score_cur.to(torch.float32), torch.where(pv, score_pv.to(torch.float32), 0.0))
    source = torch.full(score.shape, int(GridSource.UNKNOWN), dtype=torch.uint8)
    source = torch.where(pv, torch.tensor(int(GridSource.PIVOT), dtype=torch.uint8), source)
    source = torch.where(cur, torch.tensor(int(GridSource.CURRENT), dtype=torch.uint8), source)
    return score, source


@functools.lru_cache(maxsize=16)
def _disc_kernel(radius_cells: float) -> np.ndarray:
    """(2r + 1, 2r + 1) uint8 structuring element: 1 on the integer offsets (a, b) with
    a^2 + b^2 <= radius_cells^2 (r = floor(radius_cells)), read-only."""
    r = math.floor(radius_cells + 1e-9)
    widths = [math.floor(math.sqrt(max(radius_cells**2 - a * a, 0.0)) + 1e-9) for a in range(r + 1)]
    k = np.zeros((2 * r + 1, 2 * r + 1), np.uint8)
    for a in range(-r, r + 1):
        w = widths[abs(a)]
        k[a + r, r - w : r + w + 1] = 1
    k.setflags(write=False)
    return k


def dilate(mask: torch.Tensor, radius_cells: float) -> torch.Tensor:
    """Dilate boolean grids (B, nx, ny) by a Euclidean disc of `radius_cells` cells.

    A cell is set when some set cell's centre lies within `radius_cells` cell widths of its
    centre; cells beyond the grid's edge count as unset. Exact: a binary morphological
    dilation (OpenCV's, a few tens of microseconds on the default grid) with the disc of
    integer offsets as its structuring element.
    """
    check_shape(mask, "mask", 3)
    if radius_cells < 0 or not math.isfinite(radius_cells):
        raise ValueError(f"radius_cells must be finite and >= 0, got {radius_cells}")
    m = mask.to(torch.bool)
    if radius_cells < 1.0 or not bool(m.any()):
        return m.clone()
    kernel = _disc_kernel(float(radius_cells))
    src = m.numpy().astype(np.uint8)
    out = np.empty_like(src)
    for k in range(src.shape[0]):
        # borderValue 0: beyond the grid nothing is set (OpenCV's default border for dilation
        # is the same, stated here so the contract does not hang on a default).
        cv2.dilate(src[k], kernel, dst=out[k], borderType=cv2.BORDER_CONSTANT, borderValue=0)
    return torch.from_numpy(out.view(np.bool_))


def depth_obstacles(
    depth: torch.Tensor,
    acm: ACMapConfig,
    cfg: MPCConfig,
    *,
    shadows: bool = False,
    lifted: tuple[torch.Tensor, torch.Tensor] | None = None,
    exclude: torch.Tensor | None = None,
) -> torch.Tensor:
    """Depth-lifted obstacle layer (B, nx, ny) bool in the frame's body frame.

    Every `cfg.depth_stride`-th pixel is lifted with its metric depth (B, H, W) (z along the
    optical axis, as the simulator's depth buffer and Depth Anything V2's metric head give it)
    to a body-frame point through `acm.camera`; points with height in (`cfg.depth_min_height`,
    `cfg.depth_max_height`) within the BEV range are obstacle surfaces. Their cells are
    dilated by the robot half-width plus `cfg.depth_margin`, so the layer lives in robot-centre
    space like M^C's inflated holes. Non-finite or non-positive depth means no return and
    marks nothing.

    `shadows=True` takes the AC map core's conservative route instead (`rasterize_depth`):
    the ground behind each obstacle pixel along its ray is marked too, as M_score's
    ground-plane projection already shadows it. Several times slower (a ray march per pixel),
    so it suits the pivot frame, lifted once per judge answer, more than the per-step current
    frame.

    `lifted`: this depth's `lift_depth_strided` (the control step lifts the current frame once
    for this layer and `depth_ground`); ignored with `shadows`.

    `exclude`: optional (B, P) bool over the strided points of `lift_depth_strided`: points
    that mark nothing (`person_points`, the surfaces of tracked people, whom the MPC's people
    term handles instead). Not with `shadows`.
    """
    cam, bev = acm.camera, acm.bev
    check_shape(depth, "depth", 3, (cam.height, cam.width))
    stride, min_height, max_height = cfg.depth_stride, cfg.depth_min_height, cfg.depth_max_height
    inflate = acm.robot_half_width + cfg.depth_margin
    if shadows and exclude is not None:
        raise ValueError("depth_obstacles: exclude works on the strided points, not with shadows=True")
    if shadows:
        d = _valid_depth(depth)
        pts = lift_depth(d, cam)
        obstacle = (pts[..., 2] > min_height) & (pts[..., 2] < max_height)
        vals = torch.where(obstacle, 0.0, 1.0)
        grid, cov = rasterize_depth(vals, d, cam, bev, stride=stride, ground_tolerance=min_height)
        hit = cov & (grid < 0.5)
    else:
        pts, rng = lift_depth_strided(depth, acm, cfg) if lifted is None else lifted
        keep = (pts[..., 2] > min_height) & (pts[..., 2] < max_height) & (rng <= bev.max_range)
        if exclude is not None:
            if tuple(exclude.shape) != tuple(keep.shape) or exclude.dtype != torch.bool:
                raise ValueError(
                    f"exclude must be a bool tensor of shape {tuple(keep.shape)} (the strided points), "
                    f"got {exclude.dtype} {tuple(exclude.shape)}"
                )
            keep = keep & ~exclude
        hit = _mark_cells(pts, keep, bev)
    return dilate(hit, inflate / bev.resolution)


def person_points(
    pts: torch.Tensor,
    cam: CameraConfig,
    stride: int,
    boxes: torch.Tensor,
    centres: torch.Tensor,
    radius: float,
    *,
    min_height: float = 0.0,
) -> torch.Tensor:
    """(B, P) bool: the strided depth points that lie on a detected person.

    A point is a person's when its pixel lies inside one of the person's detection boxes
    (B, Q, 4) (u0, v0, u1, v1), its body-frame ground position lies within `radius` metres
    of that person's point (B, Q, 2) (the box's ground point, or the centre estimate), and
    it stands higher than `min_height` above the ground (the ground round their feet, which
    the box also shows, is not theirs). The box alone would take the wall behind someone
    too; the distance alone, a shelf beside them. `pts` (B, P, 3) are `lift_depth_strided`'s
    points of the same frame with its `stride`; rows of `boxes` with a non-finite centre are
    skipped.

    Used by `NavigatorConfig.soft_people` (a named departure from the paper's M^C for people,
    see there): those points leave the depth obstacle layer.
    """
    check_shape(pts, "pts", 3, (None, 3))
    check_shape(boxes, "boxes", 3, (None, 4))
    check_shape(centres, "centres", 3, (boxes.shape[1], 2))
    b = pts.shape[0]
    if boxes.shape[0] != b or centres.shape[0] != b:
        raise ValueError(f"boxes and centres need batch {b}, got {boxes.shape[0]} and {centres.shape[0]}")
    if not (math.isfinite(radius) and radius > 0):
        raise ValueError(f"radius must be a finite distance > 0 m, got {radius}")
    uv = _strided_uv(cam, stride)
    if uv.shape[0] != pts.shape[1]:
        raise ValueError(f"pts has {pts.shape[1]} points, the camera at stride {stride} gives {uv.shape[0]}")
    out = torch.zeros(pts.shape[:2], dtype=torch.bool)
    if boxes.shape[1] == 0:
        return out
    bx, cx = boxes.to(torch.float32), centres.to(torch.float32)
    above = pts[..., 2] > min_height
    for bi in range(b):
        for q in range(bx.shape[1]):
            if not bool(torch.isfinite(cx[bi, q]).all()):
                continue
            u0, v0, u1, v1 = bx[bi, q].tolist()
            inside = (uv[:, 0] >= u0) & (uv[:, 0] <= u1) & (uv[:, 1] >= v0) & (uv[:, 1] <= v1)
            near = torch.linalg.norm(pts[bi, :, :2].to(torch.float32) - cx[bi, q], dim=-1) < radius
            out[bi] |= inside & near & above[bi]
    return out


def person_cells(mine: torch.Tensor, acm: ACMapConfig, stride: int) -> torch.Tensor:
    """(B, nx, ny) bool: the BEV cells whose ground-plane projection (Eq. 5's BEV(.),
    `rasterize_ground`) reads a pixel on a person.

    `mine` (B, P) marks the strided depth points on people (`person_points` at `stride`);
    each marks its stride x stride block of pixels. A map's value at these cells is the
    person's body seen as if it were ground (the image-space terrain of a pixel no surface
    label covers, 0), so under `NavigatorConfig.soft_people` they leave the current and the
    pivot map's coverage: the ground a person hides is the carried pivot's, or unknown, not
    blocked.
    """
    cam = acm.camera
    hs, ws = -(-cam.height // stride), -(-cam.width // stride)
    check_shape(mine, "mine", 2, (hs * ws,))
    if mine.dtype != torch.bool:
        raise ValueError(f"mine must be bool, got {mine.dtype}")
    img = mine.reshape(-1, hs, ws).repeat_interleave(stride, 1).repeat_interleave(stride, 2)
    vals, cov = rasterize_ground(img[:, : cam.height, : cam.width].to(torch.float32), cam, acm.bev)
    return (vals > 0) & cov


def _valid_depth(depth: torch.Tensor) -> torch.Tensor:
    """float32 depth with non-finite or non-positive pixels (no return) pushed to _FAR_DEPTH."""
    d = depth.to(torch.float32)
    return torch.where(torch.isfinite(d) & (d > 0), d, torch.full_like(d, _FAR_DEPTH))


@functools.lru_cache(maxsize=8)
def _strided_uv(cam: CameraConfig, stride: int) -> torch.Tensor:
    """(P, 2) pixel centres (u, v) of every `stride`-th pixel, in `lift_depth_strided`'s order
    (its rays, `_strided_rays`, are built from these)."""
    return pixel_centres(cam, torch.float32)[::stride, ::stride].reshape(-1, 2)


@functools.lru_cache(maxsize=8)
def _strided_rays(cam: CameraConfig, stride: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Body-frame rays (h, w, 3) of every `stride`-th pixel (z = 1 along the optical axis),
    the camera's body-frame position (3,) and its mount (x, 0) (2,), float32, cached per camera."""
    rot, trans = camera_rotation(cam)
    hs, ws = -(-cam.height // stride), -(-cam.width // stride)
    uv = _strided_uv(cam, stride).reshape(hs, ws, 2)
    ray = torch.stack([(uv[..., 0] - cam.cx) / cam.fx, (uv[..., 1] - cam.cy) / cam.fy], -1)
    ray = torch.cat([ray, torch.ones_like(ray[..., :1])], -1) @ rot.to(torch.float32).T
    return ray, trans.to(torch.float32), torch.tensor([cam.mount_x, 0.0])


def lift_depth_strided(
    depth: torch.Tensor, acm: ACMapConfig, cfg: MPCConfig
) -> tuple[torch.Tensor, torch.Tensor]:
    """Body-frame points (B, P, 3) of every `cfg.depth_stride`-th pixel of metric depth
    (B, H, W) and their horizontal range from the camera (B, P), invalid pixels pushed far
    away: what `depth_obstacles` and `depth_ground` read (lift once, pass it to both as
    `lifted`). Lifts only the strided pixels (`lift_depth` would lift all)."""
    cam = acm.camera
    check_shape(depth, "depth", 3, (cam.height, cam.width))
    d = _valid_depth(depth)
    stride = cfg.depth_stride
    ray, trans, mount = _strided_rays(cam, stride)
    pts = (d[:, ::stride, ::stride, None] * ray + trans).reshape(d.shape[0], -1, 3)
    rng = torch.linalg.norm(pts[..., :2] - mount, dim=-1)
    return pts, rng


def _mark_cells(pts: torch.Tensor, keep: torch.Tensor, bev: BEVConfig) -> torch.Tensor:
    """(B, nx, ny) bool: the cells holding at least one kept point (B, P, 3)."""
    hit = np.empty((pts.shape[0], bev.nx, bev.ny), np.bool_)
    mark_cells(
        np.ascontiguousarray(pts.to(torch.float32).numpy()),
        np.ascontiguousarray(keep.numpy()),
        bev.x_min,
        bev.y_min,
        bev.resolution,
        hit,
    )
    return torch.from_numpy(hit)


def depth_ground(
    depth: torch.Tensor,
    acm: ACMapConfig,
    cfg: MPCConfig,
    *,
    lifted: tuple[torch.Tensor, torch.Tensor] | None = None,
) -> torch.Tensor:
    """(B, nx, ny) bool: cells where a depth pixel (every `cfg.depth_stride`-th) meets the
    ground (height within +-`cfg.depth_min_height` of z = 0) within the BEV range.

    The ground the camera really sees, unlike the AC map's coverage (which counts the
    conservative shadow behind obstacles as covered): what the route memory
    (`recast_policy.planning.route`) may record as observed. Not dilated. `lifted`: this
    depth's `lift_depth_strided`, as for `depth_obstacles`.
    """
    cam, bev = acm.camera, acm.bev
    check_shape(depth, "depth", 3, (cam.height, cam.width))
    pts, rng = lift_depth_strided(depth, acm, cfg) if lifted is None else lifted
    return _mark_cells(pts, (pts[..., 2].abs() <= cfg.depth_min_height) & (rng <= bev.max_range), bev)


@dataclass(frozen=True)
class CostGrid:
    """The MPC's cost grid in the current body frame (B, nx, ny); the planner uses B = 1.

    Attributes:
        score: merged M_score: M_score,cur in [0, 1] inside the current coverage, the carried
            M_score,pv in [0, gamma] where only the pivot saw the ground, 0 elsewhere and on
            depth obstacles.
        source: `GridSource` code (uint8) per cell.
        blocked: hard-forbidden cells: a current cell below the hard threshold (tau), a
            pivot-only cell below the pivot threshold, or a depth obstacle.
        score_cur: (B, nx, ny) M_score,cur as given, for the safety veto.
        coverage_cur: (B, nx, ny) bool current coverage, for the veto.
        bev: the grid.
        gamma: the gap boost; cell cost is 1 - clamp(score / gamma, 0, 1).
        margin: (B, nx, ny) bool cells within `MPCConfig.semantic_margin` of a map-blocked
            cell, not blocked themselves; the footprint's centre may not enter them. None: no
            margin.
        escapable: (B, nx, ny) bool blocked cells that a depth obstacle alone blocks (not the
            map's score, the route memory or a keep-away zone): the ground a disc that starts
            on it may leave under the escape rule (`MPCConfig.escape_slack`). None: none.
        zone_only: (B, nx, ny) bool blocked cells that a keep-away zone alone blocks
            (`with_zones`: no obstacle, map hole or remembered block under them): a rotation
            in place that nothing else refuses may sweep them (`TrainingFreePlanner`'s
            rotation rule). None: none.
        zone_discs: body-frame (Z, 2) centres and (Z,) radii of the keep-away zones'
            discs as remembered, before `with_zones` shrinks them round the robot's own
            footprint: how deep a disc centre stands inside a zone (`zone_depth`), which the
            rotation rule reads to keep a turn on the spot within `MPCConfig.zone_turn_depth`
            of a zone's edge. None: no zones.
    """

    score: torch.Tensor
    source: torch.Tensor
    blocked: torch.Tensor
    score_cur: torch.Tensor
    coverage_cur: torch.Tensor
    bev: BEVConfig
    gamma: float
    margin: torch.Tensor | None = None
    escapable: torch.Tensor | None = None
    zone_only: torch.Tensor | None = None
    zone_discs: tuple[torch.Tensor, torch.Tensor] | None = None

    @property
    def known(self) -> torch.Tensor:
        """(B, nx, ny) bool: covered by the current or the carried pivot map."""
        return self.source != int(GridSource.UNKNOWN)

    def cell_cost(self, unknown_cost: float) -> torch.Tensor:
        """(B, nx, ny) cost in [0, 1]: 1 - clamp(score / gamma, 0, 1) on known cells,
        `unknown_cost` on unknown ones, 1 on blocked ones."""
        c = 1.0 - (self.score / self.gamma).clamp(0.0, 1.0)
        c = torch.where(self.known, c, torch.full_like(c, unknown_cost))
        return torch.where(self.blocked, torch.ones_like(c), c)


def build_cost_grid(
    score_cur: torch.Tensor,
    coverage_cur: torch.Tensor,
    acmap: ACMapConfig,
    cfg: MPCConfig,
    *,
    score_pv: torch.Tensor | None = None,
    coverage_pv: torch.Tensor | None = None,
    pose_pv_cur: torch.Tensor | None = None,
    obstacles_cur: torch.Tensor | None = None,
    obstacles_pv: torch.Tensor | None = None,
    preference_pv: torch.Tensor | None = None,
    margin_exclude: torch.Tensor | None = None,
    unblock: torch.Tensor | None = None,
) -> CostGrid:
    """Build the MPC grid of DESIGN.md from the current map and (optionally) the pivot map.

    Args:
        score_cur: (B, nx, ny) M_score,cur in [0, 1] (current body frame).
        coverage_cur: (nx, ny) or (B, nx, ny) bool current coverage.
        acmap: map configuration (BEV grid, gamma, the veto's tau).
        cfg: planner configuration (hard thresholds).
        score_pv, coverage_pv, pose_pv_cur: the pivot's M_score,pv (B, nx, ny) in [0, gamma],
            its coverage and the current pose in the pivot frame (B, 3); all three or none.
        obstacles_cur: optional (B, nx, ny) bool `depth_obstacles` of the current frame.
        obstacles_pv: optional (B, nx, ny) bool `depth_obstacles` of the pivot frame (pivot
            body frame; carried with the pivot map, needs the pivot arguments).
        preference_pv: optional (B, nx, ny) the pivot's preference BEV(M^H) * BEV(M^P) in
            [0, gamma] (1 where the pivot has no opinion), pivot body frame. Carried by the
            odometry and multiplied onto the grid's score where the current map (M^T, M^C only)
            replaced the pivot map, so the judge's heading and gap preferences survive inside
            the current view; the pivot-only cells hold them already in `score_pv`. It shapes
            the cost only: `blocked` comes from M^T and M^C alone, so a disliked heading is
            never a wall.
        margin_exclude: optional (B, nx, ny) bool cells whose blocking earns no margin
            (`MPCConfig.semantic_margin`; the runtime passes the ground round detected
            objects, so the margin rings forbidden terrain, not object holes).
        unblock: optional (B, nx, ny) gap boost BEV(M^P) in [1, gamma] (1 outside every
            corridor), current body frame (the runtime carries the pivot's): a current cell is
            blocked when score_cur * unblock falls below the threshold, so a pair's corridor
            reopens the passage its M^C halos close (the paper's M^P "restoring narrow
            passages that M^C would otherwise close"; a named addition: Eq. 5's
            M_score,cur has no M^P). Cells M^C or M^T zeroes stay blocked; the score is
            unchanged.
    """
    bev = acmap.bev
    check_shape(score_cur, "score_cur", 3, (bev.nx, bev.ny))
    check_finite(score_cur, "score_cur")
    b = score_cur.shape[0]
    cov_cur = _expand_mask(coverage_cur, b, bev, "coverage_cur")
    pivot_args = (score_pv, coverage_pv, pose_pv_cur)
    if any(a is None for a in pivot_args) and not all(a is None for a in pivot_args):
        raise ValueError("score_pv, coverage_pv and pose_pv_cur must be given together")
    if obstacles_pv is not None and score_pv is None:
        raise ValueError("obstacles_pv needs the pivot map (score_pv, coverage_pv, pose_pv_cur)")
    if preference_pv is not None and score_pv is None:
        raise ValueError("preference_pv needs the pivot map (score_pv, coverage_pv, pose_pv_cur)")
    obst_pv = carried = None
    if score_pv is not None:
        if score_pv.shape[0] != b:
            raise ValueError(f"score_pv batch {score_pv.shape[0]} != score_cur batch {b}")
        pv, valid_pv, obst_pv, carried = _carry_pivot(
            score_pv, coverage_pv, pose_pv_cur, bev, obstacles_pv, preference_pv
        )
    else:
        pv = torch.zeros_like(score_cur, dtype=torch.float32)
        valid_pv = torch.zeros_like(cov_cur)
    score, source = merge_maps(pv, valid_pv, score_cur, cov_cur)

    thr_cur = acmap.selection.tau if cfg.hard_threshold is None else cfg.hard_threshold
    blocking = score
    if unblock is not None:
        check_shape(unblock, "unblock", 3, (bev.nx, bev.ny))
        check_finite(unblock, "unblock")
        if bool((unblock < 1.0).any()):
            raise ValueError("unblock is a gap boost: every value must be >= 1")
        blocking = score * unblock.to(torch.float32)
    blocked = (source == int(GridSource.CURRENT)) & (blocking < thr_cur)
    blocked |= (source == int(GridSource.PIVOT)) & (score < cfg.pivot_hard_threshold)
    margin = None
    if cfg.semantic_margin > 0:
        source_cells = blocked
        if margin_exclude is not None:
            source_cells = blocked & ~_expand_mask(margin_exclude, b, bev, "margin_exclude")
        margin = dilate(source_cells, cfg.semantic_margin / bev.resolution)
    depth_hit = torch.zeros_like(blocked)
    if obstacles_cur is not None:
        depth_hit |= _expand_mask(obstacles_cur, b, bev, "obstacles_cur")
    if obst_pv is not None:
        depth_hit |= obst_pv & ~cov_cur  # the current frame refreshes where things are
    escapable = depth_hit & ~blocked
    blocked |= depth_hit
    score = torch.where(depth_hit, torch.zeros_like(score), score)
    if carried is not None:
        # The pivot's preference, carried with its map, where the current map (M^T, M^C only)
        # replaced the pivot's: the pivot's own cells hold it already in M_score,pv (Eq. 5), and
        # a second factor there would square it (before session 56 it did).
        current = source == int(GridSource.CURRENT)
        score = torch.where(current, (score * carried).clamp(0.0, acmap.gamma), score)
    if logger.isEnabledFor(logging.DEBUG):
        logger.debug(
            "cost grid: %.1f%% current, %.1f%% pivot-only, %.1f%% blocked",
            100 * float((source == int(GridSource.CURRENT)).float().mean()),
            100 * float((source == int(GridSource.PIVOT)).float().mean()),
            100 * float(blocked.float().mean()),
        )
    if margin is not None:
        margin &= ~blocked
    return CostGrid(
        score, source, blocked, score_cur.to(torch.float32), cov_cur, bev, acmap.gamma, margin, escapable
    )


MEMORY_MODES = ("all", "blocked", "near", "clear")


def select_memory(
    state: torch.Tensor,
    score: torch.Tensor,
    mode: str,
    bev: BEVConfig,
    *,
    near_radius: float = 1.0,
    clear_score: float = 0.8,
) -> torch.Tensor:
    """Which remembered cells (`RouteMemory.body_layers`: 0 unknown, 1 free, 2 blocked) may
    fill the grid (`with_memory`); the others become unknown (0).

    "all": every one; "blocked": the blocked cells only (remembered walls and forbidden ground
    beside and behind the view, none of the remembered free ground); "near": the blocked cells
    within `near_radius` m of the robot's centre (the strip beside the footprint that the
    forward camera never sees while it drives past a door jamb); "clear": the blocked cells
    and the free ones remembered with score >= `clear_score` (a 0.2 m memory cell that is
    partly forbidden ground keeps the mean of its fine cells' scores and may be free)."""
    check_shape(state, "state", 2, (bev.nx, bev.ny))
    check_shape(score, "score", 2, (bev.nx, bev.ny))
    if mode not in MEMORY_MODES:
        raise ValueError(f"select_memory: mode must be one of {MEMORY_MODES}, got {mode!r}")
    if not (near_radius >= 0 and 0.0 <= clear_score <= 1.0):
        raise ValueError(
            "select_memory: need near_radius >= 0 and clear_score in [0, 1], "
            f"got {near_radius}, {clear_score}"
        )
    unknown = torch.zeros_like(state)
    if mode == "all":
        return state
    if mode == "blocked":
        return torch.where(state == 2, state, unknown)
    if mode == "near":
        near = torch.linalg.norm(bev_cell_centres(bev, torch.float32), dim=-1) <= near_radius
        return torch.where((state == 2) & near, state, unknown)
    return torch.where((state == 2) | ((state == 1) & (score >= clear_score)), state, unknown)


def with_memory(
    grid: CostGrid,
    state: torch.Tensor,
    score: torch.Tensor,
    *,
    keep_clear: torch.Tensor | None = None,
) -> CostGrid:
    """Fill the grid's unknown cells from the route memory (`RouteMemory.body_layers`).

    Cells neither the current nor the pivot map covers take the remembered state: free ones
    become known with their remembered M_score,cur (source MEMORY), blocked ones blocked. Cells
    either map covers are untouched, so what the cameras see now always wins. `keep_clear`
    (nx, ny) bool marks cells where a remembered block is ignored (the robot's own footprint:
    the memory's coarse cells may claim the ground it stands on beside a wall).
    """
    bev = grid.bev
    check_shape(state, "state", 2, (bev.nx, bev.ny))
    check_shape(score, "score", 2, (bev.nx, bev.ny))
    unknown = grid.source[0] == int(GridSource.UNKNOWN)
    free = unknown & (state == 1)
    block = unknown & (state == 2)
    if keep_clear is not None:
        block &= ~keep_clear.to(torch.bool)
    source = torch.where(
        free | block, torch.tensor(int(GridSource.ROUTE_MEMORY), dtype=torch.uint8), grid.source[0]
    )
    new_score = torch.where(free, score.to(torch.float32).clamp(0.0, 1.0), grid.score[0])
    return _with_blocks(grid, new_score, source, block)


def _with_blocks(grid: CostGrid, score: torch.Tensor, source: torch.Tensor, block: torch.Tensor) -> CostGrid:
    """`grid` with (nx, ny) `score` and `source`, and the (nx, ny) bool cells `block` blocked
    (score 0), neither escapable nor zone-only any more."""
    return dataclasses.replace(
        grid,
        score=torch.where(block, torch.zeros_like(score), score)[None],
        source=source[None],
        blocked=(grid.blocked[0] | block)[None],
        escapable=None if grid.escapable is None else grid.escapable & ~block[None],
        zone_only=None if grid.zone_only is None else grid.zone_only & ~block[None],
    )


def with_margin(grid: CostGrid, source: torch.Tensor, radius: float) -> CostGrid:
    """`grid` with the cells within `radius` metres of the (nx, ny) bool `source` cells added to
    its margin (`CostGrid.margin`, which the MPC reads as `MPCConfig.semantic_margin`'s: a
    rollout centre on one is infeasible, except within `MPCConfig.semantic_margin_free` of a
    start that is itself a margin cell). Blocked cells are never margin cells. The runtime
    passes the ground the ground memory holds as judged forbidden
    (`NavigatorConfig.forbidden_margin`), so the margin rings forbidden surfaces only, not
    walls, object holes or unnamed ground. With no source cell, `grid` itself (no empty
    margin channel for the planner to read at every footprint sample)."""
    bev = grid.bev
    check_shape(source, "source", 2, (bev.nx, bev.ny))
    if not (math.isfinite(radius) and radius >= 0.0):
        raise ValueError(f"radius must be a finite distance >= 0 m, got {radius}")
    if not bool(source.any()):
        return grid
    ring = dilate(source.to(torch.bool)[None], radius / bev.resolution)
    if grid.margin is not None:
        ring = ring | grid.margin
    return dataclasses.replace(grid, margin=ring & ~grid.blocked)


def with_ground_memory(
    grid: CostGrid, forbidden: torch.Tensor, *, keep_clear: torch.Tensor | None = None
) -> CostGrid:
    """Block the cells `GroundMemory.body_mask` remembers as judged-forbidden ground, (nx, ny)
    bool, wherever the current map does not cover them (a carried pivot cell or an unknown
    one; what the current frame sees always wins). `keep_clear` (nx, ny) bool: cells never
    blocked this way (the robot's own footprint, so a robot standing on remembered ground is
    not walled in). Blocked cells score 0; unknown ones become MEMORY cells."""
    bev = grid.bev
    check_shape(forbidden, "forbidden", 2, (bev.nx, bev.ny))
    block = forbidden.to(torch.bool) & (grid.source[0] != int(GridSource.CURRENT))
    if keep_clear is not None:
        block &= ~keep_clear.to(torch.bool)
    if not bool(block.any()):
        return grid
    unknown = grid.source[0] == int(GridSource.UNKNOWN)
    source = torch.where(
        block & unknown, torch.tensor(int(GridSource.MEMORY), dtype=torch.uint8), grid.source[0]
    )
    return _with_blocks(grid, grid.score[0], source, block)


def escapable_near(grid: CostGrid, points: torch.Tensor, radius: float) -> CostGrid:
    """`grid` whose escapable cells (`CostGrid.escapable`, the escape rule of
    `MPCConfig.escape_slack`) are only those whose centre lies within `radius` m of one of the
    body-frame `points` (P, 2): with the points people's positions, the depth cells round a
    person (their own blob, and whatever else lies that close to them) may be left that way,
    a wall or a shelf away from everyone may not (`NavigatorConfig.escape_people`). No point:
    no escapable cell. A grid with no escapable cells is returned as it is."""
    if grid.escapable is None:
        return grid
    pts = torch.as_tensor(points, dtype=torch.float32)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"points must be (P, 2) body-frame (x, y), got shape {tuple(pts.shape)}")
    check_finite(pts, "points")
    if not (math.isfinite(radius) and radius >= 0):
        raise ValueError(f"radius must be a finite distance >= 0 m, got {radius}")
    if not len(pts):
        return dataclasses.replace(grid, escapable=torch.zeros_like(grid.escapable))
    cells = bev_cell_centres(grid.bev)  # (nx, ny, 2)
    d2 = ((cells[:, :, None, :] - pts[None, None]) ** 2).sum(-1).amin(-1)  # (nx, ny)
    return dataclasses.replace(grid, escapable=grid.escapable & (d2 <= radius * radius)[None])


def with_zones(
    grid: CostGrid,
    centres: torch.Tensor,
    radii: torch.Tensor,
    *,
    footprint: torch.Tensor | None = None,
    clearance: float = 0.05,
) -> CostGrid:
    """Block the cells within `radii` (Z,) of body-frame zone `centres` (Z, 2), metres.

    The navigator's keep-away memory (`NavigatorConfig.keep_away_memory`, a named addition):
    a keep-away object's hole core, remembered in the world frame, stays forbidden after the
    object leaves the camera's view (the current map no longer holds its hole, and the cells
    beside the robot are unknown, so the MPC would otherwise cut the corner past it). The MPC
    checks its footprint disc centres against blocked cells, so a zone is shrunk only where it
    would cover one of the robot's own disc centres now (`footprint` (F, 2), body frame;
    default the body origin), to `clearance` inside the nearest: a robot that found itself in
    a zone's edge may drive out of it but no farther in.
    """
    bev = grid.bev
    c = torch.as_tensor(centres, dtype=torch.float32).reshape(-1, 2)
    r = torch.as_tensor(radii, dtype=torch.float32).reshape(-1)
    if c.shape[0] != r.shape[0]:
        raise ValueError(f"centres {tuple(c.shape)} and radii {tuple(r.shape)} disagree in length")
    check_finite(c, "zone centres")
    check_finite(r, "zone radii")
    if c.shape[0] == 0:
        return grid
    discs = (
        (c, r)
        if grid.zone_discs is None
        else (
            torch.cat([grid.zone_discs[0], c]),
            torch.cat([grid.zone_discs[1], r]),
        )
    )
    fp = (
        torch.zeros(1, 2)
        if footprint is None
        else torch.as_tensor(footprint, dtype=torch.float32).reshape(-1, 2)
    )
    own = torch.linalg.norm(c[:, None, :] - fp[None], dim=-1).amin(1)  # (Z,) nearest disc centre
    r = torch.minimum(r, own - clearance)
    cells = bev_cell_centres(bev)  # (nx, ny, 2)
    inside = torch.zeros(cells.shape[:2], dtype=torch.bool)
    # Each disc touches only the cells of its bounding window (a surface zone has many).
    lo_i = ((c[:, 0] - r - bev.x_min) / bev.resolution).floor().clamp(0, bev.nx).long().tolist()
    hi_i = ((c[:, 0] + r - bev.x_min) / bev.resolution).ceil().clamp(0, bev.nx).long().tolist()
    lo_j = ((c[:, 1] - r - bev.y_min) / bev.resolution).floor().clamp(0, bev.ny).long().tolist()
    hi_j = ((c[:, 1] + r - bev.y_min) / bev.resolution).ceil().clamp(0, bev.ny).long().tolist()
    for z in range(c.shape[0]):
        if hi_i[z] <= lo_i[z] or hi_j[z] <= lo_j[z] or float(r[z]) <= 0:
            continue
        win = cells[lo_i[z] : hi_i[z], lo_j[z] : hi_j[z]]
        inside[lo_i[z] : hi_i[z], lo_j[z] : hi_j[z]] |= torch.linalg.norm(win - c[z], dim=-1) <= r[z]
    only = inside & ~grid.blocked[0]
    return dataclasses.replace(
        grid,
        score=torch.where(inside, torch.zeros_like(grid.score[0]), grid.score[0])[None],
        blocked=(grid.blocked[0] | inside)[None],
        escapable=None if grid.escapable is None else grid.escapable & ~inside[None],
        zone_only=(only if grid.zone_only is None else grid.zone_only[0] | only)[None],
        zone_discs=discs,
    )


def zone_depth(grid: CostGrid, points: torch.Tensor) -> torch.Tensor:
    """(...,) metres by which body-frame `points` (..., 2) lie inside the deepest keep-away
    zone disc of `grid.zone_discs` (radius minus distance to its centre; <= 0 outside every
    zone, -inf without zones)."""
    pts = torch.as_tensor(points, dtype=torch.float32)
    if grid.zone_discs is None or grid.zone_discs[0].shape[0] == 0:
        return torch.full(pts.shape[:-1], -math.inf)
    c, r = grid.zone_discs
    d = torch.linalg.norm(pts[..., None, :] - c, dim=-1)  # (..., Z)
    return (r - d).amax(-1)
