import dataclasses
import math

import pytest
import torch
from hypothesis import given
from hypothesis import strategies as st
from planning_helpers import ACM, BEV, CELLS, CFG, COV, current_grid, min_clearance, simulate

from recast_policy.planning import (
    MPCConfig,
    PlanStatus,
    TrainingFreePlanner,
    WaypointController,
    build_cost_grid,
    goal_in_view,
    rotation_direction,
    with_zones,
    zone_depth,
    zone_turn_depths,
)
from recast_policy.selection import StopReason

NX, NY = BEV.nx, BEV.ny


WAITING = {"wait_people_distance": 2.5}  # the WAIT rule is off by default


def planner(**overrides) -> TrainingFreePlanner:
    return TrainingFreePlanner(dataclasses.replace(CFG, **overrides), ACM)


def free(xy: torch.Tensor) -> torch.Tensor:
    return torch.ones(xy.shape[:-1])


def test_everything_unsafe_turns_in_place_to_search_then_stops():
    grid = current_grid(lambda xy: torch.zeros(xy.shape[:-1]))
    pl = planner()
    plan = pl.plan(grid, (6.0, 0.0), v0=0.5)
    # DESIGN.md: no permanent STOP on an empty or unsafe view: turn in place to look around...
    assert plan.status == PlanStatus.ROTATE and float(plan.waypoints.abs().sum()) == 0.0
    v, _ = WaypointController(CFG).command(plan, torch.zeros(3), 0.0, 0.5, 0.0)
    assert v == pytest.approx(0.5 - CFG.a_max * CFG.control_dt)  # braking at the limit, no translation
    # ...for about a full turn, then stop and rest.
    statuses = [pl.plan(grid, (6.0, 0.0)).status for _ in range(CFG.max_search_delta + 3)]
    assert PlanStatus.STOP_NO_PROGRESS in statuses
    assert all(s in (PlanStatus.ROTATE, PlanStatus.STOP_NO_PROGRESS) for s in statuses)
    stop = type(plan).stopped(PlanStatus.STOP_NO_PROGRESS, CFG.horizon)
    assert WaypointController(CFG).command(stop, torch.zeros(3), 0.0, 0.0, 0.0) == (0.0, 0.0)


def test_unsafe_right_under_the_robot_is_infeasible():
    # even the brake is infeasible when the cells the footprint already occupies are blocked
    score = torch.ones(1, NX, NY)
    grid = build_cost_grid(score, torch.ones(NX, NY, dtype=torch.bool), ACM, CFG)
    grid = dataclasses.replace(grid, blocked=torch.ones_like(grid.blocked))
    plan = planner().plan(grid, (5.0, 0.0))
    assert plan.status == PlanStatus.STOP_INFEASIBLE and plan.solution.n_feasible == 0


@pytest.mark.parametrize(
    ("goal", "side"), [((-3.0, 1.0), 1), ((-3.0, -1.0), -1), ((0.5, 4.0), 1), ((0.5, -3.0), -1)]
)
def test_goal_out_of_view_rotates_toward_it(goal, side):
    plan = planner().plan(current_grid(free), goal)
    assert plan.status == PlanStatus.ROTATE and plan.rotate == side
    assert plan.selection_reason == StopReason.EMPTY_WINDOW
    v, w = WaypointController(CFG).command(plan, torch.zeros(3), 0.0, 0.0, 0.0)
    assert v == 0.0 and w == pytest.approx(side * CFG.alpha_max * CFG.control_dt)  # rate-limited start
    v, w = WaypointController(CFG).command(plan, torch.zeros(3), 0.0, 0.0, side * 0.8)
    assert w == pytest.approx(side * CFG.rotate_speed)


def test_a_turn_toward_a_route_nearly_behind_goes_on_the_way_it_began():
    """The route swings across straight behind between two Delta steps (the robot turned, or
    the route's aim moved): the turn keeps its direction while that way faces the route within
    half a turn and one Delta, instead of swinging back (office 3 of offset 0 without its
    people turned 0.4 rad left and right for 36 s); beyond that it turns the shorter way."""
    pl = planner()
    grid = current_grid(free)
    assert pl.plan(grid, (-3.0, 0.3)).rotate == 1  # 174 degrees left: left is shorter
    assert pl.plan(grid, (-3.0, -0.2)).rotate == 1  # now 176 right: left still faces it in 184
    assert planner().plan(grid, (-3.0, -0.2)).rotate == -1  # afresh, the shorter way
    # 207 degrees the ongoing way, more than half a turn and a Delta's 23: the shorter way
    assert pl.plan(grid, (-3.0, -1.5)).rotate == -1


def test_goal_straight_behind_turns_to_the_cheaper_side():
    # an unsafe patch on the left front: the rotation goes right
    score_fn = lambda xy: torch.where((xy[..., 1] > 0) & (xy[..., 0] > 0.5), 0.0, 1.0)  # noqa: E731
    plan = planner().plan(current_grid(score_fn), (-4.0, 0.001))
    assert plan.status == PlanStatus.ROTATE and plan.rotate == -1
    plan = planner().plan(current_grid(free), (-4.0, 0.001))
    assert plan.rotate == 1  # bearing just left of behind, nothing to choose: left


def test_rotation_direction_rule():
    assert rotation_direction(math.radians(100), 0.5, 0.5, 0.5) == 1
    assert rotation_direction(math.radians(-100), 0.5, 0.5, 0.5) == -1
    assert rotation_direction(math.radians(179), 1.0, 0.0, 0.5) == -1  # nearly behind: cost decides
    assert rotation_direction(math.radians(90), 1.0, 0.0, 0.5) == 1  # clearly left: bearing decides
    assert goal_in_view(torch.tensor([1.0, 0.99]), 90.0) and not goal_in_view(torch.tensor([1.0, 1.01]), 90.0)
    assert not goal_in_view(torch.tensor([1.0, 0.9]), 90.0, margin_deg=5.0)


def test_blocked_rotation_stops():
    grid = current_grid(free)
    blocked = grid.blocked.clone()
    blocked[0][torch.linalg.norm(CELLS - torch.tensor([-0.15, 0.0]), dim=-1) < 0.06] = (
        True  # behind the centre
    )
    plan = planner().plan(dataclasses.replace(grid, blocked=blocked), (-3.0, 1.0))
    assert plan.status == PlanStatus.STOP_INFEASIBLE and "rotation" in plan.message


OFFSETS = torch.tensor([[o, 0.0] for o in CFG.footprint_offsets])


def _walled(grid):
    """`grid` with a wall behind the robot: beyond the back-off's reach, outside the sweep."""
    wall = grid.blocked.clone()
    wall[0][CELLS[..., 0] < -0.45] = True
    return dataclasses.replace(grid, blocked=wall)


def test_a_robot_in_a_keep_away_zones_edge_turns_where_an_obstacle_would_stop_it():
    """Only a keep-away zone's cells in the rotation sweep (the robot stands in the zone's
    edge): the robot turns toward the route, where the same cells blocked by an obstacle stop
    it, a wall behind refusing the back-off (office 16 of offset 2 stood 42 s so)."""
    grid = _walled(current_grid(free))
    # rear left: a left turn swings the rear disc out of the zone
    zoned = with_zones(grid, torch.tensor([[-0.3, 0.5]]), torch.tensor([0.6]), footprint=OFFSETS)
    assert torch.equal(zoned.zone_only, zoned.blocked & ~grid.blocked)
    sweep = torch.linalg.norm(CELLS, dim=-1) <= 0.2 + 0.5 * math.sqrt(2.0) * BEV.resolution
    assert bool(zoned.zone_only[0][sweep].any())  # the zone reaches into the sweep
    plan = planner().plan(zoned, (-3.0, 1.0))
    assert plan.status == PlanStatus.ROTATE and plan.rotate == 1 and "keep-away zone" in plan.message
    as_obstacle = dataclasses.replace(zoned, zone_only=None)
    plan = planner().plan(as_obstacle, (-3.0, 1.0))
    assert plan.status == PlanStatus.STOP_INFEASIBLE and "rotation" in plan.message


def test_cells_only_the_route_memory_recalls_do_not_refuse_a_turn_on_the_spot():
    """A remembered block beside the robot (`NavigatorConfig.memory_in_grid`, ROUTE_MEMORY) in
    the rotation sweep, a wall behind refusing the back-off: the robot turns (hospital 21 of
    offset 0 stood 45 s to the timeout so under `memory_in_grid="near"`); the same cells seen in
    this frame stop it, and the survey turn obeys the same rule."""
    from recast_policy.planning.grid import GridSource

    grid = _walled(current_grid(free))
    side = torch.linalg.norm(CELLS - torch.tensor([-0.1, 0.22]), dim=-1) < 0.06  # beside the robot
    sweep = torch.linalg.norm(CELLS, dim=-1) <= 0.2 + 0.5 * math.sqrt(2.0) * BEV.resolution
    assert bool((side & sweep).any())
    blocked = grid.blocked.clone()
    blocked[0][side] = True
    source = grid.source.clone()
    source[0][side] = int(GridSource.ROUTE_MEMORY)
    recalled = dataclasses.replace(grid, blocked=blocked, source=source)
    plan = planner().plan(recalled, (-3.0, 1.0))
    assert plan.status == PlanStatus.ROTATE, plan.message
    assert planner().turn(recalled, 1) is not None
    seen = dataclasses.replace(recalled, source=grid.source)
    plan = planner().plan(seen, (-3.0, 1.0))
    assert plan.status == PlanStatus.STOP_INFEASIBLE and "rotation" in plan.message
    assert planner().turn(seen, 1) is None
    source[0][side] = int(GridSource.MEMORY)  # remembered forbidden ground still refuses it
    ground = dataclasses.replace(recalled, source=source)
    assert planner().plan(ground, (-3.0, 1.0)).status == PlanStatus.STOP_INFEASIBLE


def test_a_turn_in_a_keep_away_zones_edge_keeps_within_zone_turn_depth():
    """Rear right, the rear disc 0.04 m in: a left turn toward the route would swing it 0.11 m
    in, past `zone_turn_depth` (the ratchet that took office 16 of offset 8 to 1.50 m of its
    1.5 m), so the robot turns right; with the rule off (inf) it turns left, as before. A robot
    already deeper in than `zone_turn_depth` (0.09 m) turns toward its route: restricted there,
    it dithered (office 11 of offset 3)."""
    grid = _walled(current_grid(free))
    angle = CFG.rotate_speed * CFG.delta
    zoned = with_zones(grid, torch.tensor([[-0.3, -0.5]]), torch.tensor([0.55]), footprint=OFFSETS)
    now, left, right = zone_turn_depths(zoned, CFG.footprint_offsets, angle)
    assert now == pytest.approx(0.55 - math.hypot(0.1, 0.5), abs=1e-5)  # the rear disc, 0.04 m in
    assert left > CFG.zone_turn_depth >= now > right
    plan = planner().plan(zoned, (-3.0, 1.0))
    assert plan.status == PlanStatus.ROTATE and plan.rotate == -1 and "keep-away zone" in plan.message
    assert planner(zone_turn_depth=math.inf).plan(zoned, (-3.0, 1.0)).rotate == 1
    deep = with_zones(grid, torch.tensor([[-0.3, -0.5]]), torch.tensor([0.6]), footprint=OFFSETS)
    assert zone_turn_depths(deep, CFG.footprint_offsets, angle)[0] > CFG.zone_turn_depth
    assert planner().plan(deep, (-3.0, 1.0)).rotate == 1


def test_a_turn_may_take_the_footprint_into_a_zone_by_zone_turn_depth():
    """A robot just outside a zone's remembered edge may turn toward the route although the
    rear disc swings 0.04 m in: within `zone_turn_depth`, the room the zone's margin leaves;
    with no room (0) it turns the other way."""
    grid = _walled(current_grid(free))
    zoned = with_zones(grid, torch.tensor([[-0.3, -0.5]]), torch.tensor([0.48]), footprint=OFFSETS)
    now, left, right = zone_turn_depths(zoned, CFG.footprint_offsets, CFG.rotate_speed * CFG.delta)
    assert right < now < 0 < left <= CFG.zone_turn_depth
    plan = planner().plan(zoned, (-3.0, 1.0))
    assert plan.status == PlanStatus.ROTATE and plan.rotate == 1 and "keep-away zone" in plan.message
    assert planner(zone_turn_depth=0.0).plan(zoned, (-3.0, 1.0)).rotate == -1


def test_a_robot_whose_every_turn_goes_deeper_into_a_zone_turns_the_shallower_way():
    """Zones at the rear right and the front right: either turn swings one end disc past
    `zone_turn_depth`, so the robot turns the way that goes less deep (right, although the
    route lies left); a stop or a back-off here looped (hospital 1 of offset 3)."""
    centres = torch.tensor([[-0.3, -0.5], [0.3, -0.5]])
    zoned = with_zones(_walled(current_grid(free)), centres, torch.tensor([0.55, 0.53]), footprint=OFFSETS)
    now, left, right = zone_turn_depths(zoned, CFG.footprint_offsets, CFG.rotate_speed * CFG.delta)
    assert now <= CFG.zone_turn_depth < right < left
    plan = planner().plan(zoned, (-3.0, 1.0))
    assert plan.status == PlanStatus.ROTATE and plan.rotate == -1


@given(
    st.floats(-2.0, 2.0),
    st.floats(-2.0, 2.0),
    st.floats(0.3, 1.5),
    st.floats(-1.0, 1.0),
    st.floats(-1.0, 1.0),
)
def test_zone_depth_is_the_remembered_radius_minus_the_distance(x, y, r, px, py):
    """`zone_depth` reads the zones as remembered, not as `with_zones` shrank them round the
    robot's own footprint; a second call's zones join the first's."""
    grid = current_grid(free)
    assert zone_depth(grid, torch.tensor([px, py])) == -math.inf
    zoned = with_zones(grid, torch.tensor([[x, y]]), torch.tensor([r]), footprint=OFFSETS)
    d = float(zone_depth(zoned, torch.tensor([px, py])))
    assert d == pytest.approx(r - math.hypot(px - x, py - y), abs=1e-5)
    twice = with_zones(zoned, torch.tensor([[px, py]]), torch.tensor([0.5]), footprint=OFFSETS)
    assert float(zone_depth(twice, torch.tensor([px, py]))) == pytest.approx(max(d, 0.5), abs=1e-5)
    with pytest.raises(ValueError, match="angle"):
        zone_turn_depths(zoned, CFG.footprint_offsets, -0.1)


def test_zone_turn_depth_must_not_be_negative():
    with pytest.raises(ValueError, match="zone_turn_depth"):
        MPCConfig(zone_turn_depth=-0.01)


def test_goal_reached_and_short_final_approach():
    grid = current_grid(free)
    assert planner().plan(grid, (0.1, 0.1)).status == PlanStatus.GOAL_REACHED
    plan = planner().plan(grid, (0.7, 0.2))  # closer than the r_cur window: no window samples
    assert plan.status == PlanStatus.GO and plan.n_window == 0
    assert float(torch.linalg.norm(plan.waypoints[-1] - torch.tensor([0.7, 0.2]))) < 0.25


def test_veto_on_the_current_map_stops():
    # the MPC's own threshold lowered below the map's values, so only the veto can catch it
    grid = current_grid(
        lambda xy: torch.full(xy.shape[:-1], 0.3), cfg=dataclasses.replace(CFG, hard_threshold=0.1)
    )
    plan = planner(hard_threshold=0.1).plan(grid, (6.0, 0.0))
    assert plan.status == PlanStatus.STOP_VETOED and plan.r_cur == pytest.approx(0.3)
    assert plan.selection_reason == StopReason.ALL_VETOED and plan.n_window > 0
    assert WaypointController(CFG).command(plan, torch.zeros(3), 1.0, 0.0, 0.0) == (0.0, 0.0)


def test_trajectory_through_unseen_ground_rotates():
    # nothing in the current view; the pivot saw everything (pivot-only cells are not trusted)
    score_cur = torch.zeros(1, NX, NY)
    no_cov = torch.zeros(NX, NY, dtype=torch.bool)
    grid = build_cost_grid(
        score_cur, no_cov, ACM, CFG, score_pv=torch.ones(1, NX, NY), coverage_pv=torch.ones(NX, NY),
        pose_pv_cur=torch.zeros(1, 3),
    )  # fmt: skip
    plan = planner().plan(grid, (6.0, 0.0))
    assert plan.status == PlanStatus.ROTATE and plan.selection_reason == StopReason.EMPTY_WINDOW


def test_goal_inside_an_obstacle_stops_short_without_entering():
    discs = [(4.0, 0.0, 0.6)]
    res = simulate(discs, (4.0, 0.0), seconds=14.0)
    assert not res.contact and min_clearance(res.poses, discs) > 0.25
    assert PlanStatus.STOP_NO_PROGRESS in res.statuses
    assert PlanStatus.GOAL_REACHED not in res.statuses
    x, y, _ = res.poses[-1]
    assert math.hypot(x - 4.0, y) > 0.6 + 0.25
    # the last few seconds: no progress toward the goal
    d = [math.hypot(p[0] - 4.0, p[1]) for p in res.poses]
    assert min(d[-40:]) > min(d) - 0.05


def test_goal_behind_a_wall_is_never_reached_through_it():
    # a wall across the way at x = 3 (as the map shadows it: unsafe from the wall on)
    wall = lambda xy: torch.where(xy[..., 0] > 3.0, 0.0, 1.0)  # noqa: E731
    res = simulate([], (6.0, 0.0), seconds=25.0, score_fn=wall)
    xs = [p[0] + 0.2 * abs(math.cos(p[2])) for p in res.poses]  # front disc centre
    assert max(xs) < 3.0
    # it ends in front of the wall, turning in place to search or resting, never translating
    assert PlanStatus.STOP_NO_PROGRESS in res.statuses
    last = res.poses[-40:]
    assert max(math.hypot(p[0] - last[0][0], p[1] - last[0][1]) for p in last) < 0.1


def test_plan_bad_goal():
    with pytest.raises(ValueError, match="goal"):
        planner().plan(current_grid(free), [1.0])
    with pytest.raises(ValueError, match="NaN"):
        planner().plan(current_grid(free), (float("nan"), 1.0))
    assert COV.any()


def test_boxed_in_robot_backs_off_over_free_cells_only():
    # an obstacle touching the front of the footprint sweep: no rotation, nothing ahead
    score = torch.ones(1, NX, NY)
    grid = build_cost_grid(score, torch.ones(NX, NY, dtype=torch.bool), ACM, CFG)
    x = CELLS[..., 0]
    front = (x > 0.1) & (x < 3.0)
    grid = dataclasses.replace(grid, blocked=front[None].clone())
    pl = planner()
    plans = [pl.plan(grid, (5.0, 0.0)) for _ in range(CFG.stuck_rotate_after + 3)]
    backs = [p for p in plans if p.status == PlanStatus.BACK_OFF]
    assert backs, [p.status.name for p in plans]
    v, w = WaypointController(CFG).command(backs[0], torch.zeros(3), 0.0, 0.0, 0.0)
    assert v < 0.0 and w == 0.0
    # with the cells behind blocked too, it stays stopped
    pl = planner()
    boxed = dataclasses.replace(grid, blocked=((x > 0.1) | (x < -0.05))[None].clone())
    statuses = [pl.plan(boxed, (5.0, 0.0)).status for _ in range(CFG.stuck_rotate_after + 3)]
    assert PlanStatus.BACK_OFF not in statuses and PlanStatus.GO not in statuses


def test_a_stalled_robot_backs_off_then_turns_the_other_way():
    grid = current_grid(free)
    pl = planner()
    assert pl.plan(grid, (5.0, 0.0)).status == PlanStatus.GO
    # the base refused two Delta of that motion (contact): reverse over free cells
    back = pl.plan(grid, (5.0, 0.0), stalled=2)
    assert back.status == PlanStatus.BACK_OFF
    # still stuck after backing off: turn, the other way from any ongoing rotation
    turn = pl.plan(grid, (5.0, 0.0), stalled=3)
    assert turn.status == PlanStatus.ROTATE and turn.rotate == -1  # no turn before: the right
    assert "stalled: turning the other way" in turn.message
    # that turn refused too: back off again, then turn the other way from it
    assert pl.plan(grid, (5.0, 0.0), stalled=2).status == PlanStatus.BACK_OFF
    again = pl.plan(grid, (5.0, 0.0), stalled=3)
    assert again.status == PlanStatus.ROTATE and again.rotate == 1
    # moving again: back to normal planning
    assert pl.plan(grid, (5.0, 0.0), stalled=0).status == PlanStatus.GO


def test_a_short_move_the_camera_cannot_see_needs_remembered_free_ground():
    """The camera sees nothing nearer than 1 m (someone close ahead occludes it) and a hazard
    lies at 1.0-1.6 m: the best move is short and out of view. Only the route memory vouching
    for the ground under it lets the robot go; otherwise it turns (rule 5)."""
    from recast_policy.planning.planner import RouteTarget

    score = torch.where((CELLS[..., 0] > 1.0) & (CELLS[..., 0] < 1.6), 0.0, 1.0) * COV
    grid = build_cost_grid(score[None], COV & (CELLS[..., 0] >= 1.0), ACM, CFG)
    field = torch.linalg.norm(CELLS - torch.tensor([6.0, 0.0]), dim=-1)

    def route(free: bool) -> RouteTarget:
        def vouch(p: torch.Tensor) -> torch.Tensor:
            return torch.full((len(p),), free, dtype=torch.bool)

        return RouteTarget(field=field, aim=torch.tensor([1.5, 0.0]), distance=6.0, free=vouch)

    for r, want in (
        (None, PlanStatus.ROTATE),
        (route(False), PlanStatus.ROTATE),
        (route(True), PlanStatus.GO),
    ):
        plan = planner(memory_vouch=True).plan(grid, (6.0, 0.0), route=r)
        assert plan.status == want, plan.message
    assert "remembered free ground" in plan.message
    assert float(plan.waypoints[:, 0].max()) < 1.0  # short: it never reaches the window
    assert planner().plan(grid, (6.0, 0.0), route=route(True)).status == PlanStatus.GO  # on by default
    assert planner(memory_vouch=False).plan(grid, (6.0, 0.0), route=route(True)).status == PlanStatus.ROTATE


def test_someone_walking_at_the_robot_suspends_the_turn_toward_the_route():
    from recast_policy.planning.planner import person_closing_in

    grid = current_grid(free)
    goal = (2.0, -3.5)  # 60 degrees right: outside the 45-degree half field of view
    edge = {"fov_margin_deg": 0.0}  # the view rule at the camera's own edge
    assert planner(**edge).plan(grid, goal).status == PlanStatus.ROTATE
    walking_at = torch.tensor([[1.6, 0.0, -1.0, 0.0]])  # (x, y, vx, vy), body frame
    on = dataclasses.replace(CFG, threat_horizon=2.0)
    assert person_closing_in(walking_at, on) and not person_closing_in(walking_at, CFG)  # off by default
    assert not person_closing_in(torch.tensor([[1.6, 0.0, 1.0, 0.0]]), on)  # walking away
    assert not person_closing_in(torch.tensor([[6.0, 0.0, -1.0, 0.0]]), on)  # still far
    assert not person_closing_in(None, on)
    assert planner(**edge).plan(grid, goal, people=walking_at).status == PlanStatus.ROTATE
    plan = planner(threat_horizon=2.0, **edge).plan(grid, goal, people=walking_at)
    assert plan.status == PlanStatus.GO, plan.message
    assert float(plan.waypoints[:, 1].abs().max()) > 0.3  # it evades, off the person's line


def test_a_stalled_rotation_turns_the_other_way_until_the_next_go():
    """A rotation the base refused (a wall beside the robot, where the camera cannot look) is
    not tried again at once: the robot turns the other way, the long way round, until it goes."""
    x = CELLS[..., 0]
    grid = current_grid(free)
    # nothing to back off onto (a wall behind, beyond the rotation sweep)
    grid = dataclasses.replace(grid, blocked=((x < -0.45) & (x > -0.65))[None].clone())
    pl = planner()
    right = (0.0, -5.0)
    first = pl.plan(grid, right)
    assert first.status == PlanStatus.ROTATE and first.rotate == -1
    turn = pl.plan(grid, right, stalled=2)
    assert turn.status == PlanStatus.ROTATE and turn.rotate == 1
    for _ in range(3):  # the route still lies to the right: keep turning left
        p = pl.plan(grid, right)
        assert p.status == PlanStatus.ROTATE and p.rotate == 1, p.message
    assert pl.plan(grid, (5.0, 0.0)).status == PlanStatus.GO
    assert pl.plan(grid, right).rotate == -1  # moving again: the lock is gone


def test_people_close_ahead_make_it_wait_facing_them_instead_of_turning_away():
    """The short-move scene above (nothing the camera sees nearer than 1 m, a hazard at
    1.0-1.6 m): with nobody near it turns to search; with someone close ahead it holds still
    facing them (WAIT) for at most `wait_max_delta` Delta steps, then the search resumes."""
    from recast_policy.planning.planner import people_ahead

    score = torch.where((CELLS[..., 0] > 1.0) & (CELLS[..., 0] < 1.6), 0.0, 1.0) * COV
    grid = build_cost_grid(score[None], COV & (CELLS[..., 0] >= 1.0), ACM, CFG)
    ahead = torch.tensor([[1.8, 0.3, 0.0, 0.0]])  # (x, y, vx, vy), body frame
    behind = torch.tensor([[-1.5, 0.0, 0.0, 0.0]])
    assert people_ahead(ahead, 2.5, 70.0) and not people_ahead(behind, 2.5, 70.0)
    assert not people_ahead(ahead, 1.5, 70.0) and not people_ahead(None, 2.5, 70.0)
    assert planner(**WAITING).plan(grid, (6.0, 0.0)).status == PlanStatus.ROTATE
    assert planner(**WAITING).plan(grid, (6.0, 0.0), people=behind).status == PlanStatus.ROTATE
    assert planner().plan(grid, (6.0, 0.0), people=ahead).status == PlanStatus.ROTATE  # off by default
    pl = planner(wait_max_delta=3, **WAITING)
    statuses = [pl.plan(grid, (6.0, 0.0), people=ahead).status for _ in range(5)]
    assert statuses == [PlanStatus.WAIT] * 3 + [PlanStatus.ROTATE] * 2
    # Someone walking at the waiting robot: it backs off out of their way (over cells the grid
    # does not block), unless that is switched off.
    walking_at = torch.tensor([[1.8, 0.3, -1.0, 0.0]])
    assert people_ahead(walking_at, 2.5, 70.0, closing=0.3) and not people_ahead(
        ahead, 2.5, 70.0, closing=0.3
    )
    plan = planner(**WAITING).plan(grid, (6.0, 0.0), people=walking_at)
    assert plan.status == PlanStatus.BACK_OFF and "people walking at the robot" in plan.message
    assert float(plan.controls[0, 0]) < 0
    no_back = planner(wait_back_off=False, **WAITING)
    assert no_back.plan(grid, (6.0, 0.0), people=walking_at).status == PlanStatus.WAIT
    wait = type(pl.plan(grid, (6.0, 0.0))).stopped(PlanStatus.WAIT, CFG.horizon)
    assert not PlanStatus.WAIT.moves
    v, w = WaypointController(CFG).command(wait, torch.zeros(3), 0.0, 0.5, 0.3)
    assert v == pytest.approx(0.5 - CFG.a_max * CFG.control_dt) and abs(w) < 0.3  # braking


def test_a_robot_that_stood_still_with_a_person_standing_in_its_yield_zone_gives_way():
    """`give_way_after`: a person standing in the yield zone while the robot stands still is
    waiting for it; after that many Delta steps it backs off (over cells the grid does not
    block) for at most `give_way_max` steps, then counts afresh. Someone walking, or no
    yield zone, or the rule off (the default): no give-way."""
    score = torch.where((CELLS[..., 0] > 1.0) & (CELLS[..., 0] < 1.6), 0.0, 1.0) * COV
    grid = build_cost_grid(score[None], COV & (CELLS[..., 0] >= 1.0), ACM, CFG)
    zone = (1.8, 65.0, 0.3)
    standing = torch.tensor([[1.5, 0.2, 0.05, 0.0]])
    pl = planner(give_way_after=2, give_way_max=3)
    plans = [pl.plan(grid, (6.0, 0.0), people=standing, yield_zone=zone) for _ in range(8)]
    statuses = [p.status for p in plans]
    w, b = PlanStatus.WAIT, PlanStatus.BACK_OFF
    assert statuses == [w, w, b, b, b, w, w, b], statuses
    assert "giving way" in plans[2].message and float(plans[2].controls[0, 0]) < 0
    crossing = torch.tensor([[1.5, 0.2, 0.0, 0.8]])  # walking across: not waiting for the robot
    pl = planner(give_way_after=2)
    assert {pl.plan(grid, (6.0, 0.0), people=crossing, yield_zone=zone).status for _ in range(5)} == {w}
    pl = planner(give_way_after=2)
    moving = [pl.plan(grid, (6.0, 0.0), 0.3, people=standing, yield_zone=zone).status for _ in range(5)]
    assert b not in moving  # the robot is moving: it is not the one in the way
    pl = planner(give_way_after=2, **WAITING)
    assert {pl.plan(grid, (6.0, 0.0), people=standing).status for _ in range(5)} == {w}  # no yield
    pl = planner()
    assert {pl.plan(grid, (6.0, 0.0), people=standing, yield_zone=zone).status for _ in range(5)} == {w}
    walled = build_cost_grid(  # nothing free behind the robot: no back-off, it waits
        score[None], COV & (CELLS[..., 0] >= 1.0), ACM, CFG, obstacles_cur=(CELLS[..., 0] < -0.3)[None]
    )
    pl = planner(give_way_after=1)
    assert {pl.plan(walled, (6.0, 0.0), people=standing, yield_zone=zone).status for _ in range(4)} == {w}
    for bad in ({"give_way_after": -1}, {"give_way_max": -1}, {"give_way_speed": 0.0}):
        with pytest.raises(ValueError, match="give_way"):
            MPCConfig(**bad)


def test_without_a_yield_instruction_a_standoff_with_a_standing_person_ends_in_giving_way():
    """`standoff_after`: with no yield zone, a person standing within `standoff_distance` and
    `standoff_deg` ahead of a robot that stands still makes it back off after that many Delta
    steps, for at most `standoff_max`; people beside or beyond the test, or walking, or the
    rule off (the default), do not. A yield zone keeps the give-way rule's own settings."""
    score = torch.where((CELLS[..., 0] > 1.0) & (CELLS[..., 0] < 1.6), 0.0, 1.0) * COV
    grid = build_cost_grid(score[None], COV & (CELLS[..., 0] >= 1.0), ACM, CFG)
    standing = torch.tensor([[1.5, 0.2, 0.05, 0.0]])
    w, b = PlanStatus.WAIT, PlanStatus.BACK_OFF
    pl = planner(standoff_after=2, standoff_max=2, **WAITING)
    plans = [pl.plan(grid, (6.0, 0.0), people=standing) for _ in range(7)]
    assert [p.status for p in plans] == [w, w, b, b, w, w, b], [p.status for p in plans]
    assert "standoff" in plans[2].message and float(plans[2].controls[0, 0]) < 0
    for others in (
        torch.tensor([[2.5, 0.0, 0.0, 0.0]]),  # beyond standoff_distance
        torch.tensor([[0.5, 1.2, 0.0, 0.0]]),  # 67 degrees off the heading
        torch.tensor([[1.5, 0.2, 0.0, 0.8]]),  # walking across
    ):
        pl = planner(standoff_after=2, **WAITING)
        assert b not in {pl.plan(grid, (6.0, 0.0), people=others).status for _ in range(5)}
    pl = planner(standoff_after=2, standoff_deg=80.0, **WAITING)
    wide = [pl.plan(grid, (6.0, 0.0), people=torch.tensor([[0.5, 1.2, 0.0, 0.0]])).status for _ in range(4)]
    assert wide[-1] == b
    pl = planner(**WAITING)
    assert b not in {pl.plan(grid, (6.0, 0.0), people=standing).status for _ in range(6)}  # off
    zone = (1.8, 65.0, 0.3)  # a yield instruction: give_way_after (0, off) rules, not standoff
    pl = planner(standoff_after=1)
    assert b not in {pl.plan(grid, (6.0, 0.0), people=standing, yield_zone=zone).status for _ in range(5)}
    for bad in (
        {"standoff_after": -1},
        {"standoff_max": -1},
        {"standoff_distance": 0.0},
        {"standoff_deg": 0.0},
        {"standoff_deg": 200.0},
    ):
        with pytest.raises(ValueError, match="standoff"):
            MPCConfig(**bad)


def test_a_yield_zone_makes_it_wait_for_the_people_in_it_with_the_wait_rule_off():
    """`plan(yield_zone=)`: in the short-move scene above (the MPC finds nothing to vouch
    for), a person standing inside the yield zone holds the robot facing them (WAIT) instead
    of a search turn that would take them out of view; one walking at it makes it back off;
    nobody in the zone: the search turn as before."""
    score = torch.where((CELLS[..., 0] > 1.0) & (CELLS[..., 0] < 1.6), 0.0, 1.0) * COV
    grid = build_cost_grid(score[None], COV & (CELLS[..., 0] >= 1.0), ACM, CFG)
    zone = (1.8, 65.0, 0.3)
    standing = torch.tensor([[1.5, 0.2, 0.0, 0.0]])
    assert planner().plan(grid, (6.0, 0.0), people=standing).status == PlanStatus.ROTATE
    assert planner().plan(grid, (6.0, 0.0), people=standing, yield_zone=zone).status == PlanStatus.WAIT
    far = torch.tensor([[2.5, 0.2, 0.0, 0.0]])
    assert planner().plan(grid, (6.0, 0.0), people=far, yield_zone=zone).status == PlanStatus.ROTATE
    walking_at = torch.tensor([[1.5, 0.2, -1.0, 0.0]])
    assert planner().plan(grid, (6.0, 0.0), people=walking_at, yield_zone=zone).status == PlanStatus.BACK_OFF
