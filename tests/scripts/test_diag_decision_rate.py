import numpy as np
import pytest
from script_module import load_script


def _module():
    return load_script("diag_decision_rate")


class _Counting:
    """A reference method that returns its call count as the speed."""

    name = "counting"
    privileged = False

    def __init__(self) -> None:
        self.calls = 0
        self._steps = 0

    def reset(self, obs, info, env=None) -> None:
        self.calls = 0

    def act(self, obs, info) -> np.ndarray:
        self.calls += 1
        self._steps += 1
        return np.array([float(self.calls), 0.0], np.float32)


def test_the_held_method_decides_every_hold_steps_and_repeats_in_between(monkeypatch):
    mod = _module()
    monkeypatch.setitem(mod.METHODS, "counting", _Counting)
    cls = mod.held("counting", 3)
    assert cls.name == "counting_hold3"
    m = cls()
    m.reset({}, {})
    speeds = [float(m.act({}, {})[0]) for _ in range(7)]
    assert speeds == [1, 1, 1, 2, 2, 2, 3]
    assert m.inner.calls == 3 and m.inner._steps == 7  # held steps still count as env steps
    m.reset({}, {})
    assert float(m.act({}, {})[0]) == 1.0  # a reset decides at once


def test_bad_arguments_are_refused():
    mod = _module()
    with pytest.raises(ValueError, match="reference method"):
        mod.held("mpc", 5)
    with pytest.raises(ValueError, match="reference method"):
        mod.held("nope", 5)
    with pytest.raises(ValueError, match="--hold must be >= 1"):
        mod.held("expert_cv", 0)
    with pytest.raises(SystemExit):
        mod.main(["--base=nope", "--out=/tmp/never"])
