"""Synthetic worlds for the planner tests: analytic M_score maps and a closed-loop simulation.

A world is a list of obstacle discs (x, y, r) in world coordinates. Its M_score is built as
the AC map core builds M^C: score 0 on a flat core of radius r + robot half-width, a Gaussian
skirt outside, 1 elsewhere; the current map is that score inside the camera's ground coverage
at the robot's pose. The simulation moves the robot with `envs.robot.step_robot` (the base
every method runs on), whose footprint is blocked by the same discs, so a collision shows as
`in_contact`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import torch

from envs.geometry import Footprints
from envs.robot import RobotLimits, RobotState, step_robot
from recast_policy.acmap import ACMapConfig, bev_cell_centres, ground_coverage, pixel_centres
from recast_policy.acmap.camera import camera_rotation
from recast_policy.geometry import se2_apply, se2_compose, se2_inverse
from recast_policy.planning import (
    MPCConfig,
    Plan,
    PlanStatus,
    TrainingFreePlanner,
    WaypointController,
    build_cost_grid,
    depth_obstacles,
)

ACM = ACMapConfig.preset("sim")
BEV = ACM.bev
COV = ground_coverage(ACM.camera, BEV)
CELLS = bev_cell_centres(BEV)
CFG = MPCConfig()


def disc_score(
    xy: torch.Tensor, discs: list[tuple[float, float, float]], skirt: float = 0.15
) -> torch.Tensor:
    """M_score at world points (..., 2): 0 on each inflated core, Gaussian skirt, 1 elsewhere."""
    out = torch.ones(xy.shape[:-1])
    for x, y, r in discs:
        core = r + ACM.robot_half_width
        excess = (torch.linalg.norm(xy - torch.tensor([x, y]), dim=-1) - core).clamp_min(0.0)
        out = torch.minimum(out, 1.0 - torch.exp(-0.5 * (excess / skirt) ** 2))
    return out


def cells_in_world(pose: tuple[float, float, float]) -> torch.Tensor:
    """(nx, ny, 2) world coordinates of the BEV cells of a robot at world pose (x, y, yaw)."""
    return se2_apply(torch.tensor(pose, dtype=torch.float32), CELLS.reshape(-1, 2)).reshape(CELLS.shape)


def current_grid(score_fn, pose=(0.0, 0.0, 0.0), cfg: MPCConfig = CFG, **kw):
    """Cost grid of a robot at `pose` whose current map is score_fn(world xy) on its coverage."""
    score = score_fn(cells_in_world(pose)) * COV
    return build_cost_grid(score[None], COV, ACM, cfg, **kw)


def render_depth(
    discs_body: list[tuple[float, float, float]], height: float = 1.0, far: float = 100.0
) -> torch.Tensor:
    """(1, H, W) metric depth (along the optical axis) of a flat ground with vertical cylinders
    (x, y, r) of `height` in the body frame, ray-cast through the pinhole camera of ACM."""
    cam = ACM.camera
    rot, trans = camera_rotation(cam)
    uv = pixel_centres(cam, torch.float64)
    d_cam = torch.stack(
        [(uv[..., 0] - cam.cx) / cam.fx, (uv[..., 1] - cam.cy) / cam.fy, torch.ones_like(uv[..., 0])], -1
    )
    d = d_cam @ rot.T  # body-frame ray directions; parameter t along them is the depth
    t_best = torch.where(
        d[..., 2] < -1e-9, -trans[2] / d[..., 2].clamp(max=-1e-9), torch.full_like(d[..., 0], far)
    )
    for cx, cy, r in discs_body:
        ox, oy = trans[0] - cx, trans[1] - cy
        a = d[..., 0] ** 2 + d[..., 1] ** 2
        b = 2 * (ox * d[..., 0] + oy * d[..., 1])
        c = ox**2 + oy**2 - r**2
        disc = b * b - 4 * a * c
        t = (-b - torch.sqrt(disc.clamp_min(0.0))) / (2 * a.clamp_min(1e-12))
        z = trans[2] + t * d[..., 2]
        hit = (disc >= 0) & (t > 0) & (z >= 0) & (z <= height)
        t_best = torch.where(hit & (t < t_best), t, t_best)
    return t_best.clamp(max=far).to(torch.float32)[None]


def depth_layer(discs: list[tuple[float, float, float]], pose: tuple[float, float, float], cfg=CFG):
    """`depth_obstacles` of the rendered depth of world discs seen from world `pose`."""
    inv = se2_inverse(torch.tensor(pose, dtype=torch.float32))
    body = []
    for x, y, r in discs:
        bx, by = se2_apply(inv, torch.tensor([[x, y]], dtype=torch.float32))[0].tolist()
        body.append((bx, by, r))
    return depth_obstacles(render_depth(body), ACM, cfg)


def body_goal(pose: tuple[float, float, float], goal_world: tuple[float, float]) -> torch.Tensor:
    """World goal in the body frame of `pose`."""
    inv = se2_inverse(torch.tensor(pose, dtype=torch.float32))
    return se2_apply(inv, torch.tensor([goal_world], dtype=torch.float32))[0]


def relative(a: tuple[float, float, float], b: tuple[float, float, float]) -> torch.Tensor:
    """(3,) pose b expressed in the frame of pose a (both world poses)."""
    return se2_compose(
        se2_inverse(torch.tensor(a, dtype=torch.float32)), torch.tensor(b, dtype=torch.float32)
    )


def footprints(discs: list[tuple[float, float, float]]) -> Footprints:
    return Footprints(np.zeros((0, 5)), np.array(discs, dtype=np.float64).reshape(-1, 3))


@dataclass
class SimResult:
    poses: list[tuple[float, float, float]] = field(default_factory=list)
    commands: list[tuple[float, float]] = field(default_factory=list)
    statuses: list[PlanStatus] = field(default_factory=list)
    plans: list[Plan] = field(default_factory=list)
    contact: bool = False


def simulate(
    discs: list[tuple[float, float, float]],
    goal_world: tuple[float, float],
    *,
    start: tuple[float, float, float] = (0.0, 0.0, 0.0),
    seconds: float = 15.0,
    cfg: MPCConfig = CFG,
    score_fn=None,
    pivot_every: int = 3,
    depth: bool = True,
) -> SimResult:
    """Closed loop: plan every Delta on the current map at the robot's pose, track at 10 Hz.

    Every `pivot_every` Delta (0: never) the current map becomes the pivot, carried by the
    odometry until the next one, as the runtime's pivot (a judge answer every few Delta).
    With `depth`, both frames also get the depth obstacle layer of the rendered depth.
    """
    score_fn = score_fn or (lambda xy: disc_score(xy, discs))
    planner, ctrl = TrainingFreePlanner(cfg, ACM), WaypointController(cfg)
    pivot_pose, pivot_score, pivot_depth = None, None, None
    fp = footprints(discs)
    lim = RobotLimits()
    state = RobotState(*start)
    res = SimResult(poses=[start])
    per = round(cfg.delta / cfg.control_dt)
    plan, plan_pose = None, start
    for step in range(round(seconds / cfg.control_dt)):
        pose = (state.x, state.y, state.yaw)
        if step % per == 0:
            kw = {}
            if pivot_every and step % (per * pivot_every) == 0:
                pivot_pose, pivot_score = pose, (score_fn(cells_in_world(pose)) * COV)[None]
                pivot_depth = depth_layer(discs, pose, cfg) if depth else None
            if pivot_pose is not None:
                kw = dict(score_pv=pivot_score, coverage_pv=COV, pose_pv_cur=relative(pivot_pose, pose)[None])
                kw["obstacles_pv"] = pivot_depth
            if depth:
                kw["obstacles_cur"] = depth_layer(discs, pose, cfg)
            grid = current_grid(score_fn, pose, cfg, **kw)
            plan = planner.plan(grid, body_goal(pose, goal_world), state.v, state.w)
            plan_pose = pose
            res.statuses.append(plan.status)
            res.plans.append(plan)
        v, w = ctrl.command(plan, relative(plan_pose, pose), (step % per) * cfg.control_dt, state.v, state.w)
        res.commands.append((v, w))
        state = step_robot(state, v, w, cfg.control_dt, lim, fp)
        res.contact |= state.in_contact
        res.poses.append((state.x, state.y, state.yaw))
    return res


def min_clearance(poses, discs) -> float:
    """Smallest distance from a footprint disc centre (offsets -0.2, 0, 0.2) to a disc's edge."""
    best = math.inf
    for x, y, yaw in poses:
        for off in (-0.2, 0.0, 0.2):
            px, py = x + off * math.cos(yaw), y + off * math.sin(yaw)
            for cx, cy, r in discs:
                best = min(best, math.hypot(px - cx, py - cy) - r)
    return best
