"""Navigation methods behind one interface, looked up by name.

A method has `name`, `privileged` (True: it reads simulator truth and is handed the
unwrapped environment), `reset(obs, info, env=None)` and `act(obs, info) -> (v, omega)`.
The benchmark's own baselines live here; `scripts/eval.py` adds RECAST's methods, since the
environments know nothing of the policy.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

from envs.methods.dwa import DWAMethod
from envs.methods.expert import ExpertMethod, ExpertParams
from envs.methods.goal import GoalMethod

__all__ = ["METHODS", "Method", "make_method"]


class Method(Protocol):
    name: str
    privileged: bool

    def reset(self, obs: dict, info: dict, env: Any = None) -> None: ...

    def act(self, obs: dict, info: dict) -> np.ndarray: ...


METHODS: dict[str, Callable[..., Method]] = {
    "goal": GoalMethod,
    "dwa": DWAMethod,
    "expert": ExpertMethod,
    "expert_no_instruction": lambda: ExpertMethod(use_instruction=False),
    # The expert without foresight: people predicted at constant velocity from their true
    # present state (no crowd model, no look-ahead along their routes). An upper reference for
    # any method that predicts people from what it observes now.
    "expert_cv": lambda: ExpertMethod(ExpertParams(simulate_people=False, w_future=0.0)),
}


def make_method(name: str, **kwargs: Any) -> Method:
    if name not in METHODS:
        raise ValueError(f"unknown method {name!r}; valid: {', '.join(sorted(METHODS))}")
    return METHODS[name](**kwargs)
