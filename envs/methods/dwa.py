"""`dwa`: a standard dynamic-window planner on the depth image (Fox, Burgard & Thrun 1997).

Obstacles are the depth image's points between 5 cm and 1.9 m above the ground, lifted with
the camera's intrinsics and extrinsics; no map memory, no semantics, no instruction. Each
step it samples reachable (v, omega) within the acceleration window, rolls them out for the
horizon and maximises alpha * heading-to-goal + beta * clearance + gamma * speed.

Like any purely local DWA it has the classic local minimum: a body square on the straight line
to the goal stops it for good in front of the body (standing still, facing the goal, scores
best once every forward arc loses clearance; `tests/envs/test_dwa.py` pins this).

Two simplifications of the benchmark's frozen `dwa` (the defaults of `DWAParams`): the dynamic
window is centred on the planner's own last command, not on a measured velocity (after the base
is blocked and stopped, the window still assumes the commanded speed), and it spans 0.5 s of
acceleration rather than the 0.1 s control period. The weights were tuned with both in place.
`DWAParams(velocity="odometry", window=0.1)` removes both, as Fox et al. define the window:
centred on the velocity measured from the last two odometry poses and spanning one control
period. `dwa_fox` (`envs.methods.METHODS`) runs it with weights tuned the same way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["DWAMethod", "DWAParams"]


@dataclass(frozen=True)
class DWAParams:
    # Chosen by `scripts/tune_dwa.py --seed-offset 1000 --limit 8` (a 2x2x2 grid on episodes
    # disjoint from the evaluation's): best SR 25% (CR 75%) at these weights.
    alpha: float = 0.6
    beta: float = 0.3
    gamma: float = 0.4
    horizon: float = 2.0
    dt: float = 0.2
    n_v: int = 6
    n_w: int = 11
    safety: float = 0.12
    max_clear: float = 1.5
    stride: int = 4
    velocity: str = "command"
    """What the dynamic window is centred on: "command" (the planner's last command, the frozen
    baseline) or "odometry" (the velocity measured from the last two `obs["pose"]`s)."""
    window: float = 0.5
    """Seconds of acceleration the window spans either side of its centre (one control period,
    0.1 s, in Fox et al.)."""

    def __post_init__(self) -> None:
        if self.velocity not in VELOCITY_SOURCES:
            raise ValueError(
                f"DWAParams.velocity must be one of {', '.join(VELOCITY_SOURCES)}, got {self.velocity!r}"
            )
        if not (math.isfinite(self.window) and self.window > 0):
            raise ValueError(f"DWAParams.window must be finite and > 0 seconds, got {self.window!r}")


VELOCITY_SOURCES = ("command", "odometry")


class DWAMethod:
    name = "dwa"
    privileged = False

    def __init__(self, params: DWAParams | None = None, **overrides: float):
        base = params or DWAParams()
        self.p = DWAParams(**{**base.__dict__, **overrides}) if overrides else base
        self.v = self.w = 0.0
        self._pose: np.ndarray | None = None

    def reset(self, obs: dict, info: dict, env=None) -> None:
        from envs.world import pixel_rays

        cam = info["camera"]
        self._rays = pixel_rays(cam, self.p.stride)  # body frame, per unit optical depth
        self._mount = np.array([cam["mount_x"], 0.0, cam["mount_height"]])
        self.v = self.w = 0.0
        self._pose = np.asarray(obs["pose"], np.float64).copy()

    def _centre(self, pose: np.ndarray) -> tuple[float, float]:
        """The (v, omega) the dynamic window is centred on, per `DWAParams.velocity`."""
        if self.p.velocity == "command":
            return self.v, self.w
        from envs.nav_env import DT

        last, self._pose = self._pose, pose.copy()
        if last is None:
            return 0.0, 0.0
        dx, dy = pose[:2] - last[:2]
        v = (dx * math.cos(last[2]) + dy * math.sin(last[2])) / DT
        w = math.remainder(float(pose[2] - last[2]), math.tau) / DT
        return float(v), float(w)

    def _obstacles(self, depth: np.ndarray) -> np.ndarray:
        s = self.p.stride
        d = depth[::s, ::s]
        pts = self._mount + self._rays * d[..., None]
        keep = (pts[..., 2] > 0.05) & (pts[..., 2] < 1.9) & (d < 6.0)
        # One point per 10 cm cell is enough for clearance and keeps the rollout check cheap.
        cells = np.unique(np.round(pts[keep][:, :2] / 0.1).astype(np.int64), axis=0)
        return cells * 0.1

    def act(self, obs: dict, info: dict) -> np.ndarray:
        from envs.robot import FOOTPRINT_OFFSETS, FOOTPRINT_RADIUS, RobotLimits

        p, lim = self.p, RobotLimits()
        obst = self._obstacles(obs["depth"])
        v0, w0 = self._centre(np.asarray(obs["pose"], np.float64))
        # Clamped into the limits first, so a measured velocity just past one (odometry noise, a
        # reverse push) still gives a window inside them.
        v0, w0 = min(max(v0, 0.0), lim.v_max), min(max(w0, -lim.w_max), lim.w_max)
        vs = np.linspace(
            max(0.0, v0 - lim.a_max * p.window), min(lim.v_max, v0 + lim.a_max * p.window), p.n_v
        )
        ws = np.linspace(
            max(-lim.w_max, w0 - lim.alpha_max * p.window),
            min(lim.w_max, w0 + lim.alpha_max * p.window),
            p.n_w,
        )
        V, W = (a.ravel() for a in np.meshgrid(vs, ws, indexing="ij"))
        t = np.arange(1, round(p.horizon / p.dt) + 1) * p.dt
        yaw = W[:, None] * t
        # Unicycle arcs from the body origin.
        x = np.where(
            np.abs(W[:, None]) > 1e-6,
            V[:, None] / np.where(np.abs(W) > 1e-6, W, 1)[:, None] * np.sin(yaw),
            V[:, None] * t,
        )
        y = np.where(
            np.abs(W[:, None]) > 1e-6,
            V[:, None] / np.where(np.abs(W) > 1e-6, W, 1)[:, None] * (1 - np.cos(yaw)),
            0.0,
        )
        clear = np.full(len(V), p.max_clear)
        if len(obst):
            discs = np.stack(
                [
                    x[..., None] + FOOTPRINT_OFFSETS * np.cos(yaw[..., None]),
                    y[..., None] + FOOTPRINT_OFFSETS * np.sin(yaw[..., None]),
                ],
                -1,
            )
            d = (
                np.linalg.norm(discs.reshape(-1, 2)[:, None] - obst[None], axis=2).min(axis=1)
                - FOOTPRINT_RADIUS
            )
            clear = np.minimum(d.reshape(len(V), -1).min(axis=1), p.max_clear)
        gx, gy = (float(g) for g in obs["goal"])
        goal_bearing = math.atan2(gy, gx)
        end_bearing = np.arctan2(gy - y[:, -1], gx - x[:, -1]) - yaw[:, -1]
        heading = 1.0 - np.abs(np.angle(np.exp(1j * end_bearing))) / math.pi
        score = p.alpha * heading + p.beta * clear / p.max_clear + p.gamma * V / lim.v_max
        ok = clear > p.safety
        if not ok.any():
            self.v, self.w = (
                0.0,
                float(np.sign(goal_bearing) or 1.0) * lim.w_max,
            )  # rotate in place to find space
            return np.array([self.v, self.w], np.float32)
        k = int(np.argmax(np.where(ok, score, -np.inf)))
        self.v, self.w = float(V[k]), float(W[k])
        return np.array([self.v, self.w], np.float32)
