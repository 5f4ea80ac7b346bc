"""The compiled rollout cost (`recast_policy.planning.kernel`) against its torch reference
(`MPPIPlanner._evaluate_reference`): same rollouts, same feasibility, same cost terms up to
float rounding, on random worlds, commands, route fields, margins and people."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from planning_helpers import CFG, current_grid, disc_score

from recast_policy.planning import MPPIPlanner, escapable_near
from recast_policy.planning.mpc import _check_field, _lookup_table, _penetration, as_goal
from recast_policy.planning.rollout import clip_controls


def _compare(cfg, grid, goal, v0, w0, u, field=None, people=None, yield_zone=None):
    pl = MPPIPlanner(cfg)
    tab = _lookup_table(grid, cfg.unknown_cost, cfg.clearance if cfg.w_clearance > 0 else 0.0)
    g = as_goal(goal)
    f = _check_field(field, grid.bev)
    pred = pl._predict_people(people)
    yielding = None if yield_zone is None or people is None else (people[:, 2:4], yield_zone)
    fast = pl._evaluate(u, tab, grid, g, v0, w0, f, pred, None, yielding)
    ref = pl._evaluate_reference(u, tab, grid, g, v0, w0, f, pred, None, yielding)
    torch.testing.assert_close(fast[2].xy, ref[2].xy, atol=2e-5, rtol=0)
    torch.testing.assert_close(fast[2].theta, ref[2].theta, atol=2e-5, rtol=0)
    assert torch.equal(fast[2].v, ref[2].v) and torch.equal(fast[2].w, ref[2].w)
    # feasibility may differ only where a disc centre lies within rounding of a cell border
    assert int((fast[1] != ref[1]).sum()) <= max(1, u.shape[0] // 50)
    same = fast[1] == ref[1]
    torch.testing.assert_close(fast[0][same], ref[0][same], atol=1e-4, rtol=1e-4)
    assert set(fast[3]) == set(ref[3])
    for name in ref[3]:
        torch.testing.assert_close(fast[3][name][same], ref[3][name][same], atol=1e-4, rtol=1e-4)
    return fast, ref


discs = st.lists(
    st.tuples(st.floats(0.5, 5.0), st.floats(-2.5, 2.5), st.floats(0.1, 0.6)), min_size=0, max_size=4
)


@settings(max_examples=25, deadline=None)
@given(
    world=discs,
    goal=st.tuples(st.floats(-3.0, 9.0), st.floats(-6.0, 6.0)),
    v0=st.floats(0.0, 1.0),
    w0=st.floats(-1.0, 1.0),
    seed=st.integers(0, 2**16),
    n_people=st.integers(0, 3),
    use_field=st.booleans(),
    clearance=st.booleans(),
)
def test_kernel_matches_the_torch_reference(world, goal, v0, w0, seed, n_people, use_field, clearance):
    cfg = dataclasses.replace(CFG, w_clearance=0.5 if clearance else 0.0)
    grid = current_grid(lambda xy: disc_score(xy, world), cfg=cfg)
    gen = torch.Generator().manual_seed(seed)
    u = clip_controls(
        torch.randn(64, cfg.horizon, 2, generator=gen) * torch.tensor([0.5, 0.7]) + torch.tensor([0.5, 0.0]),
        cfg,
    )
    field = None
    if use_field:  # a smooth cost-to-go with a ridge, like a route around an obstacle
        bev = grid.bev
        x = torch.arange(bev.nx, dtype=torch.float32)[:, None] * bev.resolution + bev.x_min
        y = torch.arange(bev.ny, dtype=torch.float32)[None, :] * bev.resolution + bev.y_min
        field = torch.hypot(x - goal[0], y - goal[1]) + 0.5 * torch.exp(-((y - 0.3) ** 2))
    people = None
    if n_people:
        people = torch.rand(n_people, 4, generator=gen) * torch.tensor([4.0, 4.0, 2.0, 2.0]) - torch.tensor(
            [-0.5, 2.0, 1.0, 1.0]
        )
    _compare(
        cfg,
        grid,
        goal,
        float(v0),
        float(w0),
        u,
        field,
        people,
        (2.0, 60.0, 0.3) if people is not None else None,
    )


@pytest.mark.parametrize("cells", [(slice(40, 60), slice(50, 70)), (slice(38, 46), slice(96, 104))])
def test_kernel_matches_the_reference_with_a_margin_and_off_grid_goals(cells):
    cfg = dataclasses.replace(CFG, semantic_margin=0.2)
    world = [(2.0, 0.0, 0.3), (3.5, 1.2, 0.4)]
    grid = current_grid(lambda xy: disc_score(xy, world), cfg=cfg)
    # a margin channel: mark a ring of cells by hand (the runtime builds it from blocked cells);
    # the first lies off the robot's start, the second holds it (the free zone applies)
    margin = torch.zeros_like(grid.blocked)
    margin[0, cells[0], cells[1]] = True
    grid = dataclasses.replace(grid, margin=margin)
    gen = torch.Generator().manual_seed(3)
    u = clip_controls(
        torch.rand(128, cfg.horizon, 2, generator=gen) * torch.tensor([1.0, 2.0]) - torch.tensor([0.0, 1.0]),
        cfg,
    )
    _, ref = _compare(cfg, grid, (30.0, -20.0), 0.4, 0.2, u)
    assert 0 < int(ref[1].sum()) < 128  # the margin and the discs make some samples infeasible


def test_solve_uses_the_kernel_and_agrees_with_the_reference_path():
    """The planner's answer with the kernel equals the answer it gives when every evaluation
    goes through the reference (up to rounding of the chosen sequence)."""
    world = [(2.5, 0.2, 0.4)]
    grid = current_grid(lambda xy: disc_score(xy, world))
    fast = MPPIPlanner(CFG).solve(grid, (7.0, 0.0), 0.5, 0.0)

    class Reference(MPPIPlanner):
        def _evaluate(self, *a, **k):
            return self._evaluate_reference(*a, **k)

    ref = Reference(CFG).solve(grid, (7.0, 0.0), 0.5, 0.0)
    assert fast.feasible and ref.feasible
    np.testing.assert_allclose(fast.waypoints.numpy(), ref.waypoints.numpy(), atol=0.05)
    assert abs(fast.cost - ref.cost) < 0.02


def _with_blocked(grid, mask_fn, escapable=True):
    """`grid` with the cells whose body-frame centres satisfy mask_fn(x, y) also blocked, as a
    depth obstacle blocks them (`escapable`) or as the map's score does."""
    bev = grid.bev
    x = torch.arange(bev.nx, dtype=torch.float32)[:, None] * bev.resolution + bev.x_min + bev.resolution / 2
    y = torch.arange(bev.ny, dtype=torch.float32)[None, :] * bev.resolution + bev.y_min + bev.resolution / 2
    mask = mask_fn(x, y)[None] & ~grid.blocked
    esc = grid.escapable | mask if escapable else grid.escapable & ~mask
    return dataclasses.replace(grid, blocked=grid.blocked | mask, escapable=esc)


@settings(max_examples=25, deadline=None)
@given(
    blob=st.tuples(st.floats(-0.4, 0.8), st.floats(-0.4, 0.4), st.floats(0.1, 0.5)),
    slack=st.sampled_from([0.0, 0.05, 0.1]),
    v0=st.floats(0.0, 1.0),
    w0=st.floats(-1.0, 1.0),
    seed=st.integers(0, 2**16),
)
def test_kernel_matches_the_reference_with_the_escape_rule(blob, slack, v0, w0, seed):
    """A blocked blob on or near the robot's footprint: the escape rule's feasibility agrees."""
    cfg = dataclasses.replace(CFG, escape_slack=slack)
    bx, by, br = blob
    grid = _with_blocked(
        current_grid(lambda xy: disc_score(xy, [(3.0, 0.5, 0.3)]), cfg=cfg),
        lambda x, y: torch.hypot(x - bx, y - by) < br,
    )
    gen = torch.Generator().manual_seed(seed)
    u = clip_controls(
        torch.randn(64, cfg.horizon, 2, generator=gen) * torch.tensor([0.5, 0.7]) + torch.tensor([0.3, 0.0]),
        cfg,
    )
    pl = MPPIPlanner(cfg)
    tab = _lookup_table(grid, cfg.unknown_cost)
    depth = _penetration(tab, grid, pl._offsets, slack)
    g = as_goal((6.0, 0.0))
    fast = pl._evaluate(u, tab, grid, g, v0, w0, depth=depth)
    ref = pl._evaluate_reference(u, tab, grid, g, v0, w0, depth=depth)
    assert int((fast[1] != ref[1]).sum()) <= 1


def test_the_escape_rule_lets_the_robot_leave_blocked_ground_but_not_go_deeper_or_back():
    """The front disc (x = 0.2) starts inside a small blocked blob round (0.3, 0). Off, every
    rollout is infeasible (standing still too). On: standing still and turning away are
    feasible; turning away and back (the disc re-enters the blob) is not, nor is driving on
    (deeper into it, and the centre disc enters it)."""
    h = CFG.horizon
    u = torch.zeros(4, h, 2)
    u[1, :2, 1] = 1.0  # turn left and stay turned
    u[2, :2, 1], u[2, 2:6, 1] = 1.0, -1.0  # turn left, then back right through the blob
    u[3, :, 0] = 0.5  # straight on
    u = clip_controls(u, CFG)
    for slack, expect in ((None, [False] * 4), (0.05, [True, True, False, False])):
        cfg = dataclasses.replace(CFG, escape_slack=slack)
        grid = _with_blocked(
            current_grid(lambda xy: disc_score(xy, []), cfg=cfg), lambda x, y: torch.hypot(x - 0.3, y) < 0.15
        )
        pl = MPPIPlanner(cfg)
        tab = _lookup_table(grid, cfg.unknown_cost)
        depth = _penetration(tab, grid, pl._offsets, slack)
        assert (depth is None) == (slack is None)
        for ev in (pl._evaluate, pl._evaluate_reference):
            assert ev(u, tab, grid, as_goal((6.0, 0.0)), 0.0, 0.0, depth=depth)[1].tolist() == expect
        assert pl.solve(grid, (6.0, 0.0)).feasible == (slack is not None)
    # the same blob blocked by the map's score (forbidden ground, an object's hole): no escape
    cfg = dataclasses.replace(CFG, escape_slack=0.05)
    grid = _with_blocked(
        current_grid(lambda xy: disc_score(xy, []), cfg=cfg),
        lambda x, y: torch.hypot(x - 0.3, y) < 0.15,
        escapable=False,
    )
    pl = MPPIPlanner(cfg)
    tab = _lookup_table(grid, cfg.unknown_cost)
    assert _penetration(tab, grid, pl._offsets, 0.05) is None
    assert not pl.solve(grid, (6.0, 0.0)).feasible
    # no disc on blocked ground: the rule is not even computed
    grid = current_grid(lambda xy: disc_score(xy, [(2.0, 0.0, 0.3)]))
    pl = MPPIPlanner(dataclasses.replace(CFG, escape_slack=0.05))
    assert _penetration(_lookup_table(grid, CFG.unknown_cost), grid, pl._offsets, 0.05) is None


def test_a_blob_near_a_person_may_be_left_and_one_far_from_every_person_may_not():
    """`escapable_near` (`NavigatorConfig.escape_people`): the robot's front disc starts in a
    depth blob round (0.3, 0). With a person at (0.45, 0) the blob is theirs and the robot may
    turn out of it; with the only person 3 m away it is a wall's, and nothing is feasible."""
    cfg = dataclasses.replace(CFG, escape_slack=0.05)
    grid = _with_blocked(
        current_grid(lambda xy: disc_score(xy, []), cfg=cfg), lambda x, y: torch.hypot(x - 0.3, y) < 0.15
    )
    near = escapable_near(grid, torch.tensor([[0.45, 0.0]]), 1.0)
    far = escapable_near(grid, torch.tensor([[0.45, 3.0]]), 1.0)
    assert MPPIPlanner(cfg).solve(near, (6.0, 0.0)).feasible
    assert not MPPIPlanner(cfg).solve(far, (6.0, 0.0)).feasible


def test_the_known_ground_rule_holds_over_the_known_horizon_only():
    """`MPCConfig.known_horizon`: with the ground known only up to 1.8 m ahead, a full-speed
    straight rollout (there at 1.8 s) is infeasible when the whole rollout, or its first 2.5 s,
    must stay on known ground, and feasible when only its first 1.5 s must; the kernel agrees
    with the reference in each case."""
    from planning_helpers import ACM, CELLS, COV

    from recast_policy.planning import build_cost_grid

    cov = COV & (CELLS[..., 0] < 1.8)
    grid = build_cost_grid(cov.float()[None], cov, ACM, CFG)
    u = clip_controls(torch.tensor([[1.0, 0.0]]).expand(1, CFG.horizon, 2).clone(), CFG)
    feasible = {}
    for horizon in (math.inf, 2.5, 1.5):
        cfg = dataclasses.replace(CFG, known_horizon=horizon)
        fast, ref = _compare(cfg, grid, (8.0, 0.0), 1.0, 0.0, u)
        assert bool(fast[1][0]) == bool(ref[1][0])
        feasible[horizon] = bool(fast[1][0])
    assert feasible == {math.inf: False, 2.5: False, 1.5: True}
    assert MPPIPlanner(dataclasses.replace(CFG, known_horizon=1.5))._known_steps == 15
    assert MPPIPlanner(CFG)._known_steps == CFG.horizon * CFG.substeps
    with pytest.raises(ValueError, match="known_horizon"):
        dataclasses.replace(CFG, known_horizon=0.0)
