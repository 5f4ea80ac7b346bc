"""Unicycle rollouts under the robot's velocity and acceleration limits (pure, batched torch).

The dynamics are those of the base in `envs.robot.step_robot`, step for step: every internal
step dt the velocity moves toward the command by at most a_max dt (alpha_max dt for the yaw
rate), then the pose advances with the midpoint heading,

    v_{n+1} = v_n + clip(u_v - v_n, +-a_max dt),   w_{n+1} = w_n + clip(u_w - w_n, +-alpha_max dt)
    theta_mid = theta_n + w_{n+1} dt / 2,          p_{n+1} = p_n + v_{n+1} dt (cos, sin)(theta_mid)
    theta_{n+1} = theta_n + w_{n+1} dt.

Commands are piecewise constant over each Delta = substeps * dt, so within one Delta the
rate limit has a closed form (v_n + clip(u - v_n, +-s a dt) after s steps) and the only Python
loop runs over the H planning steps, never over samples.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from recast_policy.acmap._checks import check_finite, check_shape
from recast_policy.planning.config import MPCConfig

__all__ = ["Rollout", "clip_controls", "footprint_points", "unicycle_rollout"]


@dataclass(frozen=True)
class Rollout:
    """Dense rollout states at the end of every internal step, T = H * substeps.

    xy (N, T, 2) body-frame positions (m), theta (N, T) heading (rad), v (N, T) m/s, w (N, T)
    rad/s. Waypoint h (the end of Delta step h) is index (h + 1) * substeps - 1.
    """

    xy: torch.Tensor
    theta: torch.Tensor
    v: torch.Tensor
    w: torch.Tensor

    def waypoints(self, substeps: int) -> torch.Tensor:
        """(N, H, 2) positions at the end of each Delta step."""
        return self.xy[:, substeps - 1 :: substeps]


def clip_controls(controls: torch.Tensor, cfg: MPCConfig) -> torch.Tensor:
    """Clip commands (..., 2) = (v, w) to [v_min, v_max] x [-w_max, w_max]."""
    lo = torch.tensor([cfg.v_min, -cfg.w_max], dtype=controls.dtype)
    hi = torch.tensor([cfg.v_max, cfg.w_max], dtype=controls.dtype)
    return torch.clamp(controls, min=lo, max=hi)


def unicycle_rollout(controls: torch.Tensor, v0: float, w0: float, cfg: MPCConfig) -> Rollout:
    """Roll out N command sequences (N, H, 2) of (v, w) per Delta from the origin, heading 0.

    `v0`, `w0` are the robot's current speed (m/s) and yaw rate (rad/s); the commands should
    already be clipped to the limits (`clip_controls`).
    """
    check_shape(controls, "controls", 3, (None, 2))
    check_finite(controls, "controls")
    s, dt = cfg.substeps, cfg.dt
    if controls.requires_grad or controls.dtype != torch.float32:
        vw = _rate_limited_torch(controls, v0, w0, s, dt, cfg)
    else:  # the same float32 operations in numpy: a tenth of torch's per-call overhead per step
        vw = torch.from_numpy(_rate_limited_numpy(controls.numpy(), v0, w0, s, dt, cfg))
    v_all, w_all = vw[..., 0], vw[..., 1]
    theta = torch.cumsum(w_all * dt, dim=1)
    mid = theta - 0.5 * w_all * dt
    step = v_all * dt
    xy = torch.stack([torch.cumsum(step * torch.cos(mid), 1), torch.cumsum(step * torch.sin(mid), 1)], -1)
    return Rollout(xy, theta, v_all, w_all)


def _rate_limited_torch(
    controls: torch.Tensor, v0: float, w0: float, s: int, dt: float, cfg: MPCConfig
) -> torch.Tensor:
    """(N, T, 2) (v, w) at the end of every internal step (differentiable in `controls`)."""
    steps = torch.arange(1, s + 1, dtype=torch.float32)[:, None]
    ramp = steps * torch.tensor([cfg.a_max * dt, cfg.alpha_max * dt])  # (S, 2): reachable change
    state = torch.tensor([float(v0), float(w0)]).expand(controls.shape[0], 2)
    subs = []
    for k in range(controls.shape[1]):
        # (v, w) after 1..S steps of rate-limited approach to the command of step k: (N, S, 2)
        sub = state[:, None, :] + torch.clamp((controls[:, k] - state)[:, None, :], min=-ramp, max=ramp)
        subs.append(sub)
        state = sub[:, -1]
    return torch.cat(subs, dim=1)


def _rate_limited_numpy(
    controls: np.ndarray, v0: float, w0: float, s: int, dt: float, cfg: MPCConfig
) -> np.ndarray:
    """`_rate_limited_torch` on a float32 array, operation for operation (so bit for bit: IEEE
    float32 subtraction, addition, min and max), laid out (H, S, 2, N) so every operation
    runs over the N samples contiguously."""
    n, h, _ = controls.shape
    ramp = (
        np.arange(1, s + 1, dtype=np.float32)[:, None, None]
        * np.array([cfg.a_max * dt, cfg.alpha_max * dt], np.float32)[:, None]
    )  # (S, 2, 1)
    neg = -ramp
    ctrl = np.ascontiguousarray(controls.transpose(1, 2, 0))  # (H, 2, N)
    out = np.empty((h, s, 2, n), np.float32)
    state = np.empty((2, n), np.float32)
    state[0], state[1] = np.float32(v0), np.float32(w0)
    for k in range(h):
        sub = out[k]  # (S, 2, N): after 1..S steps toward the command of step k
        np.minimum(np.maximum(ctrl[k] - state, neg), ramp, out=sub)
        sub += state
        state = sub[-1]
    return np.ascontiguousarray(out.transpose(3, 0, 1, 2)).reshape(n, h * s, 2)


def footprint_points(roll: Rollout, offsets: tuple[float, ...]) -> torch.Tensor:
    """(N, T, F, 2) footprint disc centres at body-axis `offsets` (m) along every rollout."""
    off = torch.tensor(offsets, dtype=torch.float32)
    x = roll.xy[..., 0, None] + off * torch.cos(roll.theta)[..., None]
    y = roll.xy[..., 1, None] + off * torch.sin(roll.theta)[..., None]
    return torch.stack([x, y], dim=-1)
