"""The lattice search (`MPCConfig.search="lattice"`): the planning step as one exhaustive
scoring of the lattice, without the MPPI planner's view, progress and wait rules."""

import dataclasses
import math

import pytest
import torch
from planning_helpers import ACM, CFG, current_grid, min_clearance, simulate

from recast_policy.planning import MPPIPlanner, PlanStatus, TrainingFreePlanner
from recast_policy.planning.rollout import unicycle_rollout

LAT = dataclasses.replace(CFG, search="lattice", people_veto_margin=0.3)


def corridor(xy: torch.Tensor) -> torch.Tensor:
    return (xy[..., 1].abs() < 1.5).float()


def test_search_needs_the_lattice_mode_and_names_a_bad_mode():
    with pytest.raises(RuntimeError, match="search"):
        MPPIPlanner(CFG).search(current_grid(corridor), (9.0, 0.0))
    with pytest.raises(ValueError, match="search: mppi, lattice or people"):
        dataclasses.replace(CFG, search="cem")
    with pytest.raises(ValueError, match="w_heading"):
        dataclasses.replace(LAT, w_heading=-1.0)


def test_the_heading_term_is_the_mean_angle_to_the_goal_over_the_delta_steps():
    mpc = MPPIPlanner(LAT)
    u = torch.zeros(3, LAT.horizon, 2)
    u[1, :, 0] = 1.0  # straight ahead
    u[2, :2, 1] = math.pi / 2 / (2 * LAT.delta)  # turn on the spot by ~90 degrees (rate-limited)
    roll = unicycle_rollout(u, 0.0, 0.0, LAT)
    h = mpc._heading_term(roll, None, torch.tensor([20.0, 0.0]), ACM.bev)
    assert float(h[0]) == pytest.approx(0.0, abs=1e-4) and float(h[1]) == pytest.approx(0.0, abs=1e-3)
    k = LAT.substeps
    assert float(h[2]) == pytest.approx(float(roll.theta[2, k - 1 :: k].abs().mean()), abs=1e-3)
    assert 0.0 < float(h[2]) < float(roll.theta[2, -1])  # the mean, not the final heading
    behind = mpc._heading_term(roll, None, torch.tensor([-20.0, 0.0]), ACM.bev)
    assert float(behind[0]) == pytest.approx(math.pi, abs=1e-3)


def test_a_free_corridor_is_driven_at_full_speed_toward_the_goal():
    plan = TrainingFreePlanner(LAT, ACM).plan(current_grid(corridor), (9.0, 0.0))
    assert plan.status == PlanStatus.GO
    assert plan.solution.progress > 4.0 and abs(float(plan.waypoints[-1, 1])) < 0.3


def test_a_goal_behind_the_robot_turns_it_toward_the_goal():
    """No rule turns the robot: a turn toward the goal's side is the lattice's cheapest
    sequence."""
    plan = TrainingFreePlanner(LAT, ACM).plan(current_grid(corridor), (-5.0, 0.5))
    assert plan.status == PlanStatus.GO
    assert float(plan.controls[0, 1]) > 0.0  # the goal lies behind on the left
    heading = plan.solution.heading
    assert float(heading[-1]) > math.pi / 2  # ends facing back toward it


def test_a_person_walking_at_the_robot_is_met_with_the_margin_kept():
    """Straight on would come within the tier's margin of them; the search's plan does not."""
    people = torch.tensor([[4.0, 0.0, -1.0, 0.0]])
    grid = current_grid(corridor)
    plan = TrainingFreePlanner(LAT, ACM).plan(grid, (9.0, 0.0), v0=0.8, people=people)
    assert plan.status == PlanStatus.GO and plan.solution.terms["intrusion"] == 0.0
    u = torch.zeros(1, LAT.horizon, 2)
    u[0, :, 0] = 0.8
    *_, straight = MPPIPlanner(LAT).evaluate(u, grid, (9.0, 0.0), 0.8, 0.0, people=people)
    assert float(straight["intrusion"][0]) > 0.0
    t = (torch.arange(plan.solution.path.shape[0]) + 1) * LAT.dt
    person = torch.stack([4.0 - t, torch.zeros_like(t)], -1)
    within = t <= LAT.people_horizon
    gap = torch.linalg.norm(plan.solution.path - person, dim=-1)[within].min()
    assert float(gap) > LAT.footprint_radius + LAT.person_radius + 0.2  # the centre disc alone


def test_boxed_in_the_robot_stops_and_a_person_in_a_narrow_corridor_is_not_driven_into():
    grid = current_grid(corridor)
    grid = dataclasses.replace(grid, blocked=torch.ones_like(grid.blocked))  # even under the robot
    plan = TrainingFreePlanner(LAT, ACM).plan(grid, (5.0, 0.0))
    assert plan.status == PlanStatus.STOP_INFEASIBLE and plan.is_stop and plan.solution.n_feasible == 0
    # someone standing in a 1.2 m wide corridor right ahead: nothing passes; the cheapest plan
    # stands (WAIT) or creeps short of the person (GO: at these weights it stops 0.6 m short)
    narrow = lambda xy: (xy[..., 1].abs() < 0.6).float()  # noqa: E731
    people = torch.tensor([[1.6, 0.0, 0.0, 0.0]])
    plan = TrainingFreePlanner(LAT, ACM).plan(current_grid(narrow), (6.0, 0.0), people=people)
    assert plan.status in (PlanStatus.WAIT, PlanStatus.GO)
    assert float(plan.solution.path[:, 0].max()) < 1.6 - 0.5  # never drives into the person


def test_closed_loop_past_an_obstacle_off_the_line_to_the_goal():
    """Without a route field the goal term is the straight-line distance: an obstacle squarely
    on the line is a local minimum the search does not leave (the runtime's route memory gives
    it the cost-to-go round it); one beside the line is passed."""
    discs = [(3.0, 0.5, 0.4)]
    res = simulate(discs, (8.0, 0.0), seconds=14.0, cfg=LAT)
    assert not res.contact and min_clearance(res.poses, discs) > 0.25
    x, y, _ = res.poses[-1]
    assert math.hypot(x - 8.0, y) < 0.5 and PlanStatus.GOAL_REACHED in res.statuses


def test_the_people_mode_searches_the_lattice_only_with_someone_near():
    cfg = dataclasses.replace(LAT, search="people", search_people_distance=3.0)
    grid = current_grid(corridor)
    near = torch.tensor([[2.5, 1.0, 0.0, 0.0]])
    far = torch.tensor([[6.0, 1.0, 0.0, 0.0]])
    assert "heading" in TrainingFreePlanner(cfg, ACM).plan(grid, (9.0, 0.0), people=near).solution.terms
    for people in (far, None):
        plan = TrainingFreePlanner(cfg, ACM).plan(grid, (9.0, 0.0), people=people)
        assert plan.status == PlanStatus.GO and "heading" not in plan.solution.terms  # MPPI's
