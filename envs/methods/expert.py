"""The privileged expert: global search on the known cost grid, time-aware local replanning.

It reads simulator truth (the layout and every person's position and velocity), so it is an
upper reference and the source of training demonstrations, never a competitor:

* global: Dijkstra cost-to-go over the occupancy and terrain-cost grid with the
  instruction's costs (`envs.planning`); a pass-between instruction becomes two sub-goals
  in front of and behind the gap;
* local, every step: unicycle rollouts of sampled (v, omega) commands held for 1 s, then
  kept, straightened or stopped, over a 3 s horizon under the robot's acceleration limits
  (so stepping aside and waiting is a plan it can find), rejected when the exact footprint would touch an
  obstacle or a person predicted by the crowd model itself would come within the margin,
  scored by cost-to-go at the rollout's end, clearance and proximity to people;
* a yield instruction rejects rollouts that would move toward a predicted person close
  ahead (the metric's own test, with margins).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import distance_transform_edt

from envs.layout import Body, SceneLayout
from envs.metrics import crosses
from envs.pedestrians import PEDESTRIAN_RADIUS
from envs.planning import build_cost_grid, cost_to_go
from envs.robot import FOOTPRINT_OFFSETS, FOOTPRINT_RADIUS, RobotLimits

__all__ = ["ExpertMethod", "ExpertParams", "choose_rollout", "lattice_commands", "lattice_rollouts"]


@dataclass(frozen=True)
class ExpertParams:
    dt: float = 0.1
    first: float = 1.0
    """Seconds of the first command of a rollout (the one executed)."""
    horizon: float = 3.0
    """Rollout length (s): the first command, then one of four follow-ups (keep it,
    straighten, stop, turn back the other way), so "step aside and wait" and a sideways
    S-shift are plans the search can find."""
    speeds: tuple[float, ...] = (-0.3, 0.0, 0.2, 0.4, 0.6, 0.8, 1.0)
    turn_rates: int = 11
    person_margin: float = 0.3
    """Reject rollouts whose footprint comes this close (m) to a predicted person who ignores
    the robot (the metric's 0.2 m plus slack)."""
    seen_margin: float = 0.22
    """The same for people who see the robot: they keep their own distance (about 0.35 m),
    so a wider margin would make standing next to one of them infeasible."""
    violation_decay: float = 1.5
    """Seconds: intrusions into the margins are weighted by exp(-t / decay) when nothing
    keeps every margin and the least intrusive rollout is chosen."""
    person_soft: float = 0.8
    static_margin: float = 0.03
    w_clearance: float = 2.0
    w_people: float = 3.0
    near_person: float = 1.2
    """Within this distance of a person who sees the robot the speed is capped at
    `near_speed` (people react to the robot, not exactly as predicted)."""
    near_speed: float = 0.6
    seen_horizon: float = 1.5
    """People who see the robot are predicted only this far (s): they swerve themselves.
    People who ignore it are predicted over the whole horizon."""
    simulate_people: bool = True
    """Predict people by running the crowd model forward (privileged) instead of at constant
    velocity."""
    w_heading: float = 1.0
    """Metres of cost per radian of heading error at the rollout's end (turning at 1 rad/s
    costs about what driving at 1 m/s gains)."""
    w_reverse: float = 1.0
    yield_horizon: float = 1.5
    """Seconds of each rollout checked against the yield instruction."""
    future_horizon: float = 8.0
    """Seconds (from now) people who ignore the robot are looked ahead beyond the rollout: a
    rollout is charged for ending where one of them will walk in the `future_horizon -
    horizon` seconds after it if the robot waited there (their routes are known, so the
    expert can step out of a corridor's traffic before it arrives)."""
    w_future: float = 3.0
    future_decay: float = 2.0
    refresh_steps: int = 5
    """The long prediction is recomputed every this many steps (and shifted in between)."""


def lattice_commands(speeds: tuple[float, ...], turn_rates: int, w_max: float) -> tuple[np.ndarray, ...]:
    """The first commands (v, w), every one of `speeds` by `turn_rates` yaw rates in [-w_max,
    w_max], each with its four follow-ups (keep it, straighten, stop, counter-turn): (v_cmd,
    w_cmd, v2, w2), each (4 * len(speeds) * turn_rates,)."""
    v1, w1 = np.meshgrid(np.array(speeds), np.linspace(-w_max, w_max, turn_rates))
    v1, w1 = v1.ravel(), w1.ravel()
    k = len(v1)
    v2 = np.concatenate([v1, v1, np.zeros(k), v1])
    w2 = np.concatenate([w1, np.zeros(k), np.zeros(k), -w1])
    return np.tile(v1, 4), np.tile(w1, 4), v2, w2


def lattice_rollouts(
    pose: tuple[float, float, float],
    v0: float,
    w0: float,
    cmds: tuple[np.ndarray, ...],
    p: ExpertParams,
    lim: RobotLimits,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(x, y, yaw, v), each (C, T): unicycle rollouts of the two-segment commands `cmds`
    (`lattice_commands`) from `pose` (x, y, yaw) at speeds (v0, w0): the first command for
    `p.first` s, then its follow-up, over `p.horizon` s, under the acceleration limits."""
    v_cmd, w_cmd, v2, w2 = cmds
    dt, n1 = p.dt, round(p.first / p.dt)
    t = (np.arange(1, round(p.horizon / dt) + 1) * dt)[None, :]
    t1, t2 = t[:, :n1], t[:, n1:] - t[0, n1 - 1]
    v_a = np.clip(v_cmd[:, None], v0 - lim.a_max * t1, v0 + lim.a_max * t1)
    w_a = np.clip(w_cmd[:, None], w0 - lim.alpha_max * t1, w0 + lim.alpha_max * t1)
    v_e, w_e = v_a[:, -1:], w_a[:, -1:]
    v_b = np.clip(v2[:, None], v_e - lim.a_max * t2, v_e + lim.a_max * t2)
    w_b = np.clip(w2[:, None], w_e - lim.alpha_max * t2, w_e + lim.alpha_max * t2)
    v = np.concatenate([v_a, v_b], 1)
    w = np.concatenate([w_a, w_b], 1)
    yaw = pose[2] + np.cumsum(w * dt, axis=1)
    x = pose[0] + np.cumsum(v * np.cos(yaw) * dt, axis=1)
    y = pose[1] + np.cumsum(v * np.sin(yaw) * dt, axis=1)
    return x, y, yaw, v


def choose_rollout(
    cost: np.ndarray,
    static_ok: np.ndarray,
    people_ok: np.ndarray,
    soft_ok: np.ndarray,
    violation: np.ndarray,
    yield_bad: np.ndarray,
) -> int | None:
    """The expert's choice among rollouts (C,): the cheapest that keeps everything; else, when
    the yield rule or a speed cap leaves nothing that keeps the people margins, the margins win
    (a collision is the worse failure) and the rule's breach is kept short; else, nothing
    keeping every margin, least intrusion first (keeping the speed caps and the yield rule
    where any such rollout exists), then the usual cost. None: no rollout is statically safe."""
    ok = static_ok & people_ok & soft_ok
    safe = static_ok & people_ok
    if ok.any():
        return int(np.argmin(np.where(ok, cost, np.inf)))
    if safe.any():
        return int(np.argmin(np.where(safe, 20.0 * yield_bad + cost, np.inf)))
    if static_ok.any():
        pool = static_ok & soft_ok if (static_ok & soft_ok).any() else static_ok
        return int(np.argmin(np.where(pool, 100.0 * violation + 20.0 * yield_bad + cost, np.inf)))
    return None


def _fill_inf(ctg: np.ndarray, res: float) -> np.ndarray:
    """Replace unreachable cells by the nearest reachable one's cost plus a steep distance term."""
    bad = ~np.isfinite(ctg)
    if not bad.any() or bad.all():
        return np.where(bad, 1e6, ctg)
    dist, (ii, jj) = distance_transform_edt(bad, return_indices=True)
    return np.where(bad, ctg[ii, jj] + 20.0 * dist * res, ctg)


class ExpertMethod:
    """`privileged = True`: the evaluation harness hands it the unwrapped environment."""

    name = "expert"
    privileged = True

    def __init__(self, params: ExpertParams | None = None, use_instruction: bool = True):
        self.p = params or ExpertParams()
        self.use_instruction = use_instruction

    def reset(self, obs: dict, info: dict, env=None) -> None:
        if env is None:
            raise ValueError("the expert is privileged: pass the unwrapped environment")
        self.env = env
        lay: SceneLayout = env.layout
        self.layout = lay
        self.limits: RobotLimits = env.limits
        ins = lay.instruction if self.use_instruction else None
        self.instruction = ins
        self.stages: list[tuple[float, float]] = [lay.goal]
        self.gap: tuple[np.ndarray, np.ndarray] | None = None
        if ins is not None and ins.kind == "pass_between":
            a, b = (lay.body_named(n) for n in ins.objects)
            pa, pb = np.array([a.x, a.y]), np.array([b.x, b.y])
            mid = (pa + pb) / 2
            e = (pb - pa) / max(np.linalg.norm(pb - pa), 1e-9)
            n = np.array([-e[1], e[0]])
            start = np.array(lay.start[:2])
            if (start - mid) @ n > 0:
                n = -n  # n points from the start's side through the gap
            self.stages = [tuple(mid - 1.0 * n), tuple(mid + 1.2 * n), lay.goal]
            self.gap = (pa, pb)
        self.build_maps(lay)
        # Regions the instruction forbids, checked on every rollout (the grid alone only steers).
        self.forbidden_terrain = None
        self.keep_fp = None
        self.preferred = None
        if ins is not None and ins.kind == "forbidden_terrain":
            self.forbidden_terrain = ins.terrain
        elif ins is not None and ins.kind == "keep_away":
            self.keep_fp = dataclasses.replace(
                lay, bodies=tuple(lay.body_named(n) for n in ins.objects)
            ).footprints()
        elif ins is not None and ins.kind == "preferred_terrain":
            self.preferred = ins.terrain
        self._labels = lay.terrain_labels()
        self.stage = 0
        self._prev = np.array(lay.start[:2])
        steps = round(self.p.horizon / self.p.dt)
        self._t = (np.arange(1, steps + 1) * self.p.dt)[None, :]
        self._n1 = round(self.p.first / self.p.dt)
        self._v_cmd, self._w_cmd, self._v2, self._w2 = self.lattice(self.p.speeds)
        self._steps = 0
        self._long: np.ndarray | None = None  # (T, N, 2) crowd prediction from `_long_at`
        self._long_at = 0

    def lattice(self, speeds: tuple[float, ...]) -> tuple[np.ndarray, ...]:
        """`lattice_commands` of `speeds` with this expert's turn rates and yaw-rate limit."""
        return lattice_commands(speeds, self.p.turn_rates, self.limits.w_max)

    def build_maps(self, lay: SceneLayout) -> None:
        """The static obstacles' cost grid, clearance distances and cost-to-go fields of the
        stages, from the bodies of `lay` (the true layout; a diagnostic may pass fewer bodies)
        and the instruction read at `reset`."""
        ins = self.instruction
        self.grid = build_cost_grid(lay, ins)
        self.fp = lay.footprints()
        g = self.grid
        self.dist = self.fp.distance_grid(g.x0, g.y0, g.res / 2, (2 * g.shape[0], 2 * g.shape[1]))
        self.fields = [_fill_inf(cost_to_go(self.grid, s), g.res) for s in self.stages]
        if self.gap is not None:
            # Through the gap only: fence the pair's outer sides so the second leg cannot go round.
            pa, pb = self.gap
            e = (pb - pa) / max(np.linalg.norm(pb - pa), 1e-9)
            fence = [
                Body("virtual", *(pa - e * k), 0.0, "cylinder", (0.3, 1.0)) for k in np.arange(0.3, 4.0, 0.3)
            ]
            fence += [
                Body("virtual", *(pb + e * k), 0.0, "cylinder", (0.3, 1.0)) for k in np.arange(0.3, 4.0, 0.3)
            ]
            funnel = build_cost_grid(dataclasses.replace(lay, bodies=(*lay.bodies, *fence)), ins)
            self.fields[1] = _fill_inf(cost_to_go(funnel, self.stages[1]), g.res)

    # -- helpers --------------------------------------------------------------------------
    def _yield_seconds(
        self, x: np.ndarray, y: np.ndarray, yaw: np.ndarray, pp: np.ndarray, vel0: np.ndarray
    ) -> np.ndarray:
        """(C,) seconds, within `yield_horizon`, that each rollout moves toward a predicted
        person close ahead who is not walking away: the yield instruction's own test (the
        metric's distance, cone and speeds), with a safety margin on each."""
        p = self.p
        n = round(p.yield_horizon / p.dt)
        vel = np.diff(np.concatenate([pp[:, :1] - vel0[:, None] * p.dt, pp], 1), axis=1) / p.dt  # (P, T, 2)
        rel = pp[None, :, :n].transpose(0, 2, 1, 3) - np.stack([x[:, :n], y[:, :n]], -1)[:, :, None]
        dist = np.linalg.norm(rel, axis=-1)  # (C, n, P)
        bearing = np.abs(np.angle(np.exp(1j * (np.arctan2(rel[..., 1], rel[..., 0]) - yaw[:, :n, None]))))
        away = (vel[None, :, :n].transpose(0, 2, 1, 3) * rel).sum(-1) / np.maximum(dist, 1e-6) > 0.4
        ahead = (dist < self.instruction.distance + 0.3) & (bearing < math.radians(70)) & ~away
        toward = self._v_roll[:, :n, None] * np.cos(bearing)
        return ((ahead & (toward > 0.12)).any(axis=2)).sum(axis=1) * p.dt

    def _rollouts(self, s) -> tuple[np.ndarray, ...]:
        """Unicycle rollouts (C, T) of two-segment commands under the acceleration limits."""
        cmds = (self._v_cmd, self._w_cmd, self._v2, self._w2)
        x, y, yaw, self._v_roll = lattice_rollouts((s.x, s.y, s.yaw), s.v, s.w, cmds, self.p, self.limits)
        return x, y, yaw, self._v_cmd, self._w_cmd

    def _lookup(self, field: np.ndarray, xy: np.ndarray) -> np.ndarray:
        i, j = self.grid.index(xy)
        return field[i, j]

    def _clearance(self, xy: np.ndarray) -> np.ndarray:
        g = self.grid
        res = g.res / 2
        ny, nx = self.dist.shape
        j = np.clip(((xy[:, 0] - g.x0) / res).astype(int), 0, nx - 1)
        i = np.clip(((xy[:, 1] - g.y0) / res).astype(int), 0, ny - 1)
        return self.dist[i, j]

    def _advance_stage(self, pos: np.ndarray) -> None:
        if self.gap is not None and self.stage < 2:
            if self.stage == 0 and math.dist(pos, self.stages[0]) < 0.6:
                self.stage = 1
            if crosses(self._prev, pos, *self.gap) or math.dist(pos, self.stages[1]) < 0.6:
                self.stage = 2
        self._prev = pos

    def _future_cost(
        self, ex: np.ndarray, ey: np.ndarray, eyaw: np.ndarray, pos: np.ndarray, yaw: float, n_steps: int
    ) -> np.ndarray:
        """(C,) charge for waiting at each rollout's end while people who ignore the robot walk
        past, over (horizon, future_horizon] seconds from now."""
        p, crowd = self.p, self.env.crowd
        c = len(ex)
        if not len(crowd) or p.w_future <= 0 or not crowd.ignores.any():
            return np.zeros(c)
        total = round(p.future_horizon / p.dt)
        age = self._steps - self._long_at
        if self._long is None or age >= p.refresh_steps:
            self._long = crowd.predict(total + p.refresh_steps, p.dt, pos, yaw)
            self._long_at, age = self._steps, 0
        sel = crowd.ignores & crowd.started
        fut = self._long[age + n_steps : age + total, sel]  # (T', P, 2)
        if not fut.size:
            return np.zeros(c)
        discs = np.stack(
            [
                ex[:, None] + FOOTPRINT_OFFSETS * np.cos(eyaw[:, None]),
                ey[:, None] + FOOTPRINT_OFFSETS * np.sin(eyaw[:, None]),
            ],
            -1,
        )  # (C, 3, 2)
        gap = np.linalg.norm(discs[:, None, :, None, :] - fut[None, :, None], axis=-1).min(axis=2)
        gap = gap - FOOTPRINT_RADIUS - PEDESTRIAN_RADIUS  # (C, T', P)
        t = (np.arange(fut.shape[0]) + 1) * p.dt
        w = np.exp(-t / p.future_decay)[None, :, None]
        return p.w_future * (np.clip(p.person_margin - gap, 0, None) * w).sum(axis=(1, 2)) * p.dt

    def act(self, obs: dict, info: dict) -> np.ndarray:
        self._steps += 1
        s = self.env.state
        p = self.p
        t = self._t
        pos = np.array([s.x, s.y])
        self._advance_stage(pos)
        field = self.fields[self.stage]
        x, y, yaw, v_cmd, w_cmd = self._rollouts(s)
        c, n_steps = x.shape
        discs = np.stack(
            [
                x[..., None] + FOOTPRINT_OFFSETS * np.cos(yaw[..., None]),
                y[..., None] + FOOTPRINT_OFFSETS * np.sin(yaw[..., None]),
            ],
            -1,
        )  # (C, T, 3, 2)
        clear = self._clearance(discs.reshape(-1, 2)).reshape(c, n_steps, 3).min(axis=2) - FOOTPRINT_RADIUS
        static_ok = clear.min(axis=1) > p.static_margin
        cost = self._lookup(field, np.stack([x[:, -1], y[:, -1]], 1))
        cost = cost + p.w_clearance * np.clip(0.4 - clear, 0, None).sum(axis=1) * p.dt
        # People at constant velocity; the expert knows (privileged) who ignores the robot:
        # those are predicted over the whole horizon, the others only for `seen_horizon`
        # seconds, since they will swerve themselves.
        crowd = self.env.crowd
        active = crowd.started.copy() if len(crowd) else np.zeros(0, bool)
        people = (
            np.concatenate([crowd.pos, crowd.heading[:, None], crowd.vel], 1)[active]
            if len(crowd)
            else np.zeros((0, 5))
        )
        ignores = crowd.ignores[active] if len(crowd) else np.zeros(0, bool)
        violation = np.zeros(c)  # time-weighted intrusion into the people margins
        yield_bad = np.zeros(c)  # seconds of moving toward a close person (yield instruction)
        soft_ok = np.ones(c, bool)  # speed caps near people and the yield rule
        if len(people):
            if p.simulate_people:
                pp = crowd.predict(n_steps, p.dt, pos, s.yaw)[:, active].transpose(1, 0, 2)  # (P, T, 2)
            else:
                pp = people[:, None, :2] + people[:, None, 3:5] * t.T[None]  # (P, T, 2)
            gap = np.linalg.norm(discs[:, :, :, None, :] - pp.transpose(1, 0, 2)[None, :, None], axis=-1)
            gap = gap.min(axis=2) - FOOTPRINT_RADIUS - PEDESTRIAN_RADIUS  # (C, T, P)
            margin = np.where(ignores, p.person_margin, p.seen_margin)[None, :]  # (1, P)
            horizon_mask = (p.seen_horizon >= t.T) | ignores[None, :]  # (T, P)
            weight = np.exp(-t.T / p.violation_decay)  # (T, 1): the near future matters most
            intrusion = np.clip(margin[None] - gap, 0, None) * horizon_mask[None] * weight[None]
            violation = intrusion.sum(axis=(1, 2)) * p.dt
            cost = cost + p.w_people * np.clip(p.person_soft - gap.min(axis=2), 0, None).sum(axis=1) * p.dt
            rel = people[:, :2] - pos
            dist = np.linalg.norm(rel, axis=1)
            if bool(((dist < p.near_person) & ~ignores).any()):
                soft_ok &= np.abs(v_cmd) <= p.near_speed
            if self.instruction is not None and self.instruction.kind == "yield":
                yield_bad = self._yield_seconds(x, y, yaw, pp, people[:, 3:5])
                soft_ok &= yield_bad <= 0
        cost = cost + self._future_cost(x[:, -1], y[:, -1], yaw[:, -1], pos, s.yaw, n_steps)
        people_ok = violation <= 0
        # Face downhill on the cost-to-go at the end (breaks ties between turning options).
        end = np.stack([x[:, -1], y[:, -1]], 1)
        ex, ey = np.array([self.grid.res, 0.0]), np.array([0.0, self.grid.res])
        gx = self._lookup(field, end + ex) - self._lookup(field, end - ex)
        gy = self._lookup(field, end + ey) - self._lookup(field, end - ey)
        desired = np.arctan2(-gy, -gx)
        cost = cost + p.w_heading * np.abs(np.angle(np.exp(1j * (yaw[:, -1] - desired))))
        centres = np.stack([x, y], -1).reshape(-1, 2)
        if self.forbidden_terrain is not None:
            lab = self.layout.terrain_label_at(centres).reshape(c, n_steps)
            on = lab == self._labels.index(self.forbidden_terrain)
            # Margin: the base point must stay 0.1 m off it, checked at four offsets.
            for off in ((0.1, 0), (-0.1, 0), (0, 0.1), (0, -0.1)):
                on |= self.layout.terrain_label_at(centres + np.array(off)).reshape(
                    c, n_steps
                ) == self._labels.index(self.forbidden_terrain)
            static_ok &= ~on.any(axis=1) | on[:, 0]  # already on it: any way off is allowed
        if self.keep_fp is not None:
            dk = self.keep_fp.sdf(discs.reshape(-1, 2)).reshape(c, n_steps, 3).min(axis=2) - FOOTPRINT_RADIUS
            limit = self.instruction.distance + 0.1
            # Inside the limit already (pushed there by people): only ways that never go deeper.
            static_ok &= (dk.min(axis=1) > limit) | (dk[:, 0] <= limit) & (dk.min(axis=1) >= dk[:, 0] - 0.005)
        if self.preferred is not None:
            off = self.layout.terrain_label_at(centres).reshape(c, n_steps) != self._labels.index(
                self.preferred
            )
            cost = cost + 3.0 * off.mean(axis=1) * np.abs(v_cmd)
        cost = cost + p.w_reverse * (v_cmd < 0)
        ok = static_ok & people_ok & soft_ok
        self.debug = {
            "static_ok": int(static_ok.sum()),
            "people_ok": int(people_ok.sum()),
            "ok": int(ok.sum()),
        }
        k = choose_rollout(cost, static_ok, people_ok, soft_ok, violation, yield_bad)
        if k is None:
            return np.zeros(2, np.float32)
        return np.array([v_cmd[k], w_cmd[k]], np.float32)
