"""Diagnostic: a reference method that decides only every `--hold` env steps.

    python scripts/diag_decision_rate.py --base=expert_cv --hold=5 --suite=dynanav85 \\
        --workers=2 --out=outputs/eval/expert_cv_hold5 [every other scripts/eval.py flag]

RECAST-MPC decides once per Delta (0.5 s, 5 env steps) and its controller follows that plan in
between; the privileged references (`expert`, `expert_cv`, `dwa`, ...) choose a new command
every 0.1 s step. This runs one of them (`--base`) so that it chooses a command only at every
`--hold`-th step and repeats it in between, under the method name `<base>_hold<N>`
(`summary.json` records it). It measures whether the references' lower collision rate comes
from their decision rate rather than from what they know (the map, every person's state).

Measured on dynanav85 offset 0 (session 37, `docs/results/dynanav85_epyc/expert_cv_hold5.*`):
`expert_cv` held for 5 steps gives SR / CR / compliance 95.3 / 37.6 / 98.4 against its own
94.1 / 37.6 / 98.4 at every step (`expert_cv.*`, rerun at the same commit; 15 episodes change
an outcome, CR 5 better and 5 worse), while RECAST-MPC's CR there is 74.1: the decision rate
is not what separates the two.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import eval as ev

from envs.methods import METHODS


def held(base: str, hold: int) -> type:
    """A method class that runs `METHODS[base]` and keeps each of its commands `hold` steps."""
    if base not in METHODS or base in ev.RECAST_METHODS:
        valid = ", ".join(sorted(m for m in METHODS if m not in ev.RECAST_METHODS))
        raise ValueError(f"--base must be a reference method ({valid}), got {base!r}")
    if hold < 1:
        raise ValueError(f"--hold must be >= 1, got {hold}")

    class Held:
        name = f"{base}_hold{hold}"

        def __init__(self) -> None:
            self.inner = METHODS[base]()
            self.privileged = bool(getattr(self.inner, "privileged", False))
            self._k = 0
            self._cmd: np.ndarray | None = None

        def reset(self, obs: dict, info: dict, env: Any = None) -> None:
            self.inner.reset(obs, info, env)
            self._k, self._cmd = 0, None

        def act(self, obs: dict, info: dict) -> np.ndarray:
            if self._cmd is None or self._k % hold == 0:
                self._cmd = np.asarray(self.inner.act(obs, info), np.float32).copy()
            elif hasattr(self.inner, "_steps"):
                # The expert counts env steps (the age of its long crowd prediction): a held
                # step is one more.
                self.inner._steps += 1
            self._k += 1
            return self._cmd

    return Held


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(add_help=False)
    ap.add_argument("--base", default="expert_cv")
    ap.add_argument("--hold", type=int, default=5)
    known, rest = ap.parse_known_args(argv)
    try:
        cls = held(known.base, known.hold)
    except ValueError as e:
        raise SystemExit(str(e)) from e
    METHODS[cls.name] = cls
    return ev.main(ev.cli([f"--method={cls.name}", *rest], description=__doc__))


if __name__ == "__main__":
    main()
