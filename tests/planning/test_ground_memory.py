import dataclasses
import math

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from planning_helpers import ACM, BEV, CELLS, CFG

from recast_policy.planning import (
    GridSource,
    GroundMemory,
    build_cost_grid,
    with_ground_memory,
    with_margin,
)

NX, NY = BEV.nx, BEV.ny
cx, cy = CELLS[..., 0], CELLS[..., 1]


def _patch(x0: float, x1: float, y0: float, y1: float) -> torch.Tensor:
    return (x0 <= cx) & (cx < x1) & (y0 <= cy) & (cy < y1)


def _world(pose: tuple[float, float, float], mask: torch.Tensor) -> np.ndarray:
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    p = CELLS[mask].numpy().astype(np.float64)
    return np.stack([x + c * p[:, 0] - s * p[:, 1], y + s * p[:, 0] + c * p[:, 1]], 1)


def test_forbidden_ground_stays_where_it_lies_in_the_world_after_the_robot_moves():
    mem = GroundMemory(BEV, max_age=5.0)
    rug = _patch(0.8, 1.2, -0.2, 0.2)
    everything = torch.ones(NX, NY, dtype=torch.bool)
    mem.update(np.array([2.0, 1.0, 0.0]), rug, everything, now=0.0)
    # 0.6 m on and turned left by 90 degrees: checked through the cells' world points
    later = (2.6, 1.0, math.pi / 2)
    mask = mem.body_mask(np.array(later), now=1.0)
    got = _world(later, mask)
    assert abs(len(got) - int(rug.sum())) <= 0.1 * int(rug.sum())  # 90 degrees: the grids align
    lo, hi = got.min(0), got.max(0)
    tol = BEV.resolution
    assert lo[0] >= 2.8 - tol and hi[0] <= 3.2 + tol and lo[1] >= 0.8 - tol and hi[1] <= 1.2 + tol


def test_judged_traversable_ground_clears_and_old_verdicts_expire():
    mem = GroundMemory(BEV, max_age=2.0)
    pose = np.array([0.0, 0.0, 0.0])
    rug = _patch(1.0, 1.5, -0.3, 0.3)
    mem.update(pose, rug, rug, now=0.0)
    assert torch.equal(mem.body_mask(pose, now=2.0), rug)  # within max_age
    assert not bool(mem.body_mask(pose, now=2.1).any())  # expired
    mem.update(pose, rug, rug, now=3.0)
    half = rug & (cy < 0)
    mem.update(pose, torch.zeros(NX, NY, dtype=torch.bool), half, now=3.5)  # judged free now
    assert torch.equal(mem.body_mask(pose, now=4.0), rug & ~half)
    mem.reset()
    assert not bool(mem.body_mask(pose, now=4.0).any())


def test_unjudged_cells_are_neither_recorded_nor_cleared():
    mem = GroundMemory(BEV)
    pose = np.array([0.0, 0.0, 0.0])
    rug = _patch(1.0, 1.5, -0.3, 0.3)
    mem.update(pose, rug, rug, now=0.0)
    mem.update(pose, torch.zeros(NX, NY, dtype=torch.bool), torch.zeros(NX, NY, dtype=torch.bool), now=1.0)
    assert torch.equal(mem.body_mask(pose, now=1.0), rug)


@settings(max_examples=40, deadline=None)
@given(
    st.floats(-5.0, 5.0),
    st.floats(-5.0, 5.0),
    st.floats(-math.pi, math.pi),
    st.floats(-1.5, 1.5),
    st.floats(-1.5, 1.5),
    st.floats(-math.pi, math.pi),
)
def test_remembered_cells_map_back_onto_the_recorded_world_ground(x, y, yaw, dx, dy, dyaw):
    mem = GroundMemory(BEV, max_age=10.0)
    rec = (x, y, yaw)
    patch = _patch(0.6, 1.6, -0.5, 0.5)
    mem.update(np.array(rec), patch, patch, now=0.0)
    same = mem.body_mask(np.array(rec), now=0.0)
    # the same pose: every recorded cell, plus at most the edge cells that share a world cell
    # with one (the body and world grids are rotated against each other at one resolution)
    assert bool(same[patch].all())
    extra = CELLS[same & ~patch].numpy()
    if len(extra):
        d = np.linalg.norm(extra[:, None] - CELLS[patch].numpy()[None], axis=-1).min(1)
        assert float(d.max()) <= math.sqrt(2.0) * BEV.resolution + 1e-6
    q = (x + dx, y + dy, yaw + dyaw)
    got = _world(q, mem.body_mask(np.array(q), now=0.0))
    want = _world(rec, patch)
    if len(got):
        # every returned cell lies on the recorded ground, within one cell diagonal
        d = np.linalg.norm(got[:, None] - want[None], axis=-1).min(1)
        assert float(d.max()) <= math.sqrt(2.0) * BEV.resolution + 1e-6


def test_ground_memory_blocks_only_where_the_current_frame_does_not_see():
    cov = cx < 1.0  # the current frame sees the first metre
    grid = build_cost_grid(torch.ones(1, NX, NY), cov, ACM, CFG)
    remembered = _patch(0.7, 1.5, -0.3, 0.3)
    feet = _patch(0.9, 1.1, -0.1, 0.1)
    out = with_ground_memory(grid, remembered, keep_clear=feet)
    expect = remembered & ~cov & ~feet
    assert torch.equal(out.blocked[0], expect)
    assert bool((out.score[0][expect] == 0).all())
    assert bool((out.source[0][expect] == int(GridSource.MEMORY)).all())
    assert torch.equal(out.score[0][cov], grid.score[0][cov])  # what is seen now wins
    assert with_ground_memory(grid, torch.zeros(NX, NY, dtype=torch.bool)) is grid


@settings(max_examples=30, deadline=None)
@given(
    x0=st.floats(0.6, 2.0),
    y0=st.floats(-1.0, 0.6),
    size=st.floats(0.1, 0.6),
    radius=st.floats(0.0, 0.3),
)
def test_the_margin_rings_the_source_cells_and_nothing_else(x0, y0, size, radius):
    # A blocked patch (the forbidden ground) and a blocked wall elsewhere: the margin is the
    # cells within `radius` of the patch's cells that are not blocked; the wall earns none.
    # Distances between cell centres are counted from the cells' integer indices (the disc's
    # integer offsets), not from the float32 centres, whose spacing is off by about 1e-6 m.
    patch = _patch(x0, x0 + size, y0, y0 + size)
    wall = _patch(3.0, 3.2, -1.5, 1.5)
    score = torch.where(patch | wall, torch.zeros(NX, NY), torch.ones(NX, NY))[None]
    grid = build_cost_grid(score, torch.ones(NX, NY, dtype=torch.bool), ACM, CFG)
    assert torch.equal(grid.blocked[0], patch | wall) and grid.margin is None
    out = with_margin(grid, patch, radius)
    ring = out.margin[0]
    ij = torch.stack(torch.meshgrid(torch.arange(NX), torch.arange(NY), indexing="ij"), -1)
    ij = ij.reshape(-1, 2).to(torch.float64)
    d = torch.cdist(ij, ij[patch.reshape(-1)]).min(1).values.reshape(NX, NY)  # cell widths
    want = (d <= radius / BEV.resolution + 1e-9) & ~(patch | wall)
    assert torch.equal(ring, want)
    assert torch.equal(out.blocked, grid.blocked) and torch.equal(out.score, grid.score)


def test_the_margin_keeps_what_the_grid_had_and_refuses_bad_input():
    patch = _patch(1.0, 1.2, -0.1, 0.1)
    score = torch.where(patch, torch.zeros(NX, NY), torch.ones(NX, NY))[None]
    cfg = dataclasses.replace(CFG, semantic_margin=0.1)
    grid = build_cost_grid(score, torch.ones(NX, NY, dtype=torch.bool), ACM, cfg)
    other = _patch(2.0, 2.1, 0.5, 0.6)
    out = with_margin(grid, other, 0.1)
    assert bool((out.margin & grid.margin).sum() == grid.margin.sum())  # the old margin stays
    assert bool(out.margin[0][_patch(2.0, 2.1, 0.65, 0.7)].all())  # and the new ring is added
    assert with_margin(grid, torch.zeros_like(other), 0.1) is grid  # nothing to ring
    with pytest.raises(ValueError, match="source"):
        with_margin(grid, other[:-1], 0.1)
    for bad in (-0.1, math.nan, math.inf):
        with pytest.raises(ValueError, match="radius"):
            with_margin(grid, other, bad)


def test_remembered_ground_round_the_robot_does_not_expire_while_it_stands_there():
    # A patch beside the robot (0.3-0.9 m to its left) and one farther ahead (2-2.4 m): after
    # max_age the far one is forgotten, the near one is held within `hold_radius`, and a frame
    # that judges the near ground free clears it at once.
    near = _patch(-0.3, 0.3, 0.3, 0.9)
    far = _patch(2.0, 2.4, -0.2, 0.2)
    everything = torch.ones(NX, NY, dtype=torch.bool)
    nothing = torch.zeros_like(near)
    pose = np.array([1.0, 1.0, 0.3])
    for hold, kept in ((1.0, True), (0.0, False)):
        mem = GroundMemory(BEV, max_age=5.0, hold_radius=hold)
        mem.update(pose, near | far, everything, now=0.0)
        for t in range(1, 21):  # the robot stands there, its frames judging nothing
            late = mem.update(pose, nothing, nothing, now=float(t))
        held = near & (torch.hypot(cx, cy) < hold)
        assert not bool(late[far].any())
        assert torch.equal(late, held) and bool(held.any()) == kept
        # judged free now: the hold keeps no verdict the camera has replaced
        assert not bool(mem.update(pose, nothing, near, now=21.0).any())
    # Away from it for longer than max_age, the held ground expires as usual and coming back
    # does not revive it.
    mem = GroundMemory(BEV, max_age=5.0, hold_radius=1.0)
    mem.update(pose, near, everything, now=0.0)
    mem.update(np.array([9.0, 1.0, 0.3]), nothing, nothing, now=1.0)
    assert not bool(mem.update(pose, nothing, nothing, now=7.0).any())


def test_ground_memory_bad_inputs_name_the_problem():
    with pytest.raises(ValueError, match="max_age"):
        GroundMemory(BEV, max_age=0.0)
    with pytest.raises(ValueError, match="extent"):
        GroundMemory(BEV, extent=-1.0)
    for bad in (-0.5, math.nan, math.inf):
        with pytest.raises(ValueError, match="hold_radius"):
            GroundMemory(BEV, hold_radius=bad)
    mem = GroundMemory(BEV)
    ok = torch.zeros(NX, NY, dtype=torch.bool)
    with pytest.raises(ValueError, match="forbidden must be"):
        mem.update(np.zeros(3), ok[:-1], ok, now=0.0)
    with pytest.raises(ValueError, match="judged must be"):
        mem.update(np.zeros(3), ok, ok[:, :-1], now=0.0)
    grid = build_cost_grid(torch.ones(1, NX, NY), torch.ones(NX, NY, dtype=torch.bool), ACM, CFG)
    with pytest.raises(ValueError, match="forbidden"):
        with_ground_memory(grid, ok[:-1])
