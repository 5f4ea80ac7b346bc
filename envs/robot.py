"""The robot's base: a unicycle moved kinematically under (v, omega) with limits, blocked by
obstacles.

The Vision60 quadruped's base is moved kinematically (standing in for its low-level
locomotion controller). Its footprint is three discs along the body axis (a 0.9 x 0.5 m
capsule). A move that would overlap an obstacle is cut at the last free fraction, so the
robot stays in contact instead of passing through.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from envs.geometry import Footprints

__all__ = ["RobotLimits", "RobotState", "footprint_centres", "free_pose", "step_robot"]

FOOTPRINT_OFFSETS = np.array([-0.2, 0.0, 0.2])
FOOTPRINT_RADIUS = 0.25
HALF_WIDTH = FOOTPRINT_RADIUS


@dataclass(frozen=True)
class RobotLimits:
    """Velocity and acceleration limits every method runs under."""

    v_min: float = -0.3
    v_max: float = 1.0
    w_max: float = 1.0
    a_max: float = 1.5
    """Linear acceleration limit, m/s^2."""
    alpha_max: float = 3.0
    """Angular acceleration limit, rad/s^2."""


@dataclass
class RobotState:
    x: float
    y: float
    yaw: float
    v: float = 0.0
    w: float = 0.0
    in_contact: bool = False


def footprint_centres(x: float, y: float, yaw: float) -> np.ndarray:
    """(3, 2) centres of the footprint discs."""
    return np.stack([x + FOOTPRINT_OFFSETS * np.cos(yaw), y + FOOTPRINT_OFFSETS * np.sin(yaw)], axis=1)


def free_pose(fp: Footprints, x: float, y: float, yaw: float) -> bool:
    """Whether the robot's footprint at (x, y, yaw) is clear of every static body."""
    return bool((fp.sdf(footprint_centres(x, y, yaw)) >= FOOTPRINT_RADIUS).all())


def step_robot(
    state: RobotState, v_cmd: float, w_cmd: float, dt: float, lim: RobotLimits, fp: Footprints
) -> RobotState:
    """Apply one command: clip to limits, rate-limit, integrate, block on contact."""
    v_cmd = float(np.clip(v_cmd, lim.v_min, lim.v_max))
    w_cmd = float(np.clip(w_cmd, -lim.w_max, lim.w_max))
    v = state.v + float(np.clip(v_cmd - state.v, -lim.a_max * dt, lim.a_max * dt))
    w = state.w + float(np.clip(w_cmd - state.w, -lim.alpha_max * dt, lim.alpha_max * dt))
    yaw_mid = state.yaw + 0.5 * w * dt
    nx, ny = state.x + v * dt * np.cos(yaw_mid), state.y + v * dt * np.sin(yaw_mid)
    nyaw = float(np.arctan2(np.sin(state.yaw + w * dt), np.cos(state.yaw + w * dt)))
    if free_pose(fp, nx, ny, nyaw):
        return RobotState(nx, ny, nyaw, v, w, False)
    # Blocked: keep the largest free fraction of the move (bisection), then stop there.
    lo, hi = 0.0, 1.0
    for _ in range(8):
        mid = 0.5 * (lo + hi)
        if free_pose(
            fp, state.x + mid * (nx - state.x), state.y + mid * (ny - state.y), state.yaw + mid * w * dt
        ):
            lo = mid
        else:
            hi = mid
    px, py = state.x + lo * (nx - state.x), state.y + lo * (ny - state.y)
    pyaw = state.yaw + lo * w * dt
    if not free_pose(fp, px, py, pyaw):  # started in contact: do not move at all
        px, py, pyaw = state.x, state.y, state.yaw
    return RobotState(px, py, float(pyaw), 0.0, 0.0, True)
