import dataclasses
import itertools
import math

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from planning_helpers import ACM, BEV, CELLS, CFG, COV, current_grid, disc_score, min_clearance, simulate

from recast_policy.acmap import bev_lookup
from recast_policy.planning import MPPIPlanner, PlanStatus, TrainingFreePlanner, build_cost_grid
from recast_policy.planning.mpc import _lookup_table, as_goal, fan_people, future_term, oncoming_people
from recast_policy.planning.rollout import footprint_points, unicycle_rollout


def free(xy: torch.Tensor) -> torch.Tensor:
    return torch.ones(xy.shape[:-1])


def assert_never_blocked(grid, controls, v0=0.0, w0=0.0):
    """Every footprint disc centre of the dense rollout of `controls` is on an unblocked cell."""
    roll = unicycle_rollout(controls[None], v0, w0, CFG)
    pts = footprint_points(roll, CFG.footprint_offsets).reshape(1, -1, 2)
    blocked, _ = bev_lookup(grid.blocked.float(), torch.ones(BEV.nx, BEV.ny, dtype=torch.bool), pts, BEV)
    assert float(blocked.max()) == 0.0


def test_free_corridor_heads_for_the_goal():
    corridor = lambda xy: (xy[..., 1].abs() < 1.5).float()  # noqa: E731
    grid = current_grid(corridor)
    plan = TrainingFreePlanner(CFG, ACM).plan(grid, (9.0, 0.0))
    assert plan.status == PlanStatus.GO
    end = plan.waypoints[-1]
    assert float(end[0]) > 3.5 and abs(float(end[1])) < 0.5
    assert plan.solution.progress > 3.5 and plan.r_cur >= ACM.selection.tau
    assert torch.all(torch.diff(plan.waypoints[:, 0]) > 0)  # monotone forward progress
    assert_never_blocked(grid, plan.controls)


def test_obstacle_between_robot_and_goal_is_avoided():
    discs = [(3.0, 0.0, 0.4)]
    grid = current_grid(lambda xy: disc_score(xy, discs))
    plan = TrainingFreePlanner(CFG, ACM).plan(grid, (8.0, 0.0))
    assert plan.status == PlanStatus.GO
    assert_never_blocked(grid, plan.controls)
    # the densified waypoints keep out of the disc's inflated core
    path = plan.solution.path
    assert (
        float(torch.linalg.norm(path - torch.tensor([3.0, 0.0]), dim=-1).min()) > 0.4 + ACM.robot_half_width
    )
    # closed loop: around the obstacle to the goal, never touching it
    res = simulate(discs, (8.0, 0.0), seconds=14.0)
    assert not res.contact and min_clearance(res.poses, discs) > 0.25
    x, y, _ = res.poses[-1]
    assert math.hypot(x - 8.0, y) < 0.5 and PlanStatus.GOAL_REACHED in res.statuses


def test_gap_between_two_obstacles_is_passed():
    discs = [(3.0, 0.8, 0.3), (3.0, -0.8, 0.3)]
    res = simulate(discs, (7.0, 0.0), seconds=12.0)
    assert not res.contact and min_clearance(res.poses, discs) > 0.25
    xs = [p[0] for p in res.poses]
    assert max(xs) > 6.0  # went through the 0.5 m-wide free gap, not around


def test_same_seed_same_plan_and_warm_start_is_shifted():
    grid = current_grid(lambda xy: disc_score(xy, [(3.0, 0.3, 0.4)]))
    a, b = MPPIPlanner(CFG), MPPIPlanner(CFG)
    for _ in range(3):
        sa, sb = a.solve(grid, (8.0, 0.0), 0.4, 0.0), b.solve(grid, (8.0, 0.0), 0.4, 0.0)
        assert torch.equal(sa.controls, sb.controls) and sa.cost == sb.cost
    assert torch.equal(a.warm_start, sa.controls)
    a.reset()
    assert a.warm_start is None
    c = MPPIPlanner(dataclasses.replace(CFG, seed=1))
    sc = c.solve(grid, (8.0, 0.0), 0.4, 0.0)
    a.reset()
    assert not torch.equal(a.solve(grid, (8.0, 0.0), 0.4, 0.0).controls, sc.controls)


def test_the_solution_reports_the_evaluation_of_its_own_controls():
    # The chosen sample's evaluation is taken from its iteration's batch, not recomputed: it
    # must equal evaluating the chosen controls alone, term for term and point for point.
    # A huge temperature averages all feasible samples (a mean worse than the best sample, so
    # the best sample is returned); a tiny one makes the mean the best sample (the mean wins).
    grid = current_grid(lambda xy: disc_score(xy, [(3.0, 0.3, 0.4), (2.0, -1.2, 0.3)]))
    people = torch.tensor([[2.5, 1.0, 0.0, -0.4]])
    for temperature, v0 in itertools.product((1e6, 1e-6), (0.0, 0.4, 0.8)):
        mpc = MPPIPlanner(dataclasses.replace(CFG, temperature=temperature))
        sol = mpc.solve(grid, (8.0, 0.0), v0, 0.1, people=people)
        cost, feas, roll, terms = mpc.evaluate(sol.controls[None], grid, (8.0, 0.0), v0, 0.1, people=people)
        assert sol.feasible and bool(feas[0])
        assert sol.cost == float(cost[0]) and sol.progress == float(terms["progress"][0])
        assert sol.terms == {k: float(v[0]) for k, v in terms.items()}
        assert torch.equal(sol.path, roll.xy[0])
        assert torch.equal(sol.waypoints, roll.waypoints(CFG.substeps)[0])


def test_warm_start_keeps_the_previous_solution_in_the_sample_set():
    """With no noise the next call can only return the shifted previous solution, a primitive,
    or their weighted mean: the shifted solution's cost bounds it."""
    cfg = dataclasses.replace(CFG, sigma_v=0.0, sigma_w=0.0, iterations=1)
    grid = current_grid(free)
    mpc = MPPIPlanner(cfg)
    first = mpc.solve(grid, (6.0, 2.0))
    shifted = torch.cat([first.controls[1:], first.controls[-1:]])
    cost, feas, _, _ = mpc.evaluate(shifted[None], grid, (6.0, 2.0), 0.0, 0.0)
    second = mpc.solve(grid, (6.0, 2.0))
    assert bool(feas[0]) and second.cost <= float(cost[0]) + 1e-6


def test_goal_beyond_the_grid_and_bad_inputs():
    grid = current_grid(free)
    plan = TrainingFreePlanner(CFG, ACM).plan(grid, (40.0, 5.0))
    assert plan.status == PlanStatus.GO and plan.solution.progress > 3.0
    mpc = MPPIPlanner(CFG)
    with pytest.raises(ValueError, match="goal"):
        mpc.solve(grid, (1.0, 2.0, 3.0))
    with pytest.raises(ValueError, match="NaN"):
        mpc.solve(grid, (float("nan"), 0.0))
    with pytest.raises(ValueError, match="finite"):
        mpc.solve(grid, (3.0, 0.0), v0=float("inf"))
    two = build_cost_grid(torch.ones(2, BEV.nx, BEV.ny), COV, ACM, CFG)
    with pytest.raises(ValueError, match="B = 1"):
        mpc.solve(two, (3.0, 0.0))


def test_the_wall_clearance_term_prices_rollouts_beside_a_wall():
    """A wall along world y = 1.0 (score 0 beyond it): driving straight 1.0 m from it pays no
    clearance term, 0.2 m from it (the robot at y = 0.8) it does; with clearance 0 neither."""
    wall = lambda xy: (xy[..., 1] < 1.0).float()  # noqa: E731
    straight = torch.zeros(CFG.horizon, 2)
    straight[:, 0] = 0.6
    assert CFG.w_clearance == 0.0  # off by default
    for clearance, weight in ((0.3, 0.5), (0.0, 0.0)):
        cfg = dataclasses.replace(CFG, clearance=clearance, w_clearance=weight)
        terms = []
        for y0 in (0.0, 0.8):
            grid = current_grid(wall, pose=(0.0, y0, 0.0), cfg=cfg)  # the wall 1.0 - y0 to the left
            _, feasible, _, t = MPPIPlanner(cfg).evaluate(straight[None], grid, (6.0, 0.0), 0.6, 0.0)
            assert bool(feasible[0])
            terms.append(float(t["clearance"][0]))
        if clearance > 0:
            assert terms[1] > 0.05 and terms[0] == 0.0, terms
        else:
            assert terms == [0.0, 0.0]
    with pytest.raises(ValueError, match="clearance"):
        dataclasses.replace(CFG, clearance=-0.1)


def test_the_semantic_margin_keeps_the_centre_off_forbidden_ground_it_would_graze():
    # Forbidden ground from 4 cm left of the straight line to the goal: the disc centres clear
    # it, so without a margin the robot drives along its edge; with 0.1 m it keeps off.
    strip = lambda xy: torch.where((xy[..., 1] > 0.04) & (xy[..., 1] < 1.5), 0.0, 1.0)  # noqa: E731
    cfg = dataclasses.replace(CFG, semantic_margin=0.1)
    edge = lambda sol: float(sol.path[..., 1].max())  # noqa: E731
    loose = MPPIPlanner(CFG).solve(current_grid(strip), (6.0, 0.0))
    tight = MPPIPlanner(cfg).solve(current_grid(strip, cfg=cfg), (6.0, 0.0))
    assert loose.feasible and tight.feasible
    assert edge(loose) > 0.04 - 0.1 - 1e-6 and float(loose.path[-1, 0]) > 3.0
    path = tight.path[torch.linalg.norm(tight.path, dim=-1) > cfg.semantic_margin_free]
    assert float(path[:, 1].max()) < 0.04 - 0.1 + BEV.resolution  # 0.1 m off the edge, to a cell
    assert float(tight.path[-1, 0]) > 2.0  # and still goes for the goal


def test_the_margins_free_zone_holds_only_for_a_robot_standing_in_the_margin():
    # A band of margin cells 0.1-0.2 m ahead, inside `semantic_margin_free` (0.3 m): driving
    # straight through it is feasible when the robot's own cell is a margin cell too (it may
    # leave the margin it stands in) and infeasible when it is not (a robot outside the margin
    # never needs to enter it). Checked through the kernel and the torch reference alike.
    cfg = dataclasses.replace(CFG, semantic_margin=0.1)
    full = torch.ones(BEV.nx, BEV.ny, dtype=torch.bool)
    grid = build_cost_grid(torch.ones(1, BEV.nx, BEV.ny), full, ACM, cfg)
    x = CELLS[..., 0]
    band = (x > 0.1) & (x < 0.2)
    start = torch.zeros_like(band)  # the cell that holds the robot's centre
    start[round(-BEV.x_min / BEV.resolution), round(-BEV.y_min / BEV.resolution)] = True
    assert cfg.semantic_margin_free > 0.2 and not bool((band & start).any())
    u = torch.zeros(2, cfg.horizon, 2)
    u[:, :2, 0] = 0.3  # 0.3 m ahead, then stand
    pl = MPPIPlanner(cfg)
    for stands_in_it in (True, False):
        marked = dataclasses.replace(grid, margin=(band | (start & stands_in_it))[None])
        kernel = pl.evaluate(u, marked, (6.0, 0.0), 0.0, 0.0)[1]
        tab = _lookup_table(marked, cfg.unknown_cost)
        reference = pl._evaluate_reference(u, tab, marked, as_goal((6.0, 0.0)), 0.0, 0.0)[1]
        assert kernel.tolist() == reference.tolist() == [stands_in_it, stands_in_it]


def test_the_yield_term_charges_moving_toward_a_yielded_to_person_only():
    """A named addition, no equation of the paper (`MPCConfig.w_yield`): a person standing
    1.2 m ahead inside a yield zone makes driving at them cost, turning aside or holding still
    cost nothing, and a person walking away, outside the cone or beyond the radius costs
    nothing."""
    corridor = lambda xy: (xy[..., 1].abs() < 3.0).float()  # noqa: E731
    grid = current_grid(corridor)
    pl = MPPIPlanner(CFG)
    h = CFG.horizon
    ahead = torch.zeros(h, 2)
    ahead[:, 0] = 0.8
    still = torch.zeros(h, 2)
    aside = torch.zeros(h, 2)
    aside[:, 0], aside[:, 1] = 0.3, 1.0  # a hard left turn: the person soon leaves the cone
    u = torch.stack([ahead, still, aside])
    zone = (1.8, 65.0, 0.3)

    def yield_cost(person):
        people = torch.tensor([person], dtype=torch.float32)
        *_, terms = pl.evaluate(u, grid, (8.0, 0.0), 0.0, 0.0, people=people, yield_zone=zone)
        return terms["yield"]

    standing = yield_cost([1.2, 0.0, 0.0, 0.0])
    assert float(standing[0]) > 0.5 and float(standing[1]) == 0.0
    assert float(standing[2]) < 0.25 * float(standing[0])
    for person in ([1.2, 0.0, 1.0, 0.0], [0.0, -1.2, 0.0, 0.0], [4.0, 0.0, 0.0, 0.0]):
        # walking away; beside on the right (the turn is to the left); far
        assert float(yield_cost(person).abs().max()) < 1e-6, person
    # without a zone the term is absent, and the solution never drives at the person
    *_, terms = pl.evaluate(u, grid, (8.0, 0.0), 0.0, 0.0, people=torch.tensor([[1.2, 0.0, 0.0, 0.0]]))
    assert float(terms["yield"].abs().max()) == 0.0
    with pytest.raises(ValueError, match="yield_zone"):
        pl.evaluate(
            u,
            grid,
            (8.0, 0.0),
            0.0,
            0.0,
            people=torch.tensor([[1.2, 0.0, 0.0, 0.0]]),
            yield_zone=(0, 65, 0.3),
        )
    sol = MPPIPlanner(CFG).solve(
        grid, (8.0, 0.0), people=torch.tensor([[1.2, 0.0, 0.0, 0.0]]), yield_zone=zone
    )
    roll = unicycle_rollout(sol.controls[None], 0.0, 0.0, CFG)
    n = round(CFG.yield_horizon / CFG.dt)
    toward = roll.v[0, :n] * torch.cos(
        torch.atan2(-roll.xy[0, :n, 1], 1.2 - roll.xy[0, :n, 0]) - roll.theta[0, :n]
    )
    assert float(toward.max()) < 0.3


def test_the_people_tier_measures_intrusion_into_its_margin():
    """J = sum_t e^(-t / people_decay) max(0, margin - gap_t) dt over `people_horizon`, gap the
    footprint edge to person edge: standing still with a person 0.1 m off the front disc's edge."""
    cfg = dataclasses.replace(CFG, people_veto_margin=0.3)
    grid = current_grid(free)
    pl = MPPIPlanner(cfg)
    front = max(cfg.footprint_offsets)
    x = front + cfg.footprint_radius + cfg.person_radius + 0.1
    still = torch.zeros(1, cfg.horizon, 2)
    *_, terms = pl.evaluate(still, grid, (8.0, 0.0), 0.0, 0.0, people=torch.tensor([[x, 0.0, 0.0, 0.0]]))
    t = (torch.arange(cfg.horizon * cfg.substeps, dtype=torch.float32) + 1.0) * cfg.dt
    wt = torch.exp(-t / cfg.people_decay) * (t <= cfg.people_horizon)
    expected = float((wt * (0.3 - 0.1)).sum() * cfg.dt)
    assert float(terms["intrusion"][0]) == pytest.approx(expected, rel=1e-4)
    # beyond the margin, and with the tier off, nothing
    *_, far = pl.evaluate(still, grid, (8.0, 0.0), 0.0, 0.0, people=torch.tensor([[x + 0.25, 0.0, 0.0, 0.0]]))
    assert float(far["intrusion"][0]) == 0.0
    off = MPPIPlanner(dataclasses.replace(cfg, people_veto_margin=0.0))
    *_, none = off.evaluate(still, grid, (8.0, 0.0), 0.0, 0.0, people=torch.tensor([[x, 0.0, 0.0, 0.0]]))
    assert float(none["intrusion"][0]) == 0.0
    with pytest.raises(ValueError, match="people_veto_margin"):
        dataclasses.replace(cfg, people_veto_margin=-0.1)


def test_the_people_tier_prefers_a_plan_that_keeps_the_margin():
    """A head-on walker in a corridor: the soft people term alone accepts a plan that grazes the
    margin; with the tier on the plan keeps it, and the tier changes nothing without people."""
    grid = current_grid(lambda xy: (xy[..., 1].abs() < 1.0).float())
    walker = torch.tensor([[4.0, 0.0, -1.0, 0.0]])
    judge = MPPIPlanner(dataclasses.replace(CFG, people_veto_margin=0.3))

    def intrusion(sol) -> float:
        *_, terms = judge.evaluate(sol.controls[None], grid, (8.0, 0.0), 0.8, 0.0, people=walker)
        return float(terms["intrusion"][0])

    soft = MPPIPlanner(CFG).solve(grid, (8.0, 0.0), 0.8, 0.0, people=walker)
    tiered_cfg = dataclasses.replace(CFG, people_veto_margin=0.3)
    tier = MPPIPlanner(tiered_cfg).solve(grid, (8.0, 0.0), 0.8, 0.0, people=walker)
    assert soft.feasible and tier.feasible
    assert intrusion(soft) > 0.0 and intrusion(tier) == 0.0
    assert tier.progress > 1.0  # it still makes way toward the goal
    plain = MPPIPlanner(CFG).solve(grid, (8.0, 0.0), 0.8, 0.0)
    tiered = MPPIPlanner(tiered_cfg).solve(grid, (8.0, 0.0), 0.8, 0.0)
    assert torch.equal(plain.controls, tiered.controls)


def test_the_lattice_holds_each_first_command_then_keeps_straightens_stops_or_turns_back():
    assert MPPIPlanner(CFG)._lattice.shape[0] == 0  # off by default
    cfg = dataclasses.replace(CFG, lattice_hold=2, lattice_speeds=(0.0, 0.5), lattice_turns=3)
    lat = MPPIPlanner(cfg)._lattice
    assert lat.shape[1:] == (cfg.horizon, 2)
    rows = {tuple(map(tuple, r.tolist())) for r in lat}
    h, w = cfg.horizon, cfg.w_max
    step = lambda v1, w1, v2, w2: tuple([(v1, w1)] * 2 + [(v2, w2)] * (h - 2))  # noqa: E731
    for first in ((0.5, w), (0.5, -w), (0.5, 0.0), (0.0, w)):
        v1, w1 = first
        for follow in ((v1, w1), (v1, 0.0), (0.0, 0.0), (v1, -w1)):
            assert step(v1, w1, *follow) in rows
    assert len(rows) == lat.shape[0]  # no duplicates
    grid = current_grid(lambda xy: (xy[..., 1].abs() < 1.0).float())
    sol = MPPIPlanner(cfg).solve(grid, (8.0, 0.0), 0.0, 0.0)
    assert sol.feasible and sol.progress > 1.0
    assert_never_blocked(grid, sol.controls)


def _lane_field(y_lo: float, y_hi: float) -> torch.Tensor:
    """(nx, ny) traffic 0.9 on the body-frame band y_lo <= y <= y_hi, 0 elsewhere."""
    y = CELLS[..., 1]
    return torch.where((y >= y_lo) & (y <= y_hi), 0.9, 0.0)


def test_the_traffic_term_is_the_weighted_mean_over_the_rollout_tail():
    cfg = dataclasses.replace(CFG, w_traffic=0.5, traffic_tail=1.0)
    mpc = MPPIPlanner(cfg)
    grid = current_grid(free)
    u = torch.zeros(2, cfg.horizon, 2)
    u[1, :, 0] = 1.0  # one stands still, one drives straight ahead at 1 m/s
    lane = _lane_field(-0.5, 0.5)
    cost, _, _, terms = mpc.evaluate(u, grid, (9.0, 0.0), 0.0, 0.0, traffic=lane)
    base, *_ = MPPIPlanner(CFG).evaluate(u, grid, (9.0, 0.0), 0.0, 0.0)
    torch.testing.assert_close(terms["traffic"], torch.tensor([0.45, 0.45]), atol=1e-5, rtol=0)
    torch.testing.assert_close(cost - base, terms["traffic"], atol=1e-5, rtol=0)
    off, *_ = MPPIPlanner(CFG).evaluate(u, grid, (9.0, 0.0), 0.0, 0.0, traffic=lane)
    torch.testing.assert_close(off, base)  # no weight: the field changes nothing


def test_the_future_term_charges_waiting_where_a_walker_will_pass():
    # One person walks straight down the robot's x axis toward it at 1 m/s from 6 m: a robot
    # standing at the origin is in their way from t = 5 s on, one that turned 45 degrees left
    # and drove 2 m before stopping never is, and a standing person costs nothing.
    cfg = dataclasses.replace(CFG, w_future=1.0, future_dt=0.25)
    u = torch.zeros(2, cfg.horizon, 2)
    u[1, :4, 1] = math.pi / 4 / 2.0  # 45 degrees left over 2 s ...
    u[1, 4:8, 0] = 1.0  # ... then 2 m on that heading, then waits there
    roll = unicycle_rollout(u, 0.0, 0.0, cfg)
    walker = torch.tensor([[6.0, 0.0, -1.0, 0.0]])
    cost = future_term(roll, walker, cfg)
    # The standing robot by hand: the footprint discs at x = -0.2, 0, 0.2 and the walker at
    # x = 6 - t, gap = min |x_disc - x_p| - 0.5, over t = 3.25 .. 8 s.
    t = torch.arange(1, 20, dtype=torch.float64) * 0.25 + 3.0
    x = 6.0 - t
    gap = torch.stack([(x - o).abs() for o in (-0.2, 0.0, 0.2)]).amin(0) - 0.5
    want = ((0.3 - gap).clamp_min(0) * torch.exp(-(t - 3.0) / 2.0)).sum() * 0.25
    assert float(cost[0]) == pytest.approx(float(want), rel=1e-4)
    assert float(cost[0]) > 0.05 and float(cost[1]) == 0.0
    standing = torch.tensor([[1.0, 0.0, 0.0, 0.0]])
    assert torch.equal(future_term(roll, standing, cfg), torch.zeros(2))
    assert torch.equal(future_term(roll, walker, CFG), torch.zeros(2))  # w_future 0: off
    assert torch.equal(future_term(roll, None, cfg), torch.zeros(2))


@settings(max_examples=25, deadline=None)
@given(
    st.floats(1.0, 8.0),
    st.floats(-2.0, 2.0),
    st.floats(-1.5, 1.5),
    st.floats(-1.5, 1.5),
    st.floats(0.1, 4.0),
)
def test_the_future_term_is_batched_non_negative_and_linear_in_its_weight(x, y, vx, vy, w):
    cfg = dataclasses.replace(CFG, w_future=1.0)
    gen = torch.Generator().manual_seed(0)
    u = torch.rand(4, cfg.horizon, 2, generator=gen) * torch.tensor([1.0, 2.0]) - torch.tensor([0.0, 1.0])
    roll = unicycle_rollout(u, 0.0, 0.0, cfg)
    people = torch.tensor([[x, y, vx, vy], [x - 1.0, -y, -vx, vy]])
    one = future_term(roll, people, cfg)
    assert one.shape == (4,) and bool((one >= 0).all())
    scaled = future_term(roll, people, dataclasses.replace(cfg, w_future=w))
    torch.testing.assert_close(scaled, w * one)
    rows = torch.stack(
        [future_term(unicycle_rollout(u[i : i + 1], 0.0, 0.0, cfg), people, cfg)[0] for i in range(4)]
    )
    torch.testing.assert_close(rows, one)  # each rollout's charge is its own


def test_with_the_future_term_the_mpc_does_not_wait_in_a_walkers_way():
    # Open ground, the goal straight ahead behind someone walking at the robot down its
    # axis: the charge is in the evaluation's terms and its cost, and the plan chosen with it
    # carries no more of the charge than the plan chosen without it would.
    grid = current_grid(free)
    walker = torch.tensor([[5.0, 0.0, -1.0, 0.0]])
    cfg = dataclasses.replace(CFG, w_future=2.0)
    u = torch.zeros(1, cfg.horizon, 2)
    cost, _, _, terms = MPPIPlanner(cfg).evaluate(u, grid, (9.0, 0.0), 0.0, 0.0, people=walker)
    base, _, _, base_terms = MPPIPlanner(CFG).evaluate(u, grid, (9.0, 0.0), 0.0, 0.0, people=walker)
    assert float(terms["future"][0]) > 0.0 and float(base_terms["future"][0]) == 0.0
    torch.testing.assert_close(cost - base, terms["future"], atol=1e-5, rtol=0)
    with_term = MPPIPlanner(cfg).solve(grid, (9.0, 0.0), 0.0, 0.0, people=walker)
    without = MPPIPlanner(CFG).solve(grid, (9.0, 0.0), 0.0, 0.0, people=walker)
    assert with_term.feasible
    assert (
        with_term.terms["future"]
        < future_term(unicycle_rollout(without.controls[None], 0.0, 0.0, cfg), walker, cfg)[0] + 1e-6
    )


@pytest.mark.parametrize(
    "field, value",
    [
        ("w_future", -1.0),
        ("w_future", math.inf),
        ("future_horizon", 3.0),
        ("future_horizon", math.inf),
        ("future_decay", 0.0),
        ("future_dt", 0.0),
        ("future_margin", -0.1),
        ("future_speed", math.nan),
    ],
)
def test_bad_future_settings_are_refused_by_name(field, value):
    with pytest.raises(ValueError, match=field):
        dataclasses.replace(CFG, **{field: value})


def test_a_robot_standing_in_a_lane_steps_out_of_it_and_bad_traffic_is_refused():
    cfg = dataclasses.replace(CFG, w_traffic=2.0)
    grid = current_grid(free)
    # The goal lies 0.5 m ahead: the plan ends near where the robot stands, in the lane.
    goal = (0.5, 0.0)
    stay = MPPIPlanner(CFG)
    stay.reset(0)
    here = stay.solve(grid, goal)
    step = MPPIPlanner(cfg)
    step.reset(0)
    out = step.solve(grid, goal, traffic=_lane_field(-0.6, 0.6))
    assert abs(float(here.path[-1, 1])) < 0.6 <= abs(float(out.path[-1, 1]))
    with pytest.raises(ValueError, match="traffic must have shape"):
        step.solve(grid, goal, traffic=torch.zeros(3, 3))
    with pytest.raises(ValueError, match="w_traffic"):
        dataclasses.replace(CFG, w_traffic=-1.0)
    with pytest.raises(ValueError, match="traffic_tail"):
        dataclasses.replace(CFG, traffic_tail=0.0)


BODY_PEOPLE = st.lists(
    st.tuples(*(st.floats(-5.0, 5.0, allow_nan=False) for _ in range(4))), min_size=0, max_size=6
)
"""Up to six body-frame people (x, y, vx, vy)."""


def as_people(people: list[tuple[float, ...]]) -> torch.Tensor:
    return torch.tensor(people, dtype=torch.float32).reshape(-1, 4)


@settings(max_examples=40, deadline=None)
@given(
    people=BODY_PEOPLE,
    fan=st.floats(1.0, 90.0),
)
def test_a_fan_keeps_the_people_and_adds_each_walker_turned_both_ways_at_its_speed(people, fan):
    p = as_people(people)
    out = fan_people(p, fan, 0.3)
    walk = torch.linalg.norm(p[:, 2:], dim=1) > 0.3
    w = int(walk.sum())
    assert out.shape == (p.shape[0] + 2 * w, 4)
    assert torch.equal(out[: p.shape[0]], p)  # the people first, untouched
    for k, sign in ((0, 1.0), (1, -1.0)):
        turned = out[p.shape[0] + k * w : p.shape[0] + (k + 1) * w]
        assert torch.equal(turned[:, :2], p[walk, :2])  # from where they stand
        torch.testing.assert_close(
            torch.linalg.norm(turned[:, 2:], dim=1), torch.linalg.norm(p[walk, 2:], dim=1)
        )
        ang = torch.atan2(turned[:, 3], turned[:, 2]) - torch.atan2(p[walk, 3], p[walk, 2])
        ang = torch.remainder(ang + math.pi, 2 * math.pi) - math.pi
        torch.testing.assert_close(ang, torch.full_like(ang, sign * math.radians(fan)), atol=1e-4, rtol=0)


def test_the_fan_charges_a_plan_where_a_walker_may_turn_and_leaves_the_yield_term_to_the_people():
    """A walker crossing ahead from the right, leaving the corridor's centre line at 1 m/s:
    at constant velocity a straight plan passes behind them; turned toward the robot's way,
    the straight plan meets them, so only the fan charges it. The yield term reads the person
    alone (its shapes stay the people's)."""
    grid = current_grid(free)
    ahead = torch.zeros(1, CFG.horizon, 2)
    ahead[0, :, 0] = 0.8
    walker = torch.tensor([[2.5, -0.9, 0.0, 1.0]])
    plain = MPPIPlanner(CFG)
    fanned = MPPIPlanner(dataclasses.replace(CFG, people_fan_deg=60.0))
    *_, t0 = plain.evaluate(ahead, grid, (8.0, 0.0), 0.8, 0.0, people=walker)
    *_, t1 = fanned.evaluate(ahead, grid, (8.0, 0.0), 0.8, 0.0, people=walker)
    assert float(t1["people"][0]) > float(t0["people"][0]) + 0.1
    zone = (1.8, 65.0, 0.3)
    *_, y0 = plain.evaluate(ahead, grid, (8.0, 0.0), 0.8, 0.0, people=walker, yield_zone=zone)
    *_, y1 = fanned.evaluate(ahead, grid, (8.0, 0.0), 0.8, 0.0, people=walker, yield_zone=zone)
    torch.testing.assert_close(y0["yield"], y1["yield"])
    with pytest.raises(ValueError, match="people_fan_deg"):
        dataclasses.replace(CFG, people_fan_deg=120.0)


@settings(max_examples=40, deadline=None)
@given(
    people=BODY_PEOPLE,
    side=st.floats(0.1, 2.0),
)
def test_each_person_walking_at_the_robot_gets_a_copy_on_its_left_and_no_one_else(people, side):
    p = as_people(people)
    out = oncoming_people(p, side, 0.3)
    at = (p[:, 0] > 0) & (-p[:, 2] > torch.clamp(p[:, 3].abs(), min=0.3))
    assert out.shape == (p.shape[0] + int(at.sum()), 4)
    assert torch.equal(out[: p.shape[0]], p)
    beside = out[p.shape[0] :]
    torch.testing.assert_close(beside[:, 1] - p[at, 1], torch.full((int(at.sum()),), side))
    assert torch.equal(beside[:, [0, 2, 3]], p[at][:, [0, 2, 3]])


def test_the_pass_side_copy_makes_the_planner_pass_a_head_on_walker_on_its_right():
    """A walker coming down the robot's line, 0.1 m to its right, in an open floor: without the
    copy the plan passes them on its left (the nearer way round); with it, on its right."""
    grid = current_grid(free)
    walker = torch.tensor([[4.0, -0.1, -1.0, 0.0]])

    def passing_y(side: float) -> float:
        cfg = dataclasses.replace(CFG, people_pass_side=side)
        sol = MPPIPlanner(cfg).solve(grid, (8.0, 0.0), 0.8, 0.0, people=walker)
        roll = unicycle_rollout(sol.controls[None], 0.8, 0.0, cfg)
        t = (torch.arange(roll.xy.shape[1], dtype=torch.float32) + 1.0) * cfg.dt
        meet = int(torch.argmin((roll.xy[0, :, 0] - (4.0 - t)).abs()))  # beside the walker
        return float(roll.xy[0, meet, 1])

    assert passing_y(0.0) > 0.3
    assert passing_y(0.6) < -0.5
    with pytest.raises(ValueError, match="people_pass_side"):
        dataclasses.replace(CFG, people_pass_side=-0.5)
