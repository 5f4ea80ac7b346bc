"""An open office floor for scenario tests (the scenario API), shared by the env and runtime tests."""

from __future__ import annotations

import dataclasses

from envs.layout import SceneLayout


def open_floor(**kw) -> SceneLayout:
    """A 16 x 10 m carpet floor with nothing on it, start at the origin facing +x, goal at
    (8, 0); keyword arguments replace fields of the layout."""
    base = SceneLayout(
        "office",
        (-2.0, 14.0, -5.0, 5.0),
        "carpet",
        (0.5, 0.3, 0.3, 1),
        (),
        (),
        (),
        (0.0, 0.0, 0.0),
        (8.0, 0.0),
    )
    return dataclasses.replace(base, **kw)
