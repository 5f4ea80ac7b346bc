"""Waypoint-tracking controller: the planned trajectory tracked between Delta ticks.

The planner answers every Delta = 0.5 s; the base takes a command every 0.1 s. In between,
`WaypointController.command` tracks the plan (body frame at planning time) given the
odometry motion since then, in one of two ways (`MPCConfig.tracker`):

"trajectory" (the default): the MPC's dense rollout (the pose and (v, w) of every 0.1 s
internal step, `MPCSolution.path`, `heading`, `velocity`) is the reference; the command is
the (v, w) of the step after the reference state nearest the robot, with Kanayama's feedback
on the pose error (v = v_r cos e_theta + k_x e_x, w = w_r + v_r (k_y e_y + k_theta sin
e_theta)). The rollout integrates the base's own rate-limited dynamics, so the robot drives
the path the MPC checked against the grid; the runtime's slow-downs scale the reference's
(v, w) together, keeping the path. A GO plan without a rollout falls back to pure pursuit.

"pursuit", pure pursuit on the waypoints:

* the waypoints, preceded by the planning pose (the origin), form a polyline; the robot is
  projected onto it and the pursuit point lies `L = clamp(L0 + k v, L_min, L_max)` further
  along it;
* speed follows the MPC's own speed command for the current Delta step, capped by
  sqrt(2 b s_left) so the robot slows to a stop at the end of the trajectory (b =
  `brake_decel`, s_left the path length left), and zero within `stop_distance` of the end;
* yaw rate is pure pursuit, w = v * 2 sin(alpha) / |p|, with alpha the bearing of the pursuit
  point p; at low speed or when |alpha| exceeds `turn_in_place_deg` it turns toward p with
  w = k_turn * alpha instead (and stops if the angle is large); |w| <= w_max, and the speed
  drops where the curvature would exceed it;
* every command is rate-limited from the base's current (v, w) by the acceleration limits
  and clipped to the velocity limits, so it is exactly what the base can do.

STOP-type plans command zero (reached at the deceleration limit); ROTATE commands
(0, rotate * rotate_speed).
"""

from __future__ import annotations

import math

import torch

from recast_policy.acmap._checks import check_finite
from recast_policy.geometry import se2_apply, se2_inverse
from recast_policy.planning.config import MPCConfig
from recast_policy.planning.planner import Plan, PlanStatus

__all__ = ["WaypointController"]

_LOW_SPEED = 0.1  # m/s: below this pure pursuit's w = v * kappa cannot turn the robot
_HEADING_METRES = 0.3
"""Metres a radian of heading error counts as when the trajectory tracker finds its reference
point (about the footprint's half-length: how far a turn moves the body's ends)."""


class WaypointController:
    """Pure-pursuit tracker of a `Plan` (stateless; configuration from `MPCConfig`)."""

    def __init__(self, cfg: MPCConfig | None = None) -> None:
        self.cfg = cfg or MPCConfig()

    def _limit(
        self, v: float, w: float, v_prev: float, w_prev: float, allow_reverse: bool = False
    ) -> tuple[float, float]:
        c = self.cfg
        dv, dw = c.a_max * c.control_dt, c.alpha_max * c.control_dt
        v = v_prev + min(max(v - v_prev, -dv), dv)
        w = w_prev + min(max(w - w_prev, -dw), dw)
        v_min = -c.back_off_speed if allow_reverse else c.v_min
        return min(max(v, v_min), c.v_max), min(max(w, -c.w_max), c.w_max)

    def command(
        self,
        plan: Plan,
        pose_plan_cur: object,
        elapsed: float,
        v_prev: float = 0.0,
        w_prev: float = 0.0,
        speed_scale: float = 1.0,
    ) -> tuple[float, float]:
        """The (v, w) command (m/s, rad/s) for this control tick.

        Args:
            plan: the latest plan.
            pose_plan_cur: (3,) current body pose (x, y, theta) in the body frame at planning
                time (the odometry motion since the plan was made).
            elapsed: seconds since the plan was made (selects the MPC's speed step).
            v_prev, w_prev: the base's current speed and yaw rate (measured, or the last
                command), for the rate limit.
            speed_scale: in [0, 1], the runtime's slow-down (people ahead, an old pivot):
                pure pursuit scales its speed command (the yaw rate stays), the trajectory
                tracker its reference (v, w), so the robot keeps to the planned path.
        """
        c = self.cfg
        pose = torch.as_tensor(pose_plan_cur, dtype=torch.float32).reshape(-1)
        if pose.shape != (3,):
            raise ValueError(f"pose_plan_cur must be (x, y, theta), got {tuple(pose.shape)}")
        check_finite(pose, "pose_plan_cur")
        if not all(math.isfinite(x) for x in (elapsed, v_prev, w_prev)) or elapsed < 0:
            raise ValueError(
                f"elapsed must be finite and >= 0, v_prev/w_prev finite: {elapsed}, {v_prev}, {w_prev}"
            )
        if not 0.0 <= speed_scale <= 1.0:
            raise ValueError(f"speed_scale must lie in [0, 1], got {speed_scale}")
        sol = plan.solution
        if (
            plan.status == PlanStatus.GO
            and c.tracker == "trajectory"
            and sol is not None
            and sol.velocity is not None
        ):
            assert sol.heading is not None
            ref = (sol.path, sol.heading, sol.velocity)
            return self._track(*ref, pose, elapsed, v_prev, w_prev, speed_scale)
        v, w = self._pursue(plan, pose, elapsed, v_prev, w_prev)
        return v * speed_scale, w

    def _pursue(
        self, plan: Plan, pose: torch.Tensor, elapsed: float, v_prev: float, w_prev: float
    ) -> tuple[float, float]:
        """Pure pursuit (the module docstring), and the ROTATE, BACK_OFF and stop commands."""
        c = self.cfg
        if plan.status == PlanStatus.ROTATE:
            return self._limit(0.0, plan.rotate * c.rotate_speed, v_prev, w_prev)
        if plan.status == PlanStatus.BACK_OFF:
            v = float(plan.controls[0, 0]) if elapsed < c.delta else 0.0
            return self._limit(v, 0.0, v_prev, w_prev, allow_reverse=True)
        if plan.status != PlanStatus.GO:
            return self._limit(0.0, 0.0, v_prev, w_prev)

        wp = plan.waypoints.to(torch.float32)
        pts = torch.cat([torch.zeros(1, 2), wp], 0)
        local = se2_apply(se2_inverse(pose), pts)  # (H + 1, 2) in the current body frame
        a, b = local[:-1], local[1:]
        seg = b - a
        seg_len = torch.linalg.norm(seg, dim=-1)
        t = (-(a * seg).sum(-1) / seg_len.pow(2).clamp_min(1e-12)).clamp(0.0, 1.0)
        dist = torch.linalg.norm(a + t[:, None] * seg, dim=-1)
        k = int(torch.argmin(dist))
        cum = torch.cat([torch.zeros(1), torch.cumsum(seg_len, 0)])
        total = float(cum[-1])
        s_here = float(cum[k] + t[k] * seg_len[k])
        left = max(total - s_here, 0.0)
        if left < c.stop_distance:
            return self._limit(0.0, 0.0, v_prev, w_prev)

        look = min(max(c.lookahead_min + c.lookahead_gain * abs(v_prev), c.lookahead_min), c.lookahead_max)
        s_t = min(s_here + look, total)
        m = min(int(torch.searchsorted(cum, torch.tensor(s_t), right=True)) - 1, len(seg_len) - 1)
        m = max(m, 0)
        frac = (s_t - float(cum[m])) / max(float(seg_len[m]), 1e-9)
        target = a[m] + min(max(frac, 0.0), 1.0) * seg[m]
        tx, ty = float(target[0]), float(target[1])
        dist_t = math.hypot(tx, ty)
        alpha = math.atan2(ty, tx)

        step = min(int(elapsed / c.delta + 1e-9), c.horizon - 1, plan.controls.shape[0] - 1)
        v = min(float(plan.controls[step, 0]), math.sqrt(2.0 * c.brake_decel * left))
        v = max(v, 0.0)
        if abs(alpha) > math.radians(c.turn_in_place_deg):
            return self._limit(0.0, c.k_turn * alpha, v_prev, w_prev)
        kappa = 2.0 * math.sin(alpha) / max(dist_t, 1e-6)
        w = v * kappa if v >= _LOW_SPEED else c.k_turn * alpha
        if abs(w) > c.w_max:
            w = math.copysign(c.w_max, w)
            if v >= _LOW_SPEED and abs(kappa) > 1e-9:
                v = min(v, c.w_max / abs(kappa))
        return self._limit(v, w, v_prev, w_prev)

    def _track(
        self,
        path: torch.Tensor,
        heading: torch.Tensor,
        velocity: torch.Tensor,
        pose: torch.Tensor,
        elapsed: float,
        v_prev: float,
        w_prev: float,
        scale: float = 1.0,
    ) -> tuple[float, float]:
        """`MPCConfig.tracker` "trajectory": follow the MPC's dense rollout (T states, the
        planning pose before them). The reference point is the state nearest the robot
        (position, and heading at `_HEADING_METRES` per radian, so a turn on the spot advances
        it) among those up to one Delta past the time elapsed (a robot slowed by the runtime's
        speed scaling lags its clock); the command is the next state's (v, w) plus Kanayama's
        feedback on the pose error at the reference point."""
        c = self.cfg
        kx, ky, kth = c.track_gains
        xy = torch.cat([torch.zeros(1, 2), path.to(torch.float32)], 0)
        th = torch.cat([torch.zeros(1), heading.to(torch.float32)], 0)
        vel = velocity.to(torch.float32)
        now = int(elapsed / c.dt + 1e-6)
        hi = min(now + c.substeps, xy.shape[0] - 1)
        dth = torch.remainder(th[: hi + 1] - pose[2] + math.pi, 2.0 * math.pi) - math.pi
        d = torch.linalg.norm(xy[: hi + 1] - pose[:2], dim=-1) + _HEADING_METRES * dth.abs()
        i = int(torch.argmin(d))
        if i >= vel.shape[0]:  # the end of the trajectory: stop there
            return self._limit(0.0, 0.0, v_prev, w_prev)
        v_r, w_r = scale * float(vel[i, 0]), scale * float(vel[i, 1])
        dx, dy = float(xy[i, 0] - pose[0]), float(xy[i, 1] - pose[1])
        cth, sth = math.cos(float(pose[2])), math.sin(float(pose[2]))
        ex, ey = cth * dx + sth * dy, -sth * dx + cth * dy
        eth = math.remainder(float(th[i]) - float(pose[2]), 2.0 * math.pi)
        v = v_r * math.cos(eth) + kx * ex
        w = w_r + v_r * (ky * ey + kth * math.sin(eth))
        return self._limit(max(v, 0.0), w, v_prev, w_prev)
