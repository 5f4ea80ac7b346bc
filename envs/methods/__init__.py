"""Navigation methods behind one interface, looked up by name.

A method has `name`, `privileged` (True: it reads simulator truth and is handed the
unwrapped environment), `reset(obs, info, env=None)` and `act(obs, info) -> (v, omega)`.
The benchmark's own baselines live here; `scripts/eval.py` adds RECAST's methods, since the
environments know nothing of the policy.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

from envs.methods.dwa import DWAMethod, DWAParams
from envs.methods.expert import ExpertMethod, ExpertParams
from envs.methods.goal import GoalMethod

__all__ = ["DWA_FOX", "METHODS", "Method", "make_method"]

DWA_FOX = DWAParams(velocity="odometry", window=0.1)
"""`dwa_fox`'s parameters. `scripts/tune_dwa.py --velocity odometry --window 0.1` (offset 1000,
8 episodes, the grid that chose `dwa`'s weights) chose `DWAParams`' default weights: SR 12.5 %, CR
62.5 %, tied with two others and first in the grid's order (`dwa`'s own run: SR 25 %, CR 75 %)."""


class Method(Protocol):
    name: str
    privileged: bool

    def reset(self, obs: dict, info: dict, env: Any = None) -> None: ...

    def act(self, obs: dict, info: dict) -> np.ndarray: ...


def _dwa_fox(params: DWAParams | None = None, **overrides: float) -> DWAMethod:
    m = DWAMethod(params or DWA_FOX, **overrides)
    m.name = "dwa_fox"
    return m


METHODS: dict[str, Callable[..., Method]] = {
    "goal": GoalMethod,
    "dwa": DWAMethod,
    # `dwa` with the dynamic window as Fox et al. define it: centred on the measured velocity,
    # one control period wide, with weights tuned for it (`DWAParams`, `scripts/tune_dwa.py`).
    "dwa_fox": _dwa_fox,
    "expert": ExpertMethod,
    "expert_no_instruction": lambda: ExpertMethod(use_instruction=False),
    # The expert without foresight: people predicted at constant velocity from their true
    # present state (no crowd model, no look-ahead along their routes). An upper reference for
    # any method that predicts people from what it observes now.
    "expert_cv": lambda: ExpertMethod(ExpertParams(simulate_people=False, w_future=0.0)),
}


def _options(factory: Callable[..., Method]) -> str:
    """The keyword options a method factory takes, for error messages."""
    try:
        params = inspect.signature(factory).parameters.values()
    except (TypeError, ValueError):
        return "unknown"
    names = [
        f"**{p.name}" if p.kind is p.VAR_KEYWORD else p.name
        for p in params
        if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY, p.VAR_KEYWORD)
    ]
    return ", ".join(names) or "none"


def make_method(name: str, **kwargs: Any) -> Method:
    """A fresh method registered in `METHODS` under `name`, built with `kwargs`.

    Keyword options of the built-in methods: "goal" takes `v_max`, `w_max`, `k_turn`;
    "dwa" and "dwa_fox" take `params` (a `DWAParams`) and any `DWAParams` field as an override; "expert"
    takes `params` (an `ExpertParams`) and `use_instruction`; "expert_no_instruction" and
    "expert_cv" take none. Methods that scripts register (e.g. `scripts/eval.py`) take what
    their factory takes.

    Raises:
        ValueError: unknown name, or keyword options the method's factory does not take.
    """
    if name not in METHODS:
        raise ValueError(f"unknown method {name!r}; valid: {', '.join(sorted(METHODS))}")
    factory = METHODS[name]
    if kwargs:
        try:
            sig = inspect.signature(factory)
        except (TypeError, ValueError):  # no signature to check against: the factory decides
            sig = None
        if sig is not None:
            try:
                sig.bind(**kwargs)
            except TypeError as err:
                by_method = "; ".join(f"{n}: {_options(f)}" for n, f in sorted(METHODS.items()))
                raise ValueError(
                    f"method {name!r} does not take the keyword options {sorted(kwargs)} ({err}); "
                    f"keyword options by method: {by_method}"
                ) from None
    return factory(**kwargs)
