"""The generators' instructions must matter: obeying one costs something a blind robot would not pay."""

import dataclasses

import numpy as np
import pytest

from envs.planning import build_cost_grid, cost_to_go, extract_path
from envs.robot import FOOTPRINT_RADIUS
from envs.scenes import generate


def _cost_at_start(layout, instruction) -> float:
    grid = build_cost_grid(layout, instruction)
    i, j = grid.index(np.array([layout.start[:2]]))
    return float(cost_to_go(grid, layout.goal)[i[0], j[0]])


@pytest.mark.parametrize(
    "family,seed", [("hospital", 11), ("office", 12), ("warehouse", 13), ("outdoor", 14)]
)
def test_keep_away_objects_cost_a_detour_and_sit_on_the_blind_route(family, seed):
    lay = generate(family, seed, "keep_away")
    ins = lay.instruction
    assert ins.kind == "keep_away" and ins.distance > 0
    # Keeping the distance costs at least 1 (metres of open floor) on the planning grid ...
    assert _cost_at_start(lay, ins) - _cost_at_start(lay, None) >= 1.0
    # ... and the instruction-blind shortest path passes well inside the distance.
    grid = build_cost_grid(lay, None)
    blind = extract_path(grid, cost_to_go(grid, lay.goal), lay.start[:2])
    one = dataclasses.replace(lay, bodies=tuple(lay.body_named(n) for n in ins.objects)).footprints()
    assert float(one.sdf(blind).min()) - FOOTPRINT_RADIUS < ins.distance - 0.3
