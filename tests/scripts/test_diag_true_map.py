import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from floors import open_floor

from envs.layout import Body
from envs.nav_env import RecastNavEnv
from recast_policy.planning.route import BLOCKED, FREE, UNKNOWN

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "scripts"))
import diag_true_map as mod

WALL = Body("wall", 6.0, 0.0, size=(0.2, 4.0, 2.0))


def test_true_blocked_marks_the_cells_a_perfect_depth_frame_would_block():
    layout = open_floor(bodies=(Body("box", 5.0, 1.0, size=(1.0, 0.6, 1.0)),))
    origin = np.array([0.0, 0.0])
    blocked = mod.true_blocked(layout, origin, 50, 0.2, 0.3, 0.5)
    centre = (np.arange(50) + 0.5) * 0.2  # origin 0
    # The box spans x 4.5-5.5, y 0.7-1.3; inflated by 0.3: x 4.2-5.8, y 0.4-1.6.
    rows = np.flatnonzero(blocked.any(1))
    cols = np.flatnonzero(blocked.any(0))
    assert centre[rows].min() == pytest.approx(4.3) and centre[rows].max() == pytest.approx(5.7)
    assert centre[cols].min() == pytest.approx(0.5) and centre[cols].max() == pytest.approx(1.5)
    assert blocked[int(5.0 / 0.2), int(1.0 / 0.2)] and not blocked[int(3.0 / 0.2), int(1.0 / 0.2)]


def test_inside_bounds_keeps_the_cells_whose_centre_lies_in_the_scene():
    layout = open_floor()  # x -2..14, y -5..5
    inside = mod.inside_bounds(layout, np.array([-4.0, -6.0]), 100, 0.2)
    centre_x = -4.0 + (np.arange(100) + 0.5) * 0.2
    centre_y = -6.0 + (np.arange(100) + 0.5) * 0.2
    want = ((centre_x > -2) & (centre_x < 14))[:, None] & ((centre_y > -5) & (centre_y < 5))[None]
    np.testing.assert_array_equal(inside, want)


def _walled():
    """An open floor with a wall across x = 6 (y from -2 to 2), reset."""
    env = RecastNavEnv("office")
    obs, info = env.reset(options={"layout": open_floor(bodies=(WALL,))})
    return env, obs, info


def _frame(method):
    """One recorded frame: a phantom depth obstacle at (2, 0) and a map block at (3, 1), seen
    from the origin; the wall at x = 6 is out of sight."""
    memory = method.nav.memory
    bev = method.nav.cfg.acmap.bev
    shape = (bev.nx, bev.ny)
    cells = torch.from_numpy(memory._cells.reshape(*shape, 2).copy())
    phantom = (cells[..., 0] - 2.0).abs().lt(0.3) & (cells[..., 1] - 0.0).abs().lt(0.3)
    rug = (cells[..., 0] - 3.0).abs().lt(0.3) & (cells[..., 1] - 1.0).abs().lt(0.3)
    observed = (cells[..., 0] > 0.5) & (cells[..., 0] < 4.0) & (cells[..., 1].abs() < 1.5)
    memory.update(np.zeros(3), observed, phantom | rug, torch.zeros(shape), semantic=rug)
    ij = memory.index(np.array([[2.0, 0.0], [3.0, 1.0], [6.0, 0.0], [10.0, 3.0], [20.0, 0.0]]))
    return memory, memory.state[ij[:, 0], ij[:, 1]], ij


def test_the_memory_forgets_phantoms_keeps_the_map_s_blocks_and_knows_unseen_walls():
    env, obs, info = _walled()
    method = mod.TrueMapMPC()
    with pytest.raises(RuntimeError, match="privileged"):
        method.reset(obs, info, None)
    for _ in range(2):  # every episode's memory is corrected, not only the first's
        method.reset(obs, info, env)
        memory, state, ij = _frame(method)
        assert state[0] == FREE  # a depth obstacle where nothing stands: forgotten
        assert memory.cost[ij[0, 0], ij[0, 1]] == pytest.approx(memory.cfg.unknown_cost)
        assert state[1] == BLOCKED and memory.semantic[ij[1, 0], ij[1, 1]]  # the map's own block stays
        assert state[2] == BLOCKED  # the wall, never seen
        assert state[3] == UNKNOWN and state[4] == UNKNOWN  # never seen stays unseen
        route = memory.route(np.zeros(3), np.array([10.0, 0.0]))
        assert route is not None and np.abs(route.path[:, 1]).max() > 2.0  # round the unseen wall


def test_no_phantoms_only_forgets_depth_obstacles_where_nothing_stands():
    env, obs, info = _walled()
    method = mod.NoPhantomsMPC()
    method.reset(obs, info, env)
    memory, state, _ = _frame(method)
    assert state[0] == FREE and state[1] == BLOCKED
    assert state[2] == UNKNOWN  # the unseen wall is not handed over
    route = memory.route(np.zeros(3), np.array([10.0, 0.0]))
    assert route is not None and np.abs(route.path[:, 1]).max() < 1.0  # straight through, unaware


def test_true_map_people_gets_both_the_true_map_and_the_true_people():
    env, obs, info = _walled()
    method = mod.TrueMapPeopleMPC()
    with pytest.raises(RuntimeError, match="privileged"):
        method.reset(obs, info, None)
    method.reset(obs, info, env)
    assert "state_body" in vars(method.nav.tracker)  # diag_true_people's truth replaces the tracker's
    assert method.nav.tracker.state_body(np.zeros(3)).shape == (0, 4)  # nobody walks here
    _, state, _ = _frame(method)
    assert state[0] == FREE and state[2] == BLOCKED
