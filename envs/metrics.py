"""Per-episode metrics as DynaNav defines them, plus instruction compliance.

success: within `success_radius` (1.5 m) of the goal before the timeout (the episode ends);
NE: final distance to the goal; SPL: success * d0 / max(d0, path length) with d0 the
straight-line start-goal distance; collision: sustained contact (>= 1 s of blocked motion) or
a person's body within 0.2 m of the robot's footprint, whoever moved; a collision does not end
the episode. Beyond DynaNav: compliance with the instruction's constraint (with where and
when it was first violated), clean success (successful, compliant, collision-free), path
length, time, the minimum distance to people and the exposure (seconds with a person's body
within `EXPOSURE_GAP`, 0.5 m, of the footprint).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from envs.layout import Instruction, SceneLayout
from envs.pedestrians import PEDESTRIAN_RADIUS
from envs.robot import FOOTPRINT_RADIUS, RobotState, footprint_centres

__all__ = ["COLLISION_EVENTS", "EXPOSURE_GAP", "EpisodeMonitor", "MetricParams", "crosses"]


COLLISION_EVENTS = 2
"""The rule a record's `collisions` list follows (its `collision_events` field): 2, since
session 55, one event as each person comes within the margin and one as each sustained contact
begins; 1 (records without the field), one event whenever no collision of either kind was
ongoing, so an ongoing collision hid the start of another (on 20 episodes of dynanav85 offset 0,
39 events under rule 1 are 50 under rule 2, every earlier one kept). Success and the collision
rate are the same under both."""

EXPOSURE_GAP = 0.5
"""Exposure: seconds some person's body is within this distance (m) of the robot's footprint,
collisions included (a collision is a gap below `MetricParams.person_margin`). A reported
quantity only, outside `MetricParams` (whose fields the frozen suites' hashes cover): it
changes no outcome of any episode. `exposure_ignoring` (session 42) counts the seconds in
which one of those people ignores the robot (walks their route through it): nearly every
collision with a person is with one of them."""


@dataclass(frozen=True)
class MetricParams:
    success_radius: float = 1.5
    contact_seconds: float = 1.0
    person_margin: float = 0.2
    yield_speed: float = 0.2
    yield_cone_deg: float = 60.0
    yield_seconds: float = 0.5
    """A yield violation: for this long in a row, a person within the instruction's distance
    ahead (inside the cone) and not walking away, while the robot moves toward them faster
    than `yield_speed`."""


def crosses(a0: np.ndarray, a1: np.ndarray, b0: np.ndarray, b1: np.ndarray) -> bool:
    """True when segments a0-a1 and b0-b1 intersect (proper or touching)."""

    def orient(p, q, r):
        return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])

    d1, d2 = orient(b0, b1, a0), orient(b0, b1, a1)
    d3, d4 = orient(a0, a1, b0), orient(a0, a1, b1)
    return (d1 * d2 <= 0) and (d3 * d4 <= 0) and not (d1 == d2 == 0)


@dataclass
class EpisodeMonitor:
    """Accumulates one episode's metrics step by step."""

    layout: SceneLayout
    params: MetricParams = field(default_factory=MetricParams)

    def __post_init__(self) -> None:
        sx, sy, _ = self.layout.start
        self.d0 = float(math.dist((sx, sy), self.layout.goal))
        self.path_length = 0.0
        self.time = 0.0
        self.contact_time = 0.0
        self.collisions: list[dict] = []
        self._in_contact_collision = False
        self._persons_in_collision: set[int] = set()
        self.min_person_dist = math.inf
        self.exposure = 0.0
        self.exposure_ignoring = 0.0
        self.prev = np.array([sx, sy])
        self.violation: dict | None = None
        self.off_preferred = 0.0
        self.yield_time = 0.0
        self.crossed = False
        ins = self.layout.instruction
        self._terrain_idx = None
        if ins is not None and ins.terrain is not None:
            labels = self.layout.terrain_labels()
            self._terrain_idx = labels.index(ins.terrain) if ins.terrain in labels else -1
        if ins is not None and ins.kind in ("keep_away", "pass_between"):
            self._named = [self.layout.body_named(n) for n in ins.objects]
            sub = dataclasses.replace(self.layout, bodies=tuple(self._named))
            self._named_fp = sub.footprints()

    def _violate(self, kind: str, where: np.ndarray, detail: str) -> None:
        if self.violation is None:
            self.violation = {
                "constraint": kind,
                "where": [round(float(where[0]), 2), round(float(where[1]), 2)],
                "t": round(self.time, 2),
                "detail": detail,
            }

    def update(
        self,
        state: RobotState,
        people_xy: np.ndarray,
        dt: float,
        people_vel: np.ndarray | None = None,
        people_ignoring: np.ndarray | None = None,
        people_index: np.ndarray | None = None,
    ) -> None:
        """Record one env step: the robot's new state, the people's positions (P, 2) and
        velocities (P, 2; zeros when omitted), which of them ignore the robot (P,; for
        `exposure_ignoring`, nobody when omitted) and their indices in the layout's
        `pedestrians` (P,; a person collision's `person`, the row itself when omitted)."""
        self._people_vel = np.zeros_like(people_xy) if people_vel is None else people_vel
        self.time += dt
        pos = np.array([state.x, state.y])
        step = float(np.linalg.norm(pos - self.prev))
        self.path_length += step
        self.contact_time = self.contact_time + dt if state.in_contact else 0.0
        centres = footprint_centres(state.x, state.y, state.yaw)
        hit_persons: list[int] = []
        if len(people_xy):
            gaps = (
                np.linalg.norm(people_xy[:, None, :] - centres[None], axis=2)
                - FOOTPRINT_RADIUS
                - PEDESTRIAN_RADIUS
            )
            person_gap = gaps.min(axis=1)
            person_dist = float(person_gap.min())
            self.min_person_dist = min(self.min_person_dist, person_dist)
            rows = np.flatnonzero(person_gap < self.params.person_margin)
            rows = rows[np.argsort(person_gap[rows], kind="stable")]  # the nearest first
            hit_persons = [int(people_index[r]) if people_index is not None else int(r) for r in rows]
            if person_dist < EXPOSURE_GAP:
                self.exposure += dt
                if people_ignoring is not None and bool(
                    (np.asarray(people_ignoring, bool) & (gaps.min(axis=1) < EXPOSURE_GAP)).any()
                ):
                    self.exposure_ignoring += dt
        contact_hit = self.contact_time >= self.params.contact_seconds - 1e-9
        # One event when a collision begins: with each person as they come within the margin,
        # and with the static scene when a contact has lasted `contact_seconds`; an ongoing
        # collision of one kind (or with one person) neither hides nor repeats another.
        began = {"t": round(self.time, 2), "where": [round(state.x, 2), round(state.y, 2)]}
        for person in hit_persons:
            if person not in self._persons_in_collision:
                self.collisions.append({**began, "kind": "person", "person": person})
        if contact_hit and not self._in_contact_collision:
            self.collisions.append({**began, "kind": "contact"})
        self._persons_in_collision = set(hit_persons)
        self._in_contact_collision = contact_hit
        self._check_instruction(state, pos, people_xy, step, dt)
        self.prev = pos

    def _check_instruction(
        self, state: RobotState, pos: np.ndarray, people_xy: np.ndarray, step: float, dt: float
    ) -> None:
        ins: Instruction | None = self.layout.instruction
        if ins is None:
            return
        if ins.kind == "forbidden_terrain":
            if int(self.layout.terrain_label_at(pos)[0]) == self._terrain_idx:
                self._violate(ins.kind, pos, f"entered {ins.terrain}")
        elif ins.kind == "preferred_terrain":
            if int(self.layout.terrain_label_at(pos)[0]) != self._terrain_idx:
                self.off_preferred += step
        elif ins.kind == "keep_away":
            d = (
                float(self._named_fp.sdf(footprint_centres(state.x, state.y, state.yaw)).min())
                - FOOTPRINT_RADIUS
            )
            if d < ins.distance:
                self._violate(
                    ins.kind, pos, f"{d:.2f} m from {', '.join(ins.objects)} (limit {ins.distance} m)"
                )
        elif ins.kind == "pass_between":
            a, b = self._named
            if crosses(self.prev, pos, np.array([a.x, a.y]), np.array([b.x, b.y])):
                self.crossed = True
        elif ins.kind == "yield" and len(people_xy):
            rel = people_xy - pos
            dist = np.linalg.norm(rel, axis=1)
            bearing = np.abs(
                np.arctan2(
                    np.sin(np.arctan2(rel[:, 1], rel[:, 0]) - state.yaw),
                    np.cos(np.arctan2(rel[:, 1], rel[:, 0]) - state.yaw),
                )
            )
            # Yielding concerns people coming toward or across the robot's way, not people
            # walking away ahead of it (moving away from the robot faster than 0.3 m/s).
            away = (self._people_vel * rel).sum(axis=1) / np.maximum(dist, 1e-6) > 0.3
            ahead = (dist < ins.distance) & (bearing < math.radians(self.params.yield_cone_deg)) & ~away
            # Violated when the robot keeps moving toward a close person for 0.5 s in a row.
            toward = state.v * np.cos(bearing)  # the robot's speed toward each person
            if bool((ahead & (toward > self.params.yield_speed)).any()):
                self.yield_time += dt
            else:
                self.yield_time = 0.0
            if self.yield_time >= self.params.yield_seconds - 1e-9:
                self._violate(
                    ins.kind,
                    pos,
                    f"kept moving toward a person within {ins.distance} m ahead for {self.yield_time:.1f} s",
                )

    def summary(self, final: RobotState, success: bool) -> dict:
        """The episode's record (one line of episodes.jsonl, minus the identifiers)."""
        ins = self.layout.instruction
        pos = np.array([final.x, final.y])
        if ins is not None and ins.kind == "preferred_terrain" and self.path_length > 0:
            frac = self.off_preferred / self.path_length
            if frac > ins.tolerance:
                self._violate(
                    ins.kind,
                    pos,
                    f"{100 * frac:.0f}% of the path off {ins.terrain} (limit {100 * ins.tolerance:.0f}%)",
                )
        if ins is not None and ins.kind == "pass_between" and not self.crossed:
            self._violate(ins.kind, pos, f"never passed between {' and '.join(ins.objects)}")
        ne = float(math.dist(pos, self.layout.goal))
        compliant = None if ins is None else self.violation is None
        collided = bool(self.collisions)
        return {
            "success": bool(success),
            "NE": ne,
            "SPL": float(success) * self.d0 / max(self.d0, self.path_length, 1e-9),
            "collision": collided,
            "collisions": self.collisions,
            "collision_events": COLLISION_EVENTS,
            "instruction": None if ins is None else ins.kind,
            "compliant": compliant,
            "violation": self.violation,
            "clean_success": bool(success and compliant is not False and not collided),
            "path_length": self.path_length,
            "time": self.time,
            "min_person_dist": None if math.isinf(self.min_person_dist) else self.min_person_dist,
            "exposure": self.exposure,
            "exposure_ignoring": self.exposure_ignoring,
            "d0": self.d0,
        }
