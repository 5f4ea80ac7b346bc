"""`goal`: pure pursuit straight at the goal, no perception at all (a lower bound)."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["GoalMethod"]


class GoalMethod:
    name = "goal"
    privileged = False

    def __init__(self, v_max: float = 1.0, w_max: float = 1.0, k_turn: float = 1.5):
        self.v_max, self.w_max, self.k_turn = v_max, w_max, k_turn

    def reset(self, obs: dict, info: dict, env=None) -> None:
        pass

    def act(self, obs: dict, info: dict) -> np.ndarray:
        gx, gy = (float(v) for v in obs["goal"])
        bearing = math.atan2(gy, gx)
        w = float(np.clip(self.k_turn * bearing, -self.w_max, self.w_max))
        v = self.v_max * max(0.0, math.cos(bearing)) ** 2 * min(1.0, math.hypot(gx, gy) / 1.0)
        return np.array([v, w], np.float32)
