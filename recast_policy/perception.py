"""Plain-data types shared by the judge, the grounding backends and the runtime.

`Frame` is everything the navigator may know about one camera frame. It is built from an
environment's observation and `info` by `frame_from_env`, which reads only the keys in
`OBS_KEYS` and `INFO_KEYS` (DESIGN.md: simulator truth enters only through the judge and
grounding backends, as plain data; a real robot supplies the same fields, with `sim` empty).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["INFO_KEYS", "OBS_KEYS", "Detection", "Frame", "frame_from_env"]

#: Observation keys the runtime reads.
OBS_KEYS: tuple[str, ...] = ("rgb", "depth", "segmentation", "pose", "goal", "instruction")
#: `info` keys the runtime reads; they reach only the simulator judge/grounding backends
#: (`Frame.sim`) and the camera model. Anything else (people's poses, metrics, the layout) is
#: never read.
INFO_KEYS: tuple[str, ...] = (
    "camera",
    "instance_labels",
    "visible_objects",
    "constraint",
    "terrain_labels",
    "step",
    "episode_seed",
)
#: `episode_seed` only seeds the runtime's own simulated judge clock and noise (evaluation
#: reproducibility); no decision reads it.
#: Keys that must be present in the observation.
_REQUIRED_OBS = ("rgb", "depth", "pose", "goal")


@dataclass(frozen=True)
class Detection:
    """One detected object in a frame (an open-vocabulary detector's output).

    Attributes:
        label: class text, e.g. "person", "bench".
        box: pixel box (u0, v0, u1, v1), u0 < u1, v0 < v1.
        score: detector confidence in [0, 1].
        ground_xy: body-frame ground point (x forward, y left) from the box's bottom centre and
            depth; None when the depth there is unusable.
        index: set-of-marks number shown to the VLM (0-based position in the frame's list).
    """

    label: str
    box: tuple[float, float, float, float]
    score: float = 1.0
    ground_xy: tuple[float, float] | None = None
    index: int = 0


@dataclass(frozen=True)
class Frame:
    """One camera frame with what the navigator knows about it.

    Attributes:
        rgb: (H, W, 3) uint8.
        depth: (H, W) float32 metric depth along the optical axis (m); may contain NaN.
        pose: (3,) odometry pose (x, y, yaw) in the odometry frame.
        goal: (2,) goal in the body frame (m).
        instruction: the user's instruction ("" when none).
        step: env step index of the frame (10 Hz); the Δ-index is step // 5.
        sim: plain simulator data for the simulator backends only: `segmentation` (H, W) plus
            the `INFO_KEYS` present. Empty on a real robot.
    """

    rgb: np.ndarray
    depth: np.ndarray
    pose: np.ndarray
    goal: np.ndarray
    instruction: str = ""
    step: int = 0
    sim: Mapping[str, Any] = field(default_factory=dict)

    @property
    def goal_bearing(self) -> float:
        """Bearing of the goal in the body frame, rad (left positive)."""
        return math.atan2(float(self.goal[1]), float(self.goal[0]))


def frame_from_env(obs: Mapping[str, Any], info: Mapping[str, Any] | None = None) -> Frame:
    """Build a `Frame` from an env observation and `info`, reading only the whitelisted keys.

    Raises:
        ValueError: a required observation key is missing or an array has the wrong shape.
    """
    missing = [k for k in _REQUIRED_OBS if k not in obs]
    if missing:
        raise ValueError(f"observation lacks {missing}; it must carry {list(_REQUIRED_OBS)}")
    rgb = np.asarray(obs["rgb"])
    depth = np.asarray(obs["depth"], dtype=np.float32)
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"rgb must be (H, W, 3), got {rgb.shape}")
    if depth.shape != rgb.shape[:2]:
        raise ValueError(f"depth must be {rgb.shape[:2]} like rgb, got {depth.shape}")
    pose = np.asarray(obs["pose"], dtype=np.float64).reshape(-1)
    goal = np.asarray(obs["goal"], dtype=np.float64).reshape(-1)
    if pose.shape != (3,) or goal.shape != (2,):
        raise ValueError(f"pose must be (3,) and goal (2,), got {pose.shape} and {goal.shape}")
    info = info or {}
    sim: dict[str, Any] = {k: info[k] for k in INFO_KEYS if k in info}
    if "segmentation" in obs:
        sim["segmentation"] = np.asarray(obs["segmentation"])
    step = int(info.get("step", 0))
    return Frame(
        rgb=rgb.astype(np.uint8, copy=False),
        depth=depth,
        pose=pose,
        goal=goal,
        instruction=str(obs.get("instruction", "")),
        step=step,
        sim=sim,
    )
