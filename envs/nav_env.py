"""Instruction-guided point-goal navigation among moving pedestrians, in PyBullet.

## Description
A Vision60 quadruped (its base moved kinematically under (v, omega) commands) must reach a
point goal in a procedurally generated hospital, office, warehouse or outdoor scene while
people walk purposeful routes, optionally under a language instruction whose structured
constraint the simulator checks. Control runs at 10 Hz.

## Action space
`Box([v_min, -w_max], [v_max, w_max])`, float32: forward speed (m/s) and yaw rate (rad/s).
Out-of-range commands are clipped to the box, then rate-limited by the acceleration limits
(`RobotLimits`); a non-finite or mis-shaped action raises `ValueError` and leaves the
simulation untouched. Motion into an obstacle is blocked: the robot stays in contact.

## Observation space (Dict)
| key            | shape / type          | meaning                                              |
|----------------|-----------------------|------------------------------------------------------|
| `rgb`          | (224, 224, 3) uint8   | ego camera                                           |
| `depth`        | (224, 224) float32    | metric depth along the optical axis, m (far = 30)    |
| `segmentation` | (224, 224) int32      | instance id per pixel (-1: sky); labels in `info`    |
| `pose`         | (3,) float64          | world pose (x, y, yaw) for odometry (drift optional) |
| `goal`         | (2,) float32          | goal position in the body frame, m                   |
| `instruction`  | Text                  | the episode's instruction ("" when none)             |

`info` carries plain simulator data for the judge and grounding backends: `camera`
(intrinsics and extrinsics), `instance_labels` (id -> label), `visible_objects` (id, label,
name, box, pixel count, for bodies and people with at least `min_object_pixels` pixels),
`people` (x, y, yaw, vx, vy each), `constraint` (the instruction's structured form),
`terrain_labels`, and the running metrics (`success`, `collision`, `in_contact`, ...).

## Rewards
Progress toward the goal (m) per step, +10 on success, -1 on each new collision event (one
per person as each comes within the margin, one per sustained contact as it begins; before
session 55 an ongoing collision hid the start of another, `envs.metrics.COLLISION_EVENTS`).

## Episode end
`terminated` when the robot is within 1.5 m of the goal; `truncated` at the timeout
(`timeout_seconds(d0)`: 20 s + 3 d0 / v_max). A collision does not end the episode.
A step after the end logs a warning (time and metrics keep running) until `reset()`; a
step after `close()` raises `RuntimeError`.

## Arguments
`family` (hospital | office | warehouse | outdoor), `render_mode` ("rgb_array": a top-down
view), `depth_noise` (relative sigma, 0 = off), `odom_drift` (m and rad per sqrt(s), 0 = off),
`min_object_pixels` (30), `limits` (`RobotLimits`), `camera` (`EgoCamera`; any width and
height, square pixels), `pedestrians` (`SocialForceParams`; the -v1 ids set `revision=1`).
`reset(seed=s)` generates the layout from the seed; `reset(options={"layout": SceneLayout})`
runs an explicit scenario, its sensor noise seeded from `seed` when one is given. Any other
option key, a non-finite start or goal, or a start pose overlapping a body raises
`ValueError` and leaves the last episode as it was.

## Version history
v0: initial release (the frozen `dynanav85` suite's dynamics).
v1: two fixes to the crowd (`SocialForceParams.revision = 1`): people who have not yet
appeared no longer push those walking, and a delayed person waits until nobody stands on its
spawn. Suite `dynanav85r1` runs dynanav85's layouts under it.
"""

from __future__ import annotations

import logging
import math
import numbers
import string
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from envs.layout import SceneLayout
from envs.metrics import EpisodeMonitor, MetricParams
from envs.pedestrians import Crowd, SocialForceParams
from envs.robot import RobotLimits, RobotState, free_pose, step_robot
from envs.world import EgoCamera, World, draw_top_down

__all__ = ["DT", "RecastNavEnv", "timeout_seconds"]

logger = logging.getLogger(__name__)

DT = 0.1
RESET_OPTIONS = frozenset({"layout"})
MAX_INSTRUCTION = 1024
CHARSET = frozenset(string.printable)


def timeout_seconds(d0: float, v_max: float = RobotLimits().v_max) -> float:
    """One timeout formula for every method: 20 s plus three times the straight-line time."""
    return 20.0 + 3.0 * d0 / v_max


class RecastNavEnv(gym.Env):
    metadata: ClassVar[dict] = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        family: str = "hospital",
        render_mode: str | None = None,
        depth_noise: float = 0.0,
        odom_drift: float = 0.0,
        min_object_pixels: int = 30,
        limits: RobotLimits | None = None,
        camera: EgoCamera | None = None,
        pedestrians: SocialForceParams | None = None,
    ):
        from envs.scenes import FAMILIES

        if family not in FAMILIES:
            raise ValueError(f"unknown scene family {family!r}; valid: {', '.join(sorted(FAMILIES))}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}"
            )
        depth_noise, odom_drift = float(depth_noise), float(odom_drift)
        if not (math.isfinite(depth_noise) and depth_noise >= 0.0):
            raise ValueError(f"RecastNavEnv.depth_noise must be finite and >= 0, got {depth_noise!r}")
        if not (math.isfinite(odom_drift) and odom_drift >= 0.0):
            raise ValueError(f"RecastNavEnv.odom_drift must be finite and >= 0, got {odom_drift!r}")
        # Below 1, bodies with no pixel in view would pass the count test with inverted boxes.
        if (
            isinstance(min_object_pixels, bool)
            or not isinstance(min_object_pixels, numbers.Integral)
            or min_object_pixels < 1
        ):
            raise ValueError(f"RecastNavEnv.min_object_pixels must be an int >= 1, got {min_object_pixels!r}")
        self.family = family
        self.render_mode = render_mode
        self.depth_noise = depth_noise
        self.odom_drift = odom_drift
        self.min_object_pixels = int(min_object_pixels)
        self.limits = limits or RobotLimits()
        self.camera = camera or EgoCamera()
        if pedestrians is not None and not isinstance(pedestrians, SocialForceParams):
            raise ValueError(
                f"RecastNavEnv.pedestrians must be a SocialForceParams, got {type(pedestrians).__name__}"
            )
        self.pedestrian_params = pedestrians or SocialForceParams()
        self.metric_params = MetricParams()
        c = self.camera
        self.action_space = spaces.Box(
            np.array([self.limits.v_min, -self.limits.w_max], np.float32),
            np.array([self.limits.v_max, self.limits.w_max], np.float32),
            dtype=np.float32,
        )
        self.observation_space = spaces.Dict(
            {
                "rgb": spaces.Box(0, 255, (c.height, c.width, 3), np.uint8),
                "depth": spaces.Box(0.0, c.far, (c.height, c.width), np.float32),
                "segmentation": spaces.Box(-1, 2**20, (c.height, c.width), np.int32),
                "pose": spaces.Box(-np.inf, np.inf, (3,), np.float64),
                "goal": spaces.Box(-np.inf, np.inf, (2,), np.float32),
                "instruction": spaces.Text(MAX_INSTRUCTION, min_length=0, charset=CHARSET),
            }
        )
        self.world: World | None = None
        self.layout: SceneLayout | None = None

    # -- episode --------------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        options = dict(options or {})
        unknown = sorted(set(options) - RESET_OPTIONS)
        if unknown:
            raise ValueError(f"reset options: unknown key(s) {unknown}; valid: {sorted(RESET_OPTIONS)}")
        from envs.scenes import generate

        # Everything is built and checked before any of it replaces the last episode's state
        # (a given layout before the generator is even reseeded), so a refused reset leaves the
        # environment as it was.
        if "layout" in options:
            layout = options["layout"]
            if not isinstance(layout, SceneLayout):
                raise ValueError(f"options['layout'] must be a SceneLayout, got {type(layout).__name__}")
            parts = self._episode_parts(layout)
            super().reset(seed=seed)
            # A scenario's noise follows reset's seed when one is given (a hand-built layout's
            # own seed is usually 0, which would give every seed the same noise).
            noise_seed = layout.seed + 7919 if seed is None else [layout.seed + 7919, int(seed)]
        else:
            super().reset(seed=seed)
            ep_seed = int(self.np_random.integers(0, 2**31 - 1)) if seed is None else int(seed)
            layout = generate(self.family, ep_seed)
            parts = self._episode_parts(layout)
            noise_seed = layout.seed + 7919
        (sx, sy, syaw), fp, crowd, monitor = parts
        world = World(layout, self.camera, len(layout.pedestrians))
        if self.world is not None:
            self.world.close()
        self.layout, self.world, self.fp, self.crowd, self.monitor = layout, world, fp, crowd, monitor
        self.state = RobotState(sx, sy, syaw)
        self.steps = 0
        self.max_steps = math.ceil(timeout_seconds(self.monitor.d0, self.limits.v_max) / DT)
        self.path = [(sx, sy)]
        self.drift = np.zeros(3)
        self.noise_rng = np.random.default_rng(noise_seed)
        self._ended_warned = False
        self.success = False
        self._collisions_seen = 0
        return self._observe()

    def _episode_parts(
        self, layout: SceneLayout
    ) -> tuple[tuple[float, float, float], Any, Crowd, EpisodeMonitor]:
        """The start pose, footprints, crowd and monitor of `layout`, after checking it."""
        sx, sy, syaw = (float(v) for v in layout.start)
        if not all(math.isfinite(v) for v in (sx, sy, syaw, *layout.goal)):
            raise ValueError(f"layout start {layout.start} and goal {layout.goal} must be finite")
        fp = layout.footprints()
        if not free_pose(fp, sx, sy, syaw):
            raise ValueError(
                f"layout start pose ({sx:.2f}, {sy:.2f}, {syaw:.2f}) overlaps a body: "
                "the robot could never move"
            )
        crowd = Crowd(layout.pedestrians, fp, self.pedestrian_params)
        return (sx, sy, syaw), fp, crowd, EpisodeMonitor(layout, self.metric_params)

    def step(self, action: np.ndarray) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        if self.layout is None:
            raise RuntimeError("call reset() before step()")
        if self.world is None:
            raise RuntimeError("the environment is closed: call reset() before step()")
        if (self.steps >= self.max_steps or self.success) and not self._ended_warned:
            logger.warning(
                "step() after the episode ended (%s at step %d): time and metrics keep running; "
                "call reset() for a new episode",
                "terminated" if self.success else "truncated",
                self.steps,
            )
            self._ended_warned = True
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (2,):
            raise ValueError(f"action must have shape (2,) = (v, omega), got {a.shape}")
        if not np.isfinite(a).all():
            raise ValueError(f"action must be finite, got {a.tolist()}")
        a = np.clip(a, self.action_space.low, self.action_space.high)
        d_prev = math.dist((self.state.x, self.state.y), self.layout.goal)
        self.state = step_robot(self.state, float(a[0]), float(a[1]), DT, self.limits, self.fp)
        vel = np.array([self.state.v * math.cos(self.state.yaw), self.state.v * math.sin(self.state.yaw)])
        self.crowd.step(DT, np.array([self.state.x, self.state.y]), vel, self.state.yaw)
        active = self.crowd.started.copy() if len(self.crowd) else np.zeros(0, bool)
        self.monitor.update(
            self.state,
            self._people_xy(),
            DT,
            self.crowd.vel[active] if len(self.crowd) else None,
            self.crowd.ignores[active] if len(self.crowd) else None,
            np.flatnonzero(active) if len(self.crowd) else None,
        )
        self.steps += 1
        self.path.append((self.state.x, self.state.y))
        if self.odom_drift > 0:
            self.drift += self.noise_rng.normal(0.0, self.odom_drift * math.sqrt(DT), 3)
        d_now = math.dist((self.state.x, self.state.y), self.layout.goal)
        self.success = d_now <= self.metric_params.success_radius
        terminated = self.success
        truncated = (not terminated) and self.steps >= self.max_steps
        reward = d_prev - d_now + (10.0 if self.success else 0.0)
        new_collisions = len(self.monitor.collisions) - self._collisions_seen
        reward -= float(new_collisions)
        self._collisions_seen = len(self.monitor.collisions)
        obs, info = self._observe()
        if terminated or truncated:
            info["episode_metrics"] = self.monitor.summary(self.state, self.success)
        return obs, float(reward), bool(terminated), bool(truncated), info

    # -- observation ----------------------------------------------------------------------
    def _people_xy(self) -> np.ndarray:
        active = self.crowd.started.copy() if len(self.crowd) else np.zeros(0, bool)
        return self.crowd.pos[active] if len(self.crowd) else np.zeros((0, 2))

    def _observe(self) -> tuple[dict, dict]:
        s, layout, cam = self.state, self.layout, self.camera
        n = len(self.crowd)
        visible = self.crowd.started.copy() if n else np.zeros(0, bool)
        self.world.place((s.x, s.y, s.yaw), self.crowd.pos, self.crowd.heading, visible)
        rgb, depth, seg = self.world.render_ego((s.x, s.y, s.yaw))
        if self.depth_noise > 0:
            depth = np.clip(
                depth * (1 + self.noise_rng.normal(0, self.depth_noise, depth.shape)), cam.near, cam.far
            )
            depth = depth.astype(np.float32)
        pose = np.array([s.x, s.y, s.yaw]) + self.drift
        gx, gy = layout.goal[0] - s.x, layout.goal[1] - s.y
        c, sn = math.cos(s.yaw), math.sin(s.yaw)
        goal_body = np.array([c * gx + sn * gy, -sn * gx + c * gy], np.float32)
        text = "" if layout.instruction is None else layout.instruction.text
        text = "".join(ch for ch in text if ch in CHARSET)[:MAX_INSTRUCTION]
        obs = {
            "rgb": rgb,
            "depth": depth,
            "segmentation": seg,
            "pose": pose,
            "goal": goal_body,
            "instruction": text,
        }
        info = {
            "camera": {**cam.intrinsics(), **cam.extrinsics(), "near": cam.near, "far": cam.far},
            "instance_labels": dict(self.world.labels),
            "visible_objects": self._visible_objects(seg),
            "people": np.concatenate([self.crowd.pos, self.crowd.heading[:, None], self.crowd.vel], 1)[
                visible
            ].tolist()
            if n
            else [],
            "constraint": None if layout.instruction is None else _constraint_dict(layout),
            "terrain_labels": layout.terrain_labels(),
            "step": self.steps,
            "time": round(self.steps * DT, 3),
            "success": self.success,
            "in_contact": s.in_contact,
            "collision": bool(self.monitor.collisions),
            "family": layout.family,
            "episode_seed": layout.seed,
        }
        return obs, info

    def _visible_objects(self, seg: np.ndarray) -> list[dict]:
        ids = self.world.object_ids + self.world.people
        flat = seg.reshape(-1)
        top = max(ids) + 1 if ids else 1
        valid = (flat >= 0) & (flat < top)
        counts = np.bincount(flat[valid], minlength=top)
        keep = [i for i in ids if counts[i] >= self.min_object_pixels]
        if not keep:
            return []
        h, w = seg.shape
        rows, cols = np.divmod(np.arange(flat.size), w)
        umin = np.full(top, w)
        umax = np.full(top, -1)
        vmin = np.full(top, h)
        vmax = np.full(top, -1)
        f, r, cc = flat[valid], rows[valid], cols[valid]
        np.minimum.at(umin, f, cc)
        np.maximum.at(umax, f, cc)
        np.minimum.at(vmin, f, r)
        np.maximum.at(vmax, f, r)
        return [
            {
                "id": int(i),
                "label": self.world.labels[i],
                "name": self.world.names.get(i, ""),
                "box": [int(umin[i]), int(vmin[i]), int(umax[i]) + 1, int(vmax[i]) + 1],
                "pixels": int(counts[i]),
            }
            for i in keep
        ]

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array" or self.layout is None:
            return None
        return draw_top_down(
            self.layout, (self.state.x, self.state.y, self.state.yaw), self._people_xy(), np.array(self.path)
        )

    def close(self) -> None:
        if self.world is not None:
            self.world.close()
            self.world = None


def _constraint_dict(layout: SceneLayout) -> dict:
    ins = layout.instruction
    return {
        "kind": ins.kind,
        "terrain": ins.terrain,
        "objects": list(ins.objects),
        "labels": [layout.body_named(n).label for n in ins.objects],
        "distance": ins.distance,
        "tolerance": ins.tolerance,
    }
