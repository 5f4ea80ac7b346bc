"""Diagnostic: the privileged expert's local planner driven by RECAST-MPC's own perception.

    python scripts/diag_expert_planner.py --method=mpc_expert_planner --suite=dynanav85 \\
        --workers=2 --out=DIR [every other scripts/eval.py flag]

The ladders of `diag_true_people.py` and `diag_expert_ladder.py` leave about 20 CR points
between RECAST-MPC and the expert's planner when both know the same about people (every
person's true state at constant velocity: RECAST-MPC 57.6 % in session 44's lattice regime,
the expert 37.6 %; with a camera's knowledge of people and of the static scene, the expert
35.3 %). This method asks whether those points sit in RECAST-MPC's planning step or in its
perception: RECAST-MPC runs as usual, every Delta (judge, AC maps, route memory, person
tracker, keep-away zones), but its command is replaced, at every control tick, by the
expert's local planner (`envs.methods.expert.ExpertMethod.act`'s algorithm, re-stated here on
these inputs):

* unicycle rollouts of the expert's lattice (forward speeds only, as `expert_cv_unknown_fwd`:
  the camera does not see behind), 1 s of the first command then one of four follow-ups,
  3 s, under the base's acceleration limits, from the odometry's pose and speeds;
* static feasibility: no footprint disc centre on a cell the route memory holds as blocked
  (depth obstacles inflated by the robot's half-width, and ground the current map scores
  below tau: forbidden terrain), nor inside a remembered keep-away zone's disc, except cells
  and zones the robot already stands on; ground never seen counts as free, as the expert's
  camera-map rung takes unseen bodies to be;
* cost: the route memory's cost-to-go at the rollout's end (RECAST-MPC's route to the goal or
  to its pass-between gate), clearance from blocked cells, proximity to the tracked people
  and the heading error against the cost-to-go's descent, as the expert scores them, plus the
  memory's terrain cost along the way (the expert's preferred-terrain term);
* people: the tracker's tracks at constant velocity over the 3 s, all of them treated as
  people who ignore the robot (`expert_cv_unknown`), a rollout intruding on the 0.3 m margin
  counting only when none keeps it, then the least intrusive;
* a yield (the judge gave people a radius): the expert's own test of moving toward a person
  close ahead, with the judge's radius.

It reads nothing of the simulator: every input is RECAST-MPC's. Until the route memory has a
route (the first answer), the navigator's own command (its wait and its turn toward the goal)
is sent. It is not a method of the package (the policy never imports `envs`): a diagnostic.

`mpc_expert_planner_camera_people` also replaces the tracker by the true state of the people
the camera could show (`diag_true_people.camera_people`), and
`mpc_expert_planner_true_map_camera_people` puts the true walls in the route memory as well
(`diag_true_map.install_true_map`); both are privileged. Session 51, offset 0
(`docs/results/dynanav85_avx512/mpc_expert_planner*`), SR / CR / compliance: 78.8 / 71.8 /
82.8, 75.3 / 52.9 / 84.4 and 85.9 / 55.3 / 87.5, against RECAST-MPC's 82.4 / 69.4 / 92.2 and
its own planner with the camera's true people 80.0 / 62.4 / 89.1: the expert's planner gains
on RECAST-MPC's only when the people are known exactly, and about 20 points remain to the
expert's camera-map rung (35.3). Compliance falls because this planner has no pass-between,
survey or zone-edge rules of its own. With each person's ground point pushed 0.2 m on along the
ray (`--set person_depth=0.2`, the tracker's near-side bias; `mpc_expert_planner_depth02.*`),
offsets 0 and 1: 80.0 / 63.5 / 84.4 and 75.3 / 54.1 / 78.1, against RECAST-MPC's 82.4 / 69.4
/ 92.2 and 85.9 / 64.7 / 95.3 (over the two, CR 24 episodes better and 10 worse, p 0.024; SR
11 won and 22 lost; compliance 6 won and 22 lost).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
from scipy.ndimage import distance_transform_edt

sys.path.insert(0, str(Path(__file__).resolve().parent))
import eval as ev  # registers mpc
from diag_true_map import install_true_map
from diag_true_people import camera_people

from envs.methods.expert import ExpertParams, choose_rollout, lattice_commands, lattice_rollouts
from envs.pedestrians import PEDESTRIAN_RADIUS
from envs.robot import FOOTPRINT_OFFSETS, FOOTPRINT_RADIUS, RobotLimits
from recast_policy.perception import frame_from_env
from recast_policy.planning.planner import PlanStatus
from recast_policy.planning.route import BLOCKED, RouteGuide, world_to_body
from recast_policy.runtime.method import RecastMPCMethod

FORWARD = (0.0, 0.2, 0.4, 0.6, 0.8, 1.0)
"""The expert's speeds without its reverse."""


def field_at(guide: RouteGuide, xy: np.ndarray) -> np.ndarray:
    """Cost-to-go of world points (..., 2) on the route's crop (its border beyond it)."""
    ij = np.floor((xy - np.asarray(guide.origin)) / guide.resolution).astype(np.int64)
    i = np.clip(ij[..., 0], 0, guide.field.shape[0] - 1)
    j = np.clip(ij[..., 1], 0, guide.field.shape[1] - 1)
    return guide.field[i, j]


class ExpertPlannerOnRecast:
    """RECAST-MPC's perception, the expert's local planner (module docstring)."""

    name = "mpc_expert_planner"
    privileged = False

    def __init__(
        self, judge_noise: float = 1.0, lag: tuple[int, int] = (2, 6), config: Any = None, route: bool = True
    ) -> None:
        self.inner = RecastMPCMethod(judge_noise=judge_noise, lag=lag, config=config, route=route)
        self.p = ExpertParams(simulate_people=False, w_future=0.0, speeds=FORWARD)
        self.lim = RobotLimits()
        self.cmds = lattice_commands(self.p.speeds, self.p.turn_rates, self.lim.w_max)
        self.nav: Any = None

    def reset(self, obs: dict, info: dict, env: Any = None) -> None:
        self.inner.reset(obs, info)
        self.nav = self.inner.nav
        if self.nav.memory is None:
            raise RuntimeError("mpc_expert_planner needs the route memory (RouteConfig.enabled)")
        self.guide: RouteGuide | None = None
        self._odom: tuple[int, np.ndarray] | None = None
        self.v = self.w = 0.0
        self._dist: np.ndarray | None = None
        self._dist_at = -1

    def _measure(self, step: int, pose: np.ndarray) -> None:
        prev, self._odom = self._odom, (step, pose.copy())
        if prev is None or step <= prev[0]:
            return
        dt = (step - prev[0]) * self.nav.cfg.env_dt
        dyaw = math.remainder(float(pose[2] - prev[1][2]), 2.0 * math.pi)
        mid = float(prev[1][2]) + 0.5 * dyaw
        d = pose[:2] - prev[1][:2]
        self.v = float(d[0] * math.cos(mid) + d[1] * math.sin(mid)) / dt
        self.w = dyaw / dt

    def _static_extra(self, discs: np.ndarray, here: np.ndarray) -> np.ndarray:
        """(C,) further static feasibility of the rollouts' footprint discs (C, T, 3, 2), given
        the discs (3, 2) where the robot stands: none here."""
        return np.ones(discs.shape[0], bool)

    def _clearance(self, xy: np.ndarray) -> np.ndarray:
        """Metres from world points (N, 2) to the nearest cell the memory holds as blocked."""
        mem = self.nav.memory
        if self._dist is None or self._dist_at != mem.updates:
            self._dist = distance_transform_edt(mem.state != BLOCKED) * mem.cfg.resolution
            self._dist_at = mem.updates
        ij = np.clip(mem.index(xy), 0, mem.n - 1)
        return self._dist[ij[:, 0], ij[:, 1]]

    def _perceive(self, obs: dict, info: dict) -> tuple[Any, np.ndarray, np.ndarray]:
        """The frame, its odometry pose and the navigator's own command (its perception runs
        every Delta); the route memory's newest route is kept as the planner's guide."""
        frame = frame_from_env(obs, info)
        pose = np.asarray(frame.pose, float)
        self._measure(int(frame.step), pose)
        own = self.inner.act(obs, info)
        rec = self.nav.record
        if rec is not None and rec.step == frame.step and getattr(rec, "route", None) is not None:
            self.guide = rec.route
        return frame, pose, own

    def act(self, obs: dict, info: dict) -> np.ndarray:
        frame, pose, own = self._perceive(obs, info)
        if self.guide is None:
            return own
        return self._plan(pose, frame.step * self.nav.cfg.env_dt)

    def _plan(self, pose: np.ndarray, now: float) -> np.ndarray:
        nav, p, mem = self.nav, self.p, self.nav.memory
        x, y, yaw, v_roll = lattice_rollouts(tuple(pose), self.v, self.w, self.cmds, p, self.lim)
        v_cmd, w_cmd = self.cmds[0], self.cmds[1]
        c, n = x.shape
        discs = np.stack(
            [
                x[..., None] + FOOTPRINT_OFFSETS * np.cos(yaw[..., None]),
                y[..., None] + FOOTPRINT_OFFSETS * np.sin(yaw[..., None]),
            ],
            -1,
        )  # (C, T, 3, 2)
        flat = discs.reshape(-1, 2)
        ij = np.clip(mem.index(flat), 0, mem.n - 1)
        blocked = (mem.state[ij[:, 0], ij[:, 1]] == BLOCKED).reshape(c, n, 3)
        here = np.stack(
            [
                pose[0] + FOOTPRINT_OFFSETS * math.cos(pose[2]),
                pose[1] + FOOTPRINT_OFFSETS * math.sin(pose[2]),
            ],
            -1,
        )
        hij = np.clip(mem.index(here), 0, mem.n - 1)
        on = mem.state[hij[:, 0], hij[:, 1]] == BLOCKED
        if on.any():  # the cells the robot already stands on do not count
            lin = ij[:, 0] * mem.n + ij[:, 1]
            blocked &= ~np.isin(lin, hij[on, 0] * mem.n + hij[on, 1]).reshape(c, n, 3)
        static_ok = ~blocked.any(axis=(1, 2)) & self._static_extra(discs, here)
        for centre, radius in nav._zone_discs() if nav.cfg.keep_away_memory else ():
            d0 = float(np.min(np.linalg.norm(here - centre, axis=1)))
            if d0 <= radius:  # inside already: only ways that never go deeper
                dk = np.linalg.norm(discs - centre, axis=-1).min(axis=2)
                static_ok &= dk.min(axis=1) >= d0 - 0.005
            else:
                static_ok &= np.linalg.norm(discs - centre, axis=-1).min(axis=(1, 2)) > radius
        clear = self._clearance(flat).reshape(c, n, 3).min(axis=2)
        guide = self.guide
        end = np.stack([x[:, -1], y[:, -1]], 1)
        cost = field_at(guide, end)
        cost = cost + p.w_clearance * np.clip(0.4 - clear, 0, None).sum(axis=1) * p.dt
        centres = np.stack([x, y], -1).reshape(-1, 2)
        cij = np.clip(mem.index(centres), 0, mem.n - 1)
        terrain = mem.cost[cij[:, 0], cij[:, 1]].reshape(c, n)
        cost = cost + 3.0 * terrain.mean(axis=1) * np.abs(v_cmd)
        t = (np.arange(1, n + 1) * p.dt)[:, None]  # (T, 1)
        people = nav.tracker.state_body(np.zeros(3), now) if nav.tracker is not None else np.zeros((0, 4))
        violation = np.zeros(c)
        yield_bad = np.zeros(c)
        if len(people):
            pp = people[:, None, :2] + people[:, None, 2:4] * t.T[..., None]  # (P, T, 2) world
            gap = np.linalg.norm(discs[:, :, :, None, :] - pp.transpose(1, 0, 2)[None, :, None], axis=-1)
            gap = gap.min(axis=2) - FOOTPRINT_RADIUS - PEDESTRIAN_RADIUS  # (C, T, P)
            weight = np.exp(-t / p.violation_decay)  # (T, 1)
            violation = (np.clip(p.person_margin - gap, 0, None) * weight[None]).sum(axis=(1, 2)) * p.dt
            cost = cost + p.w_people * np.clip(p.person_soft - gap.min(axis=2), 0, None).sum(axis=1) * p.dt
            radius = float(nav._yield_radius)
            if radius > 0:
                yield_bad = self._yield_seconds(x, y, yaw, v_roll, pp, people[:, 2:4], radius)
        ex, ey = np.array([guide.resolution, 0.0]), np.array([0.0, guide.resolution])
        gx = field_at(guide, end + ex) - field_at(guide, end - ex)
        gy = field_at(guide, end + ey) - field_at(guide, end - ey)
        desired = np.arctan2(-gy, -gx)
        cost = cost + p.w_heading * np.abs(np.angle(np.exp(1j * (yaw[:, -1] - desired))))
        people_ok = violation <= 0
        soft_ok = yield_bad <= 0
        k = choose_rollout(cost, static_ok, people_ok, soft_ok, violation, yield_bad)
        if k is None:
            return np.zeros(2, np.float32)
        return np.array([v_cmd[k], w_cmd[k]], np.float32)

    def _yield_seconds(
        self,
        x: np.ndarray,
        y: np.ndarray,
        yaw: np.ndarray,
        v_roll: np.ndarray,
        pp: np.ndarray,
        vel0: np.ndarray,
        distance: float,
    ) -> np.ndarray:
        """(C,) seconds within `yield_horizon` each rollout moves toward a predicted person close
        ahead who is not walking away: the expert's yield test with the judge's radius."""
        p = self.p
        n = round(p.yield_horizon / p.dt)
        vel = np.diff(np.concatenate([pp[:, :1] - vel0[:, None] * p.dt, pp], 1), axis=1) / p.dt
        rel = pp[None, :, :n].transpose(0, 2, 1, 3) - np.stack([x[:, :n], y[:, :n]], -1)[:, :, None]
        dist = np.linalg.norm(rel, axis=-1)  # (C, n, P)
        bearing = np.abs(np.angle(np.exp(1j * (np.arctan2(rel[..., 1], rel[..., 0]) - yaw[:, :n, None]))))
        away = (vel[None, :, :n].transpose(0, 2, 1, 3) * rel).sum(-1) / np.maximum(dist, 1e-6) > 0.4
        ahead = (dist < distance + 0.3) & (bearing < math.radians(70)) & ~away
        toward = v_roll[:, :n, None] * np.cos(bearing)
        return ((ahead & (toward > 0.12)).any(axis=2)).sum(axis=1) * p.dt


class ExpertPlannerCameraPeople(ExpertPlannerOnRecast):
    """`mpc_expert_planner` whose tracker is replaced by the true state of the people the
    camera could show (`diag_true_people.camera_people`): privileged."""

    name = "mpc_expert_planner_camera_people"
    privileged = True

    def reset(self, obs: dict, info: dict, env: Any = None) -> None:
        if env is None:
            raise RuntimeError(f"{self.name} needs the environment (privileged)")
        super().reset(obs, info)
        if self.nav.tracker is None:
            raise RuntimeError(f"{self.name} needs the navigator's person tracker (people=None)")
        self.nav.tracker.state_body = camera_people(env)


class ExpertPlannerTrueMapCameraPeople(ExpertPlannerCameraPeople):
    """`mpc_expert_planner_camera_people` whose route memory also holds the scene's true walls
    and forgets depth phantoms (`diag_true_map.install_true_map`): privileged."""

    name = "mpc_expert_planner_true_map_camera_people"

    def reset(self, obs: dict, info: dict, env: Any = None) -> None:
        super().reset(obs, info, env)
        install_true_map(self.inner, env)


class ExpertPlannerOnGo(ExpertPlannerOnRecast):
    """`mpc_expert_planner` only while the navigator's own plan is a GO of its MPC: its
    turns on the spot (search, survey, look-around), back-offs, stops and waits, and its
    survey's and seek's plans are sent as they are, so its pass-between, zone-edge and
    first-answer rules stay (a planner mode that could replace MPPI inside the runtime)."""

    name = "mpc_expert_planner_go"

    def act(self, obs: dict, info: dict) -> np.ndarray:
        nav = self.nav
        frame, pose, own = self._perceive(obs, info)
        rec, plan = nav.record, nav.plan
        rules = rec is None or "survey" in rec.timings_ms or plan is None or plan.status != PlanStatus.GO
        rules = rules or nav.speed_scale * nav.person_scale <= 0.0  # a stale pivot's or a yield's hold
        if self.guide is None or rules:
            return own
        return self._plan(pose, frame.step * nav.cfg.env_dt)


class ExpertPlannerRules(ExpertPlannerOnRecast):
    """`mpc_expert_planner` that keeps RECAST-MPC's instruction rules: the survey, seek and
    look-around plans and the holds (stale pivot, yield hold) are the navigator's own; the
    expert's planner also refuses cells the last decision's MPC grid blocks (the current
    depth obstacles, the ground memory's forbidden ground and its margin, the keep-away
    zones), and its forward speed takes the navigator's yield caps and person slow-down.
    Everything else (GO, the view rule's turns, stops, waits, back-offs) is the expert's."""

    name = "mpc_expert_planner_rules"

    def act(self, obs: dict, info: dict) -> np.ndarray:
        nav = self.nav
        frame, pose, own = self._perceive(obs, info)
        rec = nav.record
        rules = rec is None or "survey" in rec.timings_ms or nav.speed_scale <= 0.0 or nav.person_scale <= 0.0
        if self.guide is None or rules:
            return own
        self._grid = (rec.grid, np.asarray(nav.plan_pose, float)) if rec.grid is not None else None
        v, w = self._plan(pose, frame.step * nav.cfg.env_dt)
        cfg = nav.cfg
        v *= nav.speed_scale * nav.person_scale
        capped = nav._yield_hold or (cfg.yield_cap_always and cfg.yield_in_mpc and nav._yield_radius > 0)
        if capped and v > 0.0:
            v = min(v, nav._yield_cap(frame))
        if nav._yield_radius > 0 and abs(w) > cfg.yield_blind_turn:
            v = min(v, cfg.yield_blind_speed)
        nav.v_prev, nav.w_prev = float(v), float(w)
        return np.array([v, w], np.float32)

    def _grid_blocked(self, flat: np.ndarray) -> np.ndarray:
        """(N,) world points on a cell the last decision's MPC grid blocks (or, for any point,
        its margin); off the grid: free."""
        if self._grid is None:
            return np.zeros(len(flat), bool)
        grid, at = self._grid
        bev = grid.bev
        body = world_to_body(at, flat)
        i = np.floor((body[:, 0] - bev.x_min) / bev.resolution).astype(np.int64)
        j = np.floor((body[:, 1] - bev.y_min) / bev.resolution).astype(np.int64)
        inside = (i >= 0) & (i < bev.nx) & (j >= 0) & (j < bev.ny)
        i, j = np.clip(i, 0, bev.nx - 1), np.clip(j, 0, bev.ny - 1)
        bad = grid.blocked[0].numpy()
        if grid.margin is not None:
            bad = bad | grid.margin[0].numpy()
        return inside & bad[i, j]

    def _static_extra(self, discs: np.ndarray, here: np.ndarray) -> np.ndarray:
        c, n = discs.shape[:2]
        hit = self._grid_blocked(discs.reshape(-1, 2)).reshape(c, n, 3)
        start = self._grid_blocked(here)  # discs already on such cells: leaving is allowed
        hit &= ~start[None, None, :]
        return ~hit.any(axis=(1, 2))


METHODS = {
    cls.name: cls
    for cls in (
        ExpertPlannerOnRecast,
        ExpertPlannerCameraPeople,
        ExpertPlannerTrueMapCameraPeople,
        ExpertPlannerOnGo,
        ExpertPlannerRules,
    )
}


if __name__ == "__main__":
    ev.METHODS.update(METHODS)
    ev.RECAST_METHODS = (*ev.RECAST_METHODS, *METHODS)
    ev.main(ev.cli(description=__doc__))
