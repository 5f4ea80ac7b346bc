"""Pedestrians: a social-force crowd (Helbing & Molnar 1995) walking purposeful routes.

Each person walks its route's waypoints at a preferred speed, repelled by the other people,
by the static footprints and, unless it ignores the robot, by the robot (which it treats as
one more, wider pedestrian). All state is numpy; a step is deterministic.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from envs.geometry import Footprints
from envs.layout import Pedestrian
from envs.robot import FOOTPRINT_OFFSETS, FOOTPRINT_RADIUS

__all__ = ["PEDESTRIAN_RADIUS", "Crowd", "SocialForceParams"]

PEDESTRIAN_RADIUS = 0.25
SPAWN_CLEARANCE = 1.0
"""A delayed person appears only once the robot's footprint is this far (m) from its spawn."""
SPAWN_PERSON_GAP = 0.1
"""Revision 1: a delayed person appears only once everyone already there is this far (m, body
to body) from its spawn."""


@dataclass(frozen=True)
class SocialForceParams:
    relaxation: float = 0.5
    """tau: seconds to reach the preferred velocity."""
    a_people: float = 2.0
    b_people: float = 0.3
    a_walls: float = 3.0
    b_walls: float = 0.15
    robot_space: float = 0.35
    """Personal space people who see the robot keep from its footprint (m): the robot's body
    (three 0.25 m discs along its axis, `envs.robot`) is inflated by this much."""
    a_robot: float = 3.0
    b_robot: float = 0.3
    robot_sidestep: float = 1.0
    """Sideways share of the robot's repulsion (people who see the robot walk around it)."""
    max_speed_factor: float = 1.3
    waypoint_tolerance: float = 0.4
    anisotropy: float = 0.4
    """lambda: weight of forces from behind (1 = isotropic)."""
    revision: int = 0
    """0: the dynamics the frozen `dynanav85` runs under, with two defects found in session 55:
    a person who has not yet appeared (invisible, outside the metrics) still repels the people
    walking (on dynanav85 offset 0, with the robot held at its start, 63 of the 85 episodes have
    someone walk more than 0.1 m elsewhere because of it), and a delayed person may appear
    on top of someone walking past its spawn. 1: neither (`recast_nav/*-v1`, suite
    `dynanav85r1`). The frozen suite keeps 0 so that its records stay reproducible; this field
    enters a suite's hash only when it is not 0 (`envs.protocol.dynamics_definition`)."""

    def __post_init__(self) -> None:
        if self.revision not in (0, 1):
            raise ValueError(f"SocialForceParams.revision must be 0 or 1, got {self.revision!r}")


class Crowd:
    """State of every pedestrian of an episode."""

    def __init__(
        self, specs: tuple[Pedestrian, ...], footprints: Footprints, params: SocialForceParams | None = None
    ):
        self.specs = specs
        self.fp = footprints
        self.p = params or SocialForceParams()
        n = len(specs)
        self.pos = np.array([s.route[0] for s in specs], float).reshape(n, 2)
        self.vel = np.zeros((n, 2))
        self.target = np.ones(n, dtype=np.int64)
        self.direction = np.ones(n, dtype=np.int64)
        self.speed = np.array([s.speed for s in specs], float)
        self.ignores = np.array([s.ignores_robot for s in specs], bool)
        self.delay = np.array([s.delay for s in specs], float)
        self.done = np.array([len(s.route) < 2 for s in specs], bool)
        self.started = self.delay <= 0
        """Whether each person has appeared: at its delay, once the robot is clear of its spawn
        point (nobody materialises on top of the robot) and, under revision 1, once nobody
        already there stands on it; people with no delay are there from the start."""
        self.time = 0.0

    def __len__(self) -> int:
        return len(self.specs)

    @property
    def heading(self) -> np.ndarray:
        return np.arctan2(self.vel[:, 1], self.vel[:, 0])

    def _goals(self) -> np.ndarray:
        g = np.empty((len(self), 2))
        for i, s in enumerate(self.specs):
            g[i] = s.route[min(self.target[i], len(s.route) - 1)]
        return g

    def _advance_targets(self) -> None:
        for i, s in enumerate(self.specs):
            if self.done[i]:
                continue
            if np.linalg.norm(np.subtract(s.route[self.target[i]], self.pos[i])) < self.p.waypoint_tolerance:
                nxt = self.target[i] + self.direction[i]
                if 0 <= nxt < len(s.route):
                    self.target[i] = nxt
                elif s.loop:
                    self.direction[i] *= -1
                    self.target[i] += self.direction[i]
                else:
                    self.done[i] = True

    def predict(self, steps: int, dt: float, robot_xy: np.ndarray, robot_yaw: float = 0.0) -> np.ndarray:
        """(steps, N, 2) future positions by running the model on a copy (robot held still).

        Exact for people who ignore the robot and never meet those who see it; approximate
        otherwise. Only a privileged planner may call this.
        """
        return self.twin().walk(steps, dt, robot_xy, robot_yaw)

    def twin(self) -> Crowd:
        """A copy whose steps leave this crowd's state as it is."""
        twin = copy.copy(self)
        for name in ("pos", "vel", "target", "direction", "done", "started"):
            setattr(twin, name, getattr(self, name).copy())
        return twin

    def walk(self, steps: int, dt: float, robot_xy: np.ndarray, robot_yaw: float = 0.0) -> np.ndarray:
        """(steps, N, 2) positions after each of `steps` steps of this crowd, the robot held still
        at `robot_xy` (on a `twin`, a prediction)."""
        out = np.empty((steps, len(self), 2))
        for k in range(steps):
            self.step(dt, robot_xy, np.zeros(2), robot_yaw)
            out[k] = self.pos
        return out

    def step(self, dt: float, robot_xy: np.ndarray, robot_vel: np.ndarray, robot_yaw: float = 0.0) -> None:
        """Advance every person by `dt` seconds given the robot's position and yaw.

        People who see the robot are repelled by the nearest disc of its footprint, so a
        person ahead of its nose keeps the same space as one beside it. The repulsion depends
        on where the robot is, not on how it moves (Helbing & Molnar's static potential):
        `robot_vel` is accepted for callers that have it and is not read.
        """
        self.time += dt
        n = len(self)
        if n == 0:
            return
        self._advance_targets()
        rx, ry = np.asarray(robot_xy, float)
        c, sn = np.cos(robot_yaw), np.sin(robot_yaw)
        discs = np.stack([rx + FOOTPRINT_OFFSETS * c, ry + FOOTPRINT_OFFSETS * sn], 1)
        robot_gap = np.linalg.norm(self.pos[:, None, :] - discs[None], axis=2) - FOOTPRINT_RADIUS
        nearest = np.argmin(robot_gap, axis=1)
        due = (self.time >= self.delay) & (robot_gap.min(axis=1) > SPAWN_CLEARANCE) & ~self.started
        if self.p.revision >= 1 and due.any():
            # One at a time in index order, each against everyone there by then (those released
            # before it in this step included), so two people due together on one spot do not
            # both appear.
            gap = np.linalg.norm(self.pos[:, None, :] - self.pos[None, :, :], axis=2) - 2 * PEDESTRIAN_RADIUS
            for i in np.flatnonzero(due):
                if not ((gap[i] < SPAWN_PERSON_GAP) & self.started).any():
                    self.started[i] = True
        else:
            self.started |= due
        active = self.started & ~self.done
        to_goal = self._goals() - self.pos
        dist = np.linalg.norm(to_goal, axis=1, keepdims=True)
        desired = np.where(dist > 1e-6, to_goal / np.maximum(dist, 1e-6), 0.0) * self.speed[:, None]
        force = (desired - self.vel) / self.p.relaxation
        e = np.where(np.linalg.norm(self.vel, axis=1, keepdims=True) > 0.05, desired, self.vel)
        e = e / np.maximum(np.linalg.norm(e, axis=1, keepdims=True), 1e-6)

        def repulse(
            others: np.ndarray, radii: np.ndarray, a: float, b: float, mask: np.ndarray
        ) -> np.ndarray:
            d = self.pos[:, None, :] - others[None, :, :]  # (n, m, 2)
            dn = np.linalg.norm(d, axis=2)
            nrm = d / np.maximum(dn, 1e-6)[..., None]
            mag = a * np.exp((radii - dn) / b)
            cos = -(nrm * e[:, None, :]).sum(axis=2)
            w = self.p.anisotropy + (1 - self.p.anisotropy) * (1 + cos) / 2
            return ((mag * w * mask)[..., None] * nrm).sum(axis=1)

        if n > 1:
            others = ~np.eye(n, dtype=bool)
            if self.p.revision >= 1:
                others &= self.started[None, :]  # nobody is pushed by someone not yet there
            force += repulse(
                self.pos, np.full(n, 2 * PEDESTRIAN_RADIUS), self.p.a_people, self.p.b_people, others
            )
        d = self.pos - discs[nearest]
        dn = np.linalg.norm(d, axis=1)
        nrm = d / np.maximum(dn, 1e-6)[:, None]
        reach = PEDESTRIAN_RADIUS + FOOTPRINT_RADIUS + self.p.robot_space
        cos = -(nrm * e).sum(axis=1)
        w = self.p.anisotropy + (1 - self.p.anisotropy) * (1 + cos) / 2
        mag = self.p.a_robot * np.exp((reach - dn) / self.p.b_robot) * w * ~self.ignores
        # Walk around the robot rather than push against it: a sideways component toward
        # the side the person's desired direction already leans to (a head-on standoff
        # between a waiting robot and a person otherwise never resolves).
        tang = np.stack([-nrm[:, 1], nrm[:, 0]], 1)
        side = np.where((tang * desired).sum(axis=1) >= 0, 1.0, -1.0)
        force += mag[:, None] * (nrm + self.p.robot_sidestep * side[:, None] * tang)
        if len(self.fp.boxes) or len(self.fp.discs):
            d, g = self.fp.sdf_grad(self.pos)
            force += (self.p.a_walls * np.exp((PEDESTRIAN_RADIUS - d) / self.p.b_walls))[:, None] * g
        vel = self.vel + dt * force
        vmax = self.p.max_speed_factor * self.speed[:, None]
        sp = np.linalg.norm(vel, axis=1, keepdims=True)
        vel = np.where(sp > vmax, vel / np.maximum(sp, 1e-9) * vmax, vel)
        vel[~active] = 0.0
        self.vel = vel
        self.pos = self.pos + dt * vel
