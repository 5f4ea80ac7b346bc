"""Route memory: recording, routing around what was seen, people not remembered, bad input."""

import math

import numpy as np
import pytest
import torch
from hypothesis import given
from hypothesis import strategies as st
from planning_helpers import ACM, BEV, CELLS, CFG, current_grid, disc_score
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from recast_policy.planning import (
    PlanStatus,
    RouteConfig,
    RouteMemory,
    RouteTarget,
    TrainingFreePlanner,
    depth_ground,
)
from recast_policy.planning.kernel import grid_dijkstra
from recast_policy.planning.route import (
    _NEIGHBOURS,
    BLOCKED,
    FREE,
    LANE_CONFINED,
    LANE_REACH,
    LANE_SKIP,
    UNKNOWN,
    _edge_lengths,
    body_to_world,
    grid_graph,
    lane_penalty,
    world_to_body,
)

SHAPE = (BEV.nx, BEV.ny)


def wall_obs(x0: float, y_lo: float, y_hi: float, thick: float = 0.3):
    """Body-frame observation of a robot at the origin: everything within 8 m seen, a wall
    (x0 <= x < x0 + thick, y_lo <= y <= y_hi) blocked."""
    x, y = CELLS[..., 0], CELLS[..., 1]
    observed = torch.hypot(x, y) < 8.0
    blocked = (x >= x0) & (x < x0 + thick) & (y >= y_lo) & (y <= y_hi)
    return observed, blocked, torch.zeros(SHAPE)


def test_route_goes_around_a_seen_wall():
    mem = RouteMemory(RouteConfig(), BEV)
    observed, blocked, cost = wall_obs(3.0, -2.0, 2.0)
    assert mem.update(np.zeros(3), observed, blocked, cost) > 0
    guide = mem.route(np.zeros(3), np.array([6.0, 0.0]))
    assert guide is not None
    # The path passes the wall's plane beyond one of its ends.
    near = guide.path[np.abs(guide.path[:, 0] - 3.15) < 0.2]
    assert len(near) and np.all(np.abs(near[:, 1]) > 2.0)
    assert guide.distance > 2 * math.hypot(3.0, 2.0) - 0.5  # around, not through
    assert np.allclose(guide.path[-1], [6.0, 0.0]) and np.allclose(guide.path[0], [0.0, 0.0])
    # The aim point lies ~view_distance along the path, off the straight line to the goal.
    assert abs(guide.view_point[1]) > 0.3
    field = guide.body_field(np.zeros(3), BEV)
    assert field.shape == SHAPE and torch.isfinite(field).all()
    # Cost-to-go falls toward the goal: in front of the goal lower than at the robot.
    i = lambda x: int((x - BEV.x_min) / BEV.resolution)  # noqa: E731
    j0 = int((0.0 - BEV.y_min) / BEV.resolution)
    assert float(field[i(5.5), j0]) < float(field[i(0.1), j0])


def test_unknown_space_is_passable_and_a_closed_box_is_not():
    mem = RouteMemory(RouteConfig(), BEV)
    x, y = CELLS[..., 0], CELLS[..., 1]
    observed = torch.ones(SHAPE, dtype=torch.bool)
    ring = (torch.hypot(x - 6.0, y) > 0.8) & (torch.hypot(x - 6.0, y) < 1.3)
    mem.update(np.zeros(3), observed, ring, torch.zeros(SHAPE))
    assert mem.route(np.zeros(3), np.array([6.0, 0.0])) is None  # walled in on every side
    mem.reset()
    small = torch.hypot(x, y) < 1.0  # only the robot's surroundings seen
    mem.update(np.zeros(3), small, torch.zeros(SHAPE, dtype=torch.bool), torch.zeros(SHAPE))
    guide = mem.route(np.zeros(3), np.array([6.0, 0.0]))
    assert guide is not None and guide.distance == pytest.approx(
        6.0 * (1 + RouteConfig().unknown_cost), rel=0.25
    )


def test_a_room_sealed_by_a_stale_block_is_routed_through_its_door():
    # A ring of wall round the goal whose door a missed person blocked in the first frame;
    # the next frames see only the walls. Once the door's block is `stale_after` updates old,
    # the failed route is retried with it as never seen; a fresh block or the map's own
    # (semantic) block is never forgiven.
    x, y = CELLS[..., 0], CELLS[..., 1]
    r = torch.hypot(x - 6.0, y)
    ring = (r > 0.8) & (r < 1.3)
    door = ring & (y.abs() < 0.4) & (x < 6.0)
    everything = torch.hypot(x, y) < 8.0
    no = torch.zeros(SHAPE, dtype=torch.bool)
    goal = np.array([6.0, 0.0])

    def memory(cfg: RouteConfig, later: int, semantic: torch.Tensor | None = None) -> RouteMemory:
        mem = RouteMemory(cfg, BEV)
        mem.update(np.zeros(3), everything, ring, torch.zeros(SHAPE), semantic=semantic)
        for _ in range(later):  # the walls again, the door not
            mem.update(np.zeros(3), ring & ~door, ring & ~door, torch.zeros(SHAPE), semantic=no)
        return mem

    cfg = RouteConfig(stale_after=10)
    guide = memory(cfg, cfg.stale_after).route(np.zeros(3), goal)
    assert guide is not None
    crossing = guide.path[np.abs(np.hypot(guide.path[:, 0] - 6.0, guide.path[:, 1]) - 1.05) < 0.25]
    assert len(crossing) and np.all(np.abs(crossing[:, 1]) < 0.5)  # through the door
    assert memory(cfg, cfg.stale_after - 1).route(np.zeros(3), goal) is None  # not stale yet
    assert memory(RouteConfig(), 50).route(np.zeros(3), goal) is None  # the default: no retry
    assert memory(cfg, 50, semantic=door).route(np.zeros(3), goal) is None  # the map's own block
    with pytest.raises(ValueError, match="stale_after"):
        RouteConfig(stale_after=-1)


def test_a_route_followed_on_from_a_point_along_it():
    mem = RouteMemory(RouteConfig(), BEV)
    observed, blocked, cost = wall_obs(3.0, -2.0, 2.0)
    mem.update(np.zeros(3), observed, blocked, cost)
    guide = mem.route(np.zeros(3), np.array([6.0, 0.0]))
    assert guide is not None
    k = len(guide.path) // 2
    on = guide.seen_from(guide.path[k] + np.array([0.05, 0.0]), 1.5)
    # The view point is the path's point about 1.5 m further along, the distance the field's there.
    at = [j for j in range(k + 1, len(guide.path)) if np.allclose(on.view_point, guide.path[j])]
    assert len(at) == 1
    along = np.linalg.norm(np.diff(guide.path[k : at[0] + 1], axis=0), axis=1).sum()
    assert 1.3 <= along <= 1.9
    assert 0.0 < on.distance < guide.distance and np.array_equal(on.path, guide.path)
    far = guide.seen_from(np.array([-50.0, 0.0]), 1.5)  # off the crop: its edge cell
    assert np.isfinite(far.distance)


def test_people_are_not_remembered_and_newer_observations_win():
    mem = RouteMemory(RouteConfig(), BEV)
    x, y = CELLS[..., 0], CELLS[..., 1]
    observed = torch.hypot(x, y) < 6.0
    person = torch.hypot(x - 3.0, y) < 0.6
    mem.update(np.zeros(3), observed, person, torch.zeros(SHAPE), people=np.array([[3.0, 0.0]]))
    ij = mem.index(np.array([3.0, 0.0]))
    assert mem.state[tuple(ij)] == UNKNOWN  # nothing recorded near a detected person
    assert mem.state[tuple(mem.index(np.array([1.0, 0.0])))] == FREE
    mem.update(np.zeros(3), observed, person, torch.zeros(SHAPE))  # now an obstacle
    assert mem.state[tuple(ij)] == BLOCKED
    mem.update(np.zeros(3), observed, torch.zeros(SHAPE, dtype=torch.bool), torch.zeros(SHAPE))
    assert mem.state[tuple(ij)] == FREE  # it went away


def test_memory_is_anchored_in_the_world_frame():
    """The same world wall seen from two poses lands in the same world cells."""
    mem = RouteMemory(RouteConfig(), BEV)
    observed, blocked, cost = wall_obs(3.0, -1.0, 1.0)
    mem.update(np.zeros(3), observed, blocked, cost)
    first = mem.state == BLOCKED
    mem2 = RouteMemory(RouteConfig(), BEV)
    mem2.update(np.zeros(3), torch.zeros(SHAPE, dtype=torch.bool), blocked, cost)  # anchor at the origin
    # From (1, 0.5) facing +90 degrees the wall at world x = 3 is 2 m to the robot's right.
    x, y = CELLS[..., 0], CELLS[..., 1]
    wx, wy = 1.0 - y, 0.5 + x  # body -> world for yaw = pi/2
    blocked2 = (wx >= 3.0) & (wx < 3.3) & (wy >= -1.0) & (wy <= 1.0)
    mem2.update(np.array([1.0, 0.5, math.pi / 2]), torch.hypot(x, y) < 8.0, blocked2, cost)
    second = mem2.state == BLOCKED
    assert (first & second).sum() >= 0.8 * first.sum()


def test_bad_input_is_named():
    mem = RouteMemory(RouteConfig(), BEV)
    observed, blocked, cost = wall_obs(3.0, -1.0, 1.0)
    with pytest.raises(ValueError, match="pose"):
        mem.update(np.array([np.nan, 0.0, 0.0]), observed, blocked, cost)
    with pytest.raises(ValueError, match="observed"):
        mem.update(np.zeros(3), observed[:10], blocked, cost)
    assert mem.route(np.zeros(3), np.array([5.0, 0.0])) is None  # nothing recorded yet
    mem.update(np.zeros(3), observed, blocked, cost)
    assert mem.route(np.zeros(3), np.array([np.nan, 0.0])) is None
    assert mem.route(np.zeros(3), np.array([1e6, 0.0])) is None  # off the memory's grid
    with pytest.raises(ValueError, match="resolution"):
        RouteConfig(resolution=0.0)
    with pytest.raises(ValueError, match="unknown_cost"):
        RouteConfig(unknown_cost=2.0)


def test_depth_ground_marks_only_seen_ground():
    from planning_helpers import render_depth

    depth = render_depth([(3.0, 0.0, 0.4)])
    ground = depth_ground(depth, ACM, CFG)[0]
    x, y = CELLS[..., 0], CELLS[..., 1]
    assert bool(ground[(torch.hypot(x - 2.0, y) < 0.2)].any())  # in front of the post
    behind = (x > 3.6) & (x < 5.0) & (y.abs() < 0.15)
    assert not bool(ground[behind].any())  # its shadow is not observation
    assert not bool(ground[x < 0].any())


def test_the_planner_follows_the_route_through_a_gap():
    """A wall across the view with a gap on the left, the goal straight behind it: on the
    straight-line distance the MPC has no progress to make; on the route's field it heads
    for the gap."""
    discs = [(3.0, y, 0.2) for y in np.arange(-4.0, 1.01, 0.25)]
    score = lambda xy: disc_score(xy, discs)  # noqa: E731
    grid = current_grid(score)
    mem = RouteMemory(RouteConfig(), BEV)
    observed = grid.coverage_cur[0]
    mem.update(np.zeros(3), observed, grid.blocked[0] & observed, 1.0 - grid.score_cur[0])
    guide = mem.route(np.zeros(3), np.array([6.0, 0.0]))
    assert guide is not None
    route = RouteTarget(
        field=guide.body_field(np.zeros(3), BEV),
        aim=torch.as_tensor(guide.to_body(guide.view_point, np.zeros(3)), dtype=torch.float32),
        distance=guide.distance,
    )
    plan = TrainingFreePlanner(CFG, ACM).plan(grid, (6.0, 0.0), route=route)
    assert plan.status == PlanStatus.GO
    assert float(plan.waypoints[-1, 1]) > 0.8  # toward the gap on the left


def test_semantic_layer_recalls_only_what_the_map_blocked():
    mem = RouteMemory(RouteConfig(), BEV)
    x, y = CELLS[..., 0], CELLS[..., 1]
    observed = torch.hypot(x, y) < 6.0
    wall = (x > 3.0) & (x < 3.3)  # a depth obstacle
    zone = torch.hypot(x - 2.0, y - 2.0) < 0.6  # a keep-away zone on the map
    mem.update(np.zeros(3), observed, wall | zone, torch.zeros(SHAPE), semantic=zone)
    state, _ = mem.body_layers(np.zeros(3), semantic_only=True)
    i = lambda v: int((v - BEV.x_min) / BEV.resolution)  # noqa: E731
    j = lambda v: int((v - BEV.y_min) / BEV.resolution)  # noqa: E731
    assert state[i(2.0), j(2.0)] == BLOCKED and state[i(3.15), j(0.0)] == UNKNOWN
    assert state[i(1.0), j(0.0)] == UNKNOWN  # free ground is not recalled in this mode
    full, _ = mem.body_layers(np.zeros(3))
    assert full[i(3.15), j(0.0)] == BLOCKED and full[i(1.0), j(0.0)] == FREE


def test_navigator_config_names_a_bad_memory_mode():
    from recast_policy.runtime.navigator import NavigatorConfig

    with pytest.raises(ValueError, match="memory_in_grid"):
        NavigatorConfig(memory_in_grid="sometimes")
    with pytest.raises(ValueError, match="memory_near_radius"):
        NavigatorConfig(memory_in_grid="near", memory_near_radius=-0.5)
    with pytest.raises(ValueError, match="memory_clear_score"):
        NavigatorConfig(memory_in_grid="clear", memory_clear_score=2.0)
    with pytest.raises(ValueError, match="memory_stall_hold"):
        NavigatorConfig(memory_in_grid="stall", memory_stall_hold=0)
    for mode in ("off", "semantic", "blocked", "near", "clear", "all", "stall"):
        assert NavigatorConfig(memory_in_grid=mode).memory_in_grid == mode


def test_cell_lookups_before_any_update_name_the_misuse():
    mem = RouteMemory(RouteConfig(), BEV)
    with pytest.raises(RuntimeError, match=r"RouteMemory\.index called before the first update"):
        mem.index(np.zeros(2))
    with pytest.raises(RuntimeError, match=r"RouteMemory\.centre called before the first update"):
        mem.centre(np.zeros(2, np.int64))


def test_free_at_answers_in_the_body_frame_of_any_pose():
    mem = RouteMemory(RouteConfig(), BEV)
    assert not mem.free_at(np.array([[1.0, 0.0]]), np.zeros(3)).any()  # nothing seen yet
    observed, blocked, cost = wall_obs(3.0, -1.0, 1.0)
    mem.update(np.zeros(3), observed, blocked, cost)
    pts = np.array([[1.0, 0.0], [3.15, 0.0], [20.0, 0.0]])  # free, the wall, never seen
    assert mem.free_at(pts, np.zeros(3)).tolist() == [True, False, False]
    # The same world points seen from (1, 0) facing +90 degrees: world (x, y) = (1 - by, bx).
    turned = np.array([[0.0, 0.0], [0.0, -2.15], [0.0, -19.0]])
    assert mem.free_at(turned, np.array([1.0, 0.0, math.pi / 2])).tolist() == [True, False, False]


def test_the_clearance_cost_centres_the_route_in_a_door():
    """A wall with a 1.6 m door (y in 0.2..1.8) and the goal beyond it to the upper side: the
    shortest route cuts round the door's upper jamb; with the clearance cost it passes nearer
    the door's centre, and it still goes through the door."""
    x, y = CELLS[..., 0], CELLS[..., 1]
    observed = torch.hypot(x, y) < 8.0
    wall = (x >= 3.0) & (x < 3.3) & ((y < 0.2) | (y > 1.8)) & (y.abs() < 5.0)

    def crossing(cfg: RouteConfig) -> float:
        mem = RouteMemory(cfg, BEV)
        mem.update(np.zeros(3), observed, wall, torch.zeros(SHAPE))
        guide = mem.route(np.zeros(3), np.array([6.0, 4.0]))
        assert guide is not None
        near = guide.path[np.abs(guide.path[:, 0] - 3.15) < 0.15]
        assert len(near) and np.all((near[:, 1] > 0.2) & (near[:, 1] < 1.8))  # through the door
        return float(near[:, 1].mean())

    tight, centred = crossing(RouteConfig(clearance=0.0)), crossing(RouteConfig())
    assert abs(centred - 1.0) < abs(tight - 1.0) - 0.2, (tight, centred)
    with pytest.raises(ValueError, match="clearance"):
        RouteConfig(clearance=-1.0)


@given(st.integers(1, 12), st.integers(2, 12), st.floats(0.0, 1.0), st.integers(0, 2**31 - 1))
def test_the_route_graph_is_the_canonical_csr_of_its_edge_list(h, w, p_blocked, seed):
    # grid_graph builds the CSR arrays directly; they must be exactly those of the edge list
    # through COO (which sorts and sums duplicates), so Dijkstra sees the very same graph.
    rng = np.random.default_rng(seed)
    passable = rng.random((h, w)) >= p_blocked
    weight = 1.0 + rng.random((h, w))
    idx = np.arange(h * w).reshape(h, w)
    rows, cols, wts = [], [], []
    for di, dj in _NEIGHBOURS:
        a = (slice(0, h - di), slice(max(0, -dj), w - max(0, dj)))
        b = (slice(di, h), slice(max(0, dj), w + min(0, dj)))
        both = passable[a] & passable[b]
        rows.append(idx[a][both])
        cols.append(idx[b][both])
        wts.append(math.hypot(di, dj) * 0.2 * 0.5 * (weight[a][both] + weight[b][both]))
    ref = csr_matrix(
        (np.concatenate(wts), (np.concatenate(rows), np.concatenate(cols))), shape=(h * w, h * w)
    )
    got = grid_graph(passable, weight, 0.2)
    assert np.array_equal(got.indptr, ref.indptr) and np.array_equal(got.indices, ref.indices)
    assert np.array_equal(got.data, ref.data) and got.has_sorted_indices
    assert (got.indptr.dtype, got.indices.dtype) == (ref.indptr.dtype, ref.indices.dtype)


def test_the_route_graph_refuses_a_one_column_window():
    with pytest.raises(ValueError, match="2 cells wide"):
        grid_graph(np.ones((3, 1), bool), np.ones((3, 1)), 0.2)


@given(st.integers(2, 14), st.integers(2, 14), st.floats(0.0, 0.6), st.integers(0, 2**31 - 1), st.booleans())
def test_the_compiled_dijkstra_equals_scipy_on_the_route_graph(h, w, p_blocked, seed, ties):
    # The route searches grid_graph's graph without building it (kernel.grid_dijkstra): the
    # same distances as scipy's dijkstra on it, bit for bit, and predecessors that are
    # shortest-path predecessors (exact ties, as with uniform weights, may pick another one).
    rng = np.random.default_rng(seed)
    passable = rng.random((h, w)) >= p_blocked
    weight = np.full((h, w), 1.5) if ties else 1.0 + rng.random((h, w))
    src = int(rng.integers(h * w))
    passable.reshape(-1)[src] = True
    graph = grid_graph(passable, weight, 0.2)
    ref_dist = dijkstra(graph, directed=False, indices=src)
    dist, pred = grid_dijkstra(passable, weight, _edge_lengths(0.2), src)
    assert np.array_equal(dist, ref_dist)
    sym = graph + graph.T
    for v in np.flatnonzero(np.isfinite(dist)):
        if v == src:
            assert pred[v] == -9999
        else:
            assert dist[v] == dist[pred[v]] + sym[pred[v], v]
    assert np.all(pred[~np.isfinite(dist)] == -9999)


@pytest.mark.parametrize("hole_free", [0.0, 2.2])
def test_a_persons_map_hole_is_remembered_as_ground_only_when_asked(hole_free):
    # a person at (3, 0): depth hits within 0.6 m, the map's yield hole out to 2 m, a wall
    # (depth) at x = 4.5 and a forbidden patch (map) at (2, 3), 3.6 m from the person
    mem = RouteMemory(RouteConfig(person_hole_free=hole_free), BEV)
    x, y = CELLS[..., 0], CELLS[..., 1]
    observed = torch.hypot(x, y) < 6.0
    hole = torch.hypot(x - 3.0, y) < 2.0
    patch = torch.hypot(x - 2.0, y - 3.0) < 0.5
    wall = (x > 4.5) & (x < 4.8)
    semantic = hole | patch  # the wall's cells too, as the inflated ground round a wall can be
    people = np.array([[3.0, 0.0]])
    mem.update(np.zeros(3), observed, semantic | wall, torch.zeros(SHAPE), people, semantic, obstacles=wall)
    ring = mem.state[tuple(mem.index(np.array([1.5, 0.0])))]  # 1.5 m from the person
    assert ring == (FREE if hole_free > 0 else BLOCKED)
    assert mem.state[tuple(mem.index(np.array([3.0, 0.0])))] == UNKNOWN  # within person_clearance
    assert mem.state[tuple(mem.index(np.array([4.65, 0.0])))] == BLOCKED  # depth: always kept
    assert mem.state[tuple(mem.index(np.array([2.0, 3.0])))] == BLOCKED  # map block beyond the radius
    with pytest.raises(ValueError, match="person_hole_free"):
        RouteConfig(person_hole_free=-1.0)


def test_the_unseen_ring_counts_what_a_wall_hid_by_bearing():
    """A member seen at (4, 0) with everything within 8 m observed except the cells beyond a
    wall (y > 1, x > 2): the ring round the member is unseen only on its +y side, and the
    bearing bins there hold every unseen cell; an empty memory has seen nothing."""
    mem = RouteMemory(RouteConfig(), BEV)
    member = np.array([4.0, 0.0])
    assert mem.unseen_ring(member, 1.4, 3.0).sum() == 0  # nothing recorded: no grid yet
    x, y = CELLS[..., 0], CELLS[..., 1]
    observed = (torch.hypot(x, y) < 8.0) & ~((y > 1.0) & (x > 2.0))
    mem.update(np.zeros(3), observed, torch.zeros(SHAPE, dtype=torch.bool), torch.zeros(SHAPE))
    counts = mem.unseen_ring(member, 1.4, 3.0, bins=12)
    assert counts.shape == (12,) and counts.sum() > 20
    # Unseen cells lie at y > 1 - 0.2 (cells straddling the edge): bearings in (0, 180) degrees.
    assert counts[6:].sum() == 0 and counts[1:5].sum() > 0.8 * counts.sum()
    assert int(np.argmax(counts + np.roll(counts, 1) + np.roll(counts, -1))) in (2, 3)  # about +y
    # The same ring seen from a pose turned 90 degrees: counts are in the world frame.
    mem.update(
        np.array([0.0, 0.0, math.pi / 2]), observed, torch.zeros(SHAPE, dtype=torch.bool), torch.zeros(SHAPE)
    )
    assert mem.unseen_ring(member, 1.4, 3.0, bins=12)[1:5].sum() < counts[1:5].sum()
    for bad in ((3.0, 1.4), (-1.0, 2.0)):
        with pytest.raises(ValueError, match="r_lo < r_hi"):
            mem.unseen_ring(member, *bad)
    with pytest.raises(ValueError, match="bins"):
        mem.unseen_ring(member, 1.4, 3.0, bins=0)
    with pytest.raises(ValueError, match="finite"):
        mem.unseen_ring(np.array([np.nan, 0.0]), 1.4, 3.0)


@given(
    st.floats(-50, 50), st.floats(-50, 50), st.floats(-math.pi, math.pi),
    st.lists(st.tuples(st.floats(-20, 20), st.floats(-20, 20)), min_size=1, max_size=6),
)  # fmt: skip
def test_world_to_body_inverts_body_to_world(x, y, yaw, pts):
    pose = np.array([x, y, yaw])
    body = np.array(pts, float)
    assert world_to_body(pose, body_to_world(pose, body)) == pytest.approx(body, abs=1e-9)
    # A point straight ahead of the robot, 2 m on along its heading, is (2, 0) in its frame.
    ahead = np.array([[x + 2 * math.cos(yaw), y + 2 * math.sin(yaw)]])
    assert world_to_body(pose, ahead) == pytest.approx(np.array([[2.0, 0.0]]), abs=1e-9)


def corridor_obs(half_width: float, length: float = 12.0):
    """Body-frame observation of a robot at the origin: a corridor along x, walls at
    |y| = half_width (0.3 m thick), everything within 8 m seen."""
    x, y = CELLS[..., 0], CELLS[..., 1]
    observed = torch.hypot(x, y) < 8.0
    blocked = ((y.abs() >= half_width) & (y.abs() < half_width + 0.3)) | (x < -1.0) & (y.abs() < half_width)
    return observed, blocked & (x < length), torch.zeros(SHAPE)


def test_the_lane_keeps_the_route_right_of_a_corridors_middle():
    """Eq.-free named addition (`RouteConfig.lane_offset`): in a 2.8 m corridor the route from
    the middle to a goal 7 m ahead on the middle runs `lane_offset` to the right (y < 0 when
    heading +x) between its ends; without it, down the middle. Heading -x, it keeps to +y."""
    observed, blocked, cost = corridor_obs(1.4)

    def side(cfg: RouteConfig, goal: tuple[float, float], start: tuple[float, float, float]) -> float:
        mem = RouteMemory(cfg, BEV)
        mem.update(np.zeros(3), observed, blocked, cost)
        guide = mem.route(np.array(start), np.array(goal))
        assert guide is not None and np.allclose(guide.path[-1], goal)
        mid = guide.path[np.abs(guide.path[:, 0] - (start[0] + goal[0]) / 2) < 1.5]
        return float(mid[:, 1].mean())

    assert abs(side(RouteConfig(), (7.0, 0.0), (0.0, 0.0, 0.0))) < 0.15
    right = side(RouteConfig(lane_offset=0.7), (7.0, 0.0), (0.0, 0.0, 0.0))
    assert -0.95 < right < -0.45, right  # one 0.2 m cell either way: the middle is no cell centre
    back = side(RouteConfig(lane_offset=0.7), (0.0, 0.0), (7.0, 0.0, math.pi))
    assert 0.45 < back < 0.95, back
    with pytest.raises(ValueError, match="lane_offset"):
        RouteConfig(lane_offset=-0.5)
    with pytest.raises(ValueError, match="lane_cost"):
        RouteConfig(lane_cost=float("nan"))


def test_the_lane_sets_nothing_in_open_space():
    """No walls within `LANE_CONFINED`: the lane route is the plain route."""
    x, y = CELLS[..., 0], CELLS[..., 1]
    observed = torch.hypot(x, y) < 8.0
    blocked = torch.zeros(SHAPE, dtype=torch.bool)
    paths = []
    for off in (0.0, 0.7):
        mem = RouteMemory(RouteConfig(lane_offset=off), BEV)
        mem.update(np.zeros(3), observed, blocked, torch.zeros(SHAPE))
        guide = mem.route(np.zeros(3), np.array([6.0, 1.0]))
        assert guide is not None
        paths.append(guide.path)
    assert paths[0].shape == paths[1].shape and np.allclose(paths[0], paths[1])


@given(
    st.integers(8, 30),
    st.integers(4, 14),
    st.floats(0.05, 1.5),
    st.sampled_from([0.1, 0.2]),
    st.booleans(),
)
def test_lane_penalty_is_a_bounded_ramp_right_of_the_path(length, half, offset, res, reverse):
    """`lane_penalty` on a corridor of rows (walls at columns 0 and 2 * half), the path down
    its middle column: in [0, 1]; 0 on walls, beyond `LANE_CONFINED` of a wall, and where the
    nearest path point is within `LANE_SKIP` of an end; elsewhere clip((offset - s) / offset)
    with s the distance right of the path (travelled +rows: lower columns are to the right)."""
    w = 2 * half + 1
    free = np.ones((length * 4, w), bool)
    free[:, 0] = free[:, -1] = False
    rows = np.arange(free.shape[0])[::-1] if reverse else np.arange(free.shape[0])
    ref = np.stack([rows, np.full(len(rows), half)], 1)
    p = lane_penalty(free, ref, res, offset)
    assert p.shape == free.shape and (p >= 0).all() and (p <= 1).all()
    assert (p[~free] == 0).all()
    cols = np.arange(w)
    s = (half - cols) * res * (-1.0 if reverse else 1.0)  # metres right of the path
    d_wall = np.minimum(cols, w - 1 - cols) * res
    arc = np.arange(free.shape[0]) * res
    arc = arc[::-1] if reverse else arc
    total = (free.shape[0] - 1) * res
    for i in range(free.shape[0]):
        want = np.clip((offset - s) / offset, 0.0, 1.0)
        want[(d_wall > LANE_CONFINED) | ~free[i] | (np.abs(half - cols) * res > LANE_REACH)] = 0.0
        if LANE_SKIP + 1e-6 < arc[i] < total - LANE_SKIP - 1e-6:  # its own path point sets its lane
            assert np.allclose(p[i], want), (i, p[i], want)
        else:  # the nearest kept point's lane (the same ramp across), or none beyond the reach
            assert (np.isclose(p[i], want) | (p[i] == 0)).all(), (i, p[i], want)
    assert (lane_penalty(free, ref, res, 0.0) == 0).all()
    assert (lane_penalty(free, ref[:1], res, offset) == 0).all()
