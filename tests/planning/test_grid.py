import dataclasses
import math

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from planning_helpers import ACM, BEV, CELLS, CFG, COV, render_depth

from recast_policy.acmap import bev_cell_centres, bev_lookup
from recast_policy.acmap.camera import lift_depth, pixel_centres
from recast_policy.geometry import se2_apply, se2_inverse
from recast_policy.planning import (
    GridSource,
    build_cost_grid,
    carry_pivot,
    depth_ground,
    depth_obstacles,
    dilate,
    escapable_near,
    lift_depth_strided,
    merge_maps,
    person_cells,
    person_points,
    select_memory,
    transport_grid,
    with_zones,
)
from recast_policy.planning.grid import _mark_cells

NX, NY = BEV.nx, BEV.ny


def random_grid(seed: int, c: int = 1) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    return torch.rand(1, c, NX, NY, generator=g)


@given(st.integers(0, 10_000))
def test_identity_motion_leaves_the_grid_unchanged(seed):
    values = random_grid(seed, 2)
    out = transport_grid(values, torch.zeros(1, 3), BEV)
    assert torch.equal(out, values)


@given(st.integers(-60, 60), st.integers(-60, 60))
def test_translation_shifts_by_whole_cells(kx, ky):
    values = random_grid(kx * 1000 + ky) + 1.0  # > 0, so a 0 means "off the source grid"
    pose = torch.tensor([[kx * BEV.resolution, ky * BEV.resolution, 0.0]])
    out = transport_grid(values, pose, BEV)[0, 0]
    src = values[0, 0]
    # dst cell (i, j) is src cell (i + kx, j + ky)
    i0, i1 = max(0, -kx), min(NX, NX - kx)
    j0, j1 = max(0, -ky), min(NY, NY - ky)
    assert torch.equal(out[i0:i1, j0:j1], src[i0 + kx : i1 + kx, j0 + ky : j1 + ky])
    outside = torch.ones(NX, NY, dtype=torch.bool)
    outside[i0:i1, j0:j1] = False
    assert float(out[outside].abs().max() if outside.any() else 0.0) == 0.0


@given(
    st.floats(-2.0, 2.0),
    st.floats(-2.0, 2.0),
    st.floats(-math.pi, math.pi),
    st.floats(1.0, 6.0),
    st.floats(-3.0, 3.0),
)
def test_a_marked_place_stays_where_it_is_in_the_world(x, y, th, px, py):
    """A cell marked in frame src shows up in dst at the same world point, within a cell."""
    src = torch.zeros(1, 1, NX, NY)
    i = int((px - BEV.x_min) / BEV.resolution)
    j = int((py - BEV.y_min) / BEV.resolution)
    src[0, 0, i - 2 : i + 3, j - 2 : j + 3] = 1.0  # a 5x5 blob around (px, py)
    pose = torch.tensor([[x, y, th]])  # dst pose in src
    out = transport_grid(src, pose, BEV)[0, 0]
    p_dst = se2_apply(se2_inverse(pose[0]), torch.tensor([[px, py]]))[0]
    inside = BEV.x_min + 0.2 < p_dst[0] < BEV.x_max - 0.2 and BEV.y_min + 0.2 < p_dst[1] < BEV.y_max - 0.2
    if inside:
        vals, _ = bev_lookup(out[None], torch.ones(NX, NY, dtype=torch.bool), p_dst[None, None], BEV)
        assert float(vals) == 1.0
    if out.sum() > 0:  # every marked dst cell maps back near the blob
        marked = CELLS[out > 0.5]
        back = se2_apply(pose[0], marked)
        # blob half-extent (2.5 cells, +1 for the index rounding) plus half a cell of resampling
        assert float(torch.linalg.norm(back - torch.tensor([px, py]), dim=-1).max()) < 0.28


@given(st.integers(0, 1000), st.floats(0.0, 0.3), st.floats(-0.3, 0.3))
def test_merge_overwrites_inside_current_coverage(seed, dx, dth):
    g = torch.Generator().manual_seed(seed)
    score_pv = torch.rand(1, NX, NY, generator=g) * ACM.gamma
    cov_pv = torch.rand(NX, NY, generator=g) > 0.3
    score_cur = torch.rand(1, NX, NY, generator=g)
    cov_cur = torch.rand(1, NX, NY, generator=g) > 0.5
    carried, valid, _ = carry_pivot(score_pv, cov_pv, torch.tensor([[dx, 0.0, dth]]), BEV)
    score, source = merge_maps(carried, valid, score_cur, cov_cur)
    assert torch.equal(score[cov_cur], score_cur[cov_cur])
    assert bool((source[cov_cur] == GridSource.CURRENT).all())
    pv_only = valid & ~cov_cur
    assert torch.equal(score[pv_only], carried[pv_only])
    assert bool((source[pv_only] == GridSource.PIVOT).all())
    none = ~valid & ~cov_cur
    assert bool((source[none] == GridSource.UNKNOWN).all()) and float(score[none].abs().sum()) == 0.0
    assert float(score.max()) <= ACM.gamma


def test_the_carried_preference_counts_once_on_every_cell():
    """The pivot's preference multiplies the current map's cells (whose M^T M^C lack it); the
    pivot-only cells hold it already in M_score,pv and keep their value."""
    score_cur = torch.full((1, NX, NY), 0.9) * COV
    score_pv = torch.full((1, NX, NY), 0.5)  # M_score,pv, the 0.5 preference already inside
    pref = torch.full((1, NX, NY), 0.5)
    grid = build_cost_grid(
        score_cur,
        COV,
        ACM,
        CFG,
        score_pv=score_pv,
        coverage_pv=torch.ones(NX, NY),
        pose_pv_cur=torch.zeros(1, 3),
        preference_pv=pref,
    )
    cur = grid.source[0] == GridSource.CURRENT
    pv = grid.source[0] == GridSource.PIVOT
    assert bool(cur.any()) and bool(pv.any())
    assert torch.allclose(grid.score[0][cur], torch.tensor(0.45))
    assert torch.allclose(grid.score[0][pv], torch.tensor(0.5))


def test_carried_pivot_is_invalid_where_it_left_the_grid():
    score_pv = torch.full((1, NX, NY), 1.2)
    _, valid, _ = carry_pivot(
        score_pv, torch.ones(NX, NY, dtype=torch.bool), torch.tensor([[3.0, 0.0, 0.0]]), BEV
    )
    # the robot moved 3 m forward: the last 3 m of the grid ahead were never in the pivot grid
    ahead = CELLS[..., 0] > BEV.x_max - 3.0 + 1e-3
    assert not bool(valid[0][ahead].any()) and bool(valid[0][~ahead].all())


def test_cost_grid_thresholds_and_depth_override():
    tau = ACM.selection.tau
    score_cur = torch.where(CELLS[..., 0] < 4.0, 0.3, 0.9)[None] * COV  # 0.3 < tau near, fine far
    score_pv = torch.full((1, NX, NY), 0.2)  # a weak heading preference, above the pivot floor
    zero = torch.zeros(1, 3)
    grid = build_cost_grid(
        score_cur, COV, ACM, CFG, score_pv=score_pv, coverage_pv=torch.ones(NX, NY), pose_pv_cur=zero
    )
    cur = grid.source[0] == GridSource.CURRENT
    assert bool(grid.blocked[0][cur & (grid.score[0] < tau)].all())
    assert not bool(grid.blocked[0][cur & (grid.score[0] >= tau)].any())
    pv = grid.source[0] == GridSource.PIVOT
    assert bool(pv.any()) and not bool(grid.blocked[0][pv].any())  # 0.2 is a preference, not a hazard
    assert float(grid.cell_cost(0.5)[0][pv].mean()) == pytest.approx(1 - 0.2 / ACM.gamma)

    # depth obstacles: the current ones always block; the pivot's only outside the current coverage
    obst = torch.zeros(1, NX, NY, dtype=torch.bool)
    obst[0, 200, 100] = True  # inside the current coverage (x = 8.05, y = 0.05)
    obst[0, 10, 100] = True  # behind the robot: only the pivot can know
    grid = build_cost_grid(
        torch.ones(1, NX, NY) * COV, COV, ACM, CFG, score_pv=torch.ones(1, NX, NY),
        coverage_pv=torch.ones(NX, NY), pose_pv_cur=zero, obstacles_pv=obst,
    )  # fmt: skip
    assert bool(grid.blocked[0, 10, 100]) and not bool(grid.blocked[0, 200, 100])
    grid = build_cost_grid(torch.ones(1, NX, NY) * COV, COV, ACM, CFG, obstacles_cur=obst)
    assert bool(grid.blocked[0, 200, 100]) and float(grid.score[0, 200, 100]) == 0.0
    unknown = ~grid.known[0]
    assert float(grid.cell_cost(0.5)[0][unknown & ~grid.blocked[0]].unique()) == 0.5


def test_the_margin_rings_map_blocked_cells_and_not_depth_obstacles():
    cfg = dataclasses.replace(CFG, semantic_margin=0.1)
    score = torch.ones(1, NX, NY) * COV
    score[0, 100:110, 60:70] = 0.0  # a forbidden patch, within the current coverage
    obst = torch.zeros(1, NX, NY, dtype=torch.bool)
    obst[0, 140, 100] = True  # a depth obstacle
    grid = build_cost_grid(score, COV, ACM, cfg, obstacles_cur=obst)
    assert grid.margin is not None
    m, blocked = grid.margin[0], grid.blocked[0]
    assert not bool((m & blocked).any())
    r = 0.1 / BEV.resolution
    want = dilate((score < ACM.selection.tau) & COV.bool(), r)[0] & ~blocked
    assert torch.equal(m, want)
    assert bool(m[99, 65]) and bool(m[98, 65]) and not bool(m[97, 65])  # two 5 cm cells wide
    assert not bool(m[141, 100]) and not bool(m[139, 100])  # depth obstacles get no margin
    assert build_cost_grid(score, COV, ACM, CFG).margin is None  # off by default
    # Blocked cells the caller excludes (the ground round detected objects) earn no margin.
    exclude = torch.zeros(NX, NY, dtype=torch.bool)
    exclude[95:115, 55:75] = True
    grid = build_cost_grid(score, COV, ACM, cfg, obstacles_cur=obst, margin_exclude=exclude)
    assert not bool(grid.margin.any())
    with pytest.raises(ValueError, match="margin_exclude"):
        build_cost_grid(score, COV, ACM, cfg, margin_exclude=torch.zeros(3, 3, dtype=torch.bool))


def test_a_gap_boost_reopens_cells_the_current_map_blocks_and_nothing_it_zeroes():
    """`build_cost_grid(unblock=)`: a current cell is blocked when score * boost < tau, so a
    corridor's M^P reopens a halo's cells near tau; a zeroed cell (a hole, forbidden ground)
    and a depth obstacle stay blocked, the score itself is unchanged, and cells outside the
    corridor (boost 1) block as without it."""
    tau = ACM.selection.tau
    score = torch.ones(1, NX, NY) * COV
    score[0, 100:110, 95:105] = 0.3  # a halo near tau: 0.3 * 1.3 = 0.39 >= tau
    score[0, 130:140, 95:105] = 0.3  # the same outside the corridor
    score[0, 104, 100] = 0.0  # a hole inside the corridor
    obst = torch.zeros(1, NX, NY, dtype=torch.bool)
    obst[0, 106, 100] = True
    boost = torch.ones(1, NX, NY)
    boost[0, 95:115, 90:110] = ACM.gamma
    plain = build_cost_grid(score, COV, ACM, CFG, obstacles_cur=obst)
    grid = build_cost_grid(score, COV, ACM, CFG, obstacles_cur=obst, unblock=boost)
    assert 0.3 < tau <= 0.3 * ACM.gamma
    assert bool(plain.blocked[0, 100:110, 95:105].all())
    assert not bool(grid.blocked[0, 100, 95]) and not bool(grid.blocked[0, 109, 104])
    assert bool(grid.blocked[0, 104, 100]) and bool(grid.blocked[0, 106, 100])
    assert torch.equal(grid.blocked[0, 130:140], plain.blocked[0, 130:140])
    assert torch.equal(grid.score, plain.score)
    ones = build_cost_grid(score, COV, ACM, CFG, obstacles_cur=obst, unblock=torch.ones(1, NX, NY))
    assert torch.equal(ones.blocked, plain.blocked)
    with pytest.raises(ValueError, match="unblock is a gap boost"):
        build_cost_grid(score, COV, ACM, CFG, unblock=torch.full((1, NX, NY), 0.5))
    with pytest.raises(ValueError, match="unblock"):
        build_cost_grid(score, COV, ACM, CFG, unblock=torch.ones(NX, NY))
    with pytest.raises(ValueError, match="NaN"):
        build_cost_grid(score, COV, ACM, CFG, unblock=torch.full((1, NX, NY), float("nan")))


def test_cost_grid_bad_inputs():
    good = torch.ones(1, NX, NY)
    with pytest.raises(ValueError, match="together"):
        build_cost_grid(good, COV, ACM, CFG, score_pv=good)
    with pytest.raises(ValueError, match="score_cur"):
        build_cost_grid(torch.ones(NX, NY), COV, ACM, CFG)
    with pytest.raises(ValueError, match="NaN"):
        build_cost_grid(torch.full((1, NX, NY), float("nan")), COV, ACM, CFG)
    with pytest.raises(ValueError, match="coverage_cur"):
        build_cost_grid(good, torch.ones(10, 10, dtype=torch.bool), ACM, CFG)
    with pytest.raises(ValueError, match="pose_src_dst"):
        transport_grid(good[None], torch.zeros(1, 2), BEV)


@given(st.integers(0, 10_000), st.floats(0.0, 7.5))
def test_dilate_matches_brute_force(seed, radius):
    g = torch.Generator().manual_seed(seed)
    mask = torch.rand(1, 40, 30, generator=g) > 0.985
    got = dilate(mask, radius)
    ii, jj = torch.meshgrid(torch.arange(40), torch.arange(30), indexing="ij")
    want = torch.zeros_like(mask)
    for i, j in mask[0].nonzero().tolist():
        want[0] |= (ii - i) ** 2 + (jj - j) ** 2 <= radius**2 + 1e-9
    assert torch.equal(got, want)


def test_depth_obstacles_mark_a_cylinder_and_nothing_on_flat_ground():
    flat = render_depth([])
    assert not bool(depth_obstacles(flat, ACM, CFG).any())
    depth = render_depth([(3.0, 0.5, 0.3)])
    inflate = ACM.robot_half_width + CFG.depth_margin
    hit = depth_obstacles(depth, ACM, CFG)[0]
    marked = CELLS[hit]
    dist = torch.linalg.norm(marked - torch.tensor([3.0, 0.5]), dim=-1)
    # only the visible front face is lifted; dilation reaches r + inflate (+ a cell) at most
    assert float(dist.max()) <= 0.3 + inflate + 0.08
    front = torch.tensor([[3.0 - 0.3 - 0.1, 0.5]])  # just in front of the face: blocked
    assert bool(bev_lookup(hit[None].float(), torch.ones(NX, NY, dtype=torch.bool), front[None], BEV)[0] > 0)
    # the shadowed route also blocks the ground behind the cylinder
    shadow = depth_obstacles(depth, ACM, CFG, shadows=True)[0]
    behind = torch.tensor([[4.5, 0.5 * 4.5 / 3.0]])
    assert bool(
        bev_lookup(shadow[None].float(), torch.ones(NX, NY, dtype=torch.bool), behind[None], BEV)[0] > 0
    )
    assert not bool(
        bev_lookup(hit[None].float(), torch.ones(NX, NY, dtype=torch.bool), behind[None], BEV)[0] > 0
    )


def test_depth_obstacles_ignore_invalid_depth_and_check_shapes():
    depth = render_depth([(3.0, 0.0, 0.3)])
    bad = depth.clone()
    bad[:, :50] = float("nan")
    bad[:, 50:60] = 0.0
    out = depth_obstacles(bad, ACM, CFG)
    assert out.shape == (1, NX, NY) and out.dtype == torch.bool
    with pytest.raises(ValueError, match="depth"):
        depth_obstacles(depth[0], ACM, CFG)
    with pytest.raises(ValueError, match="depth_min_height"):
        dataclasses.replace(CFG, depth_min_height=2.0, depth_max_height=1.0)
    # stride 1 lifts every pixel and finds the same obstacle
    assert bool((depth_obstacles(depth, ACM, dataclasses.replace(CFG, depth_stride=1)) & out).any())


@pytest.mark.parametrize("stride", [1, 2, 3])
def test_the_strided_lift_is_the_full_lift_at_its_pixels_and_feeds_both_layers(stride):
    """`lift_depth_strided` (the control step lifts the current frame once for the obstacle
    layer and the route's ground) gives the AC map core's `lift_depth` points at every
    stride-th pixel, invalid pixels pushed out of range, and either layer built from it is the
    layer built from the depth itself."""
    depth = render_depth([(3.0, 0.5, 0.3), (2.0, -1.0, 0.2)])
    depth[:, :20] = float("nan")
    cfg = dataclasses.replace(CFG, depth_stride=stride)
    pts, rng = lift_depth_strided(depth, ACM, cfg)
    valid = torch.isfinite(depth) & (depth > 0)
    full = lift_depth(torch.where(valid, depth, torch.ones_like(depth)), ACM.camera)[:, ::stride, ::stride]
    ok = valid[:, ::stride, ::stride].reshape(1, -1)
    assert torch.allclose(pts[ok], full.reshape(1, -1, 3)[ok], atol=1e-4)
    assert bool((rng[~ok] > ACM.bev.max_range).all())  # no return: beyond every grid
    lifted = (pts, rng)
    assert torch.equal(depth_obstacles(depth, ACM, cfg, lifted=lifted), depth_obstacles(depth, ACM, cfg))
    assert torch.equal(depth_ground(depth, ACM, cfg, lifted=lifted), depth_ground(depth, ACM, cfg))
    with pytest.raises(ValueError, match="depth"):
        lift_depth_strided(depth[0], ACM, cfg)


@given(st.floats(-3.0, 3.0), st.floats(-3.0, 3.0), st.floats(0.3, 1.5))
def test_zones_block_their_discs_and_never_the_robots_own_disc_centres(x, y, r):
    grid = build_cost_grid(torch.ones(1, NX, NY), torch.ones(NX, NY, dtype=torch.bool), ACM, CFG)
    fp = torch.tensor([[-0.25, 0.0], [0.0, 0.0], [0.25, 0.0]])
    out = with_zones(grid, torch.tensor([[x, y]]), torch.tensor([r]), footprint=fp)
    d = torch.linalg.norm(CELLS - torch.tensor([x, y]), dim=-1)
    eff = min(r, float(torch.linalg.norm(fp - torch.tensor([x, y]), dim=-1).min()) - 0.05)
    assert bool(out.blocked[0][d <= eff - 1e-4].all())
    assert not bool(out.blocked[0][d > eff + 1e-4].any())
    for p in fp:  # the cells under the disc centres stay free
        near = torch.linalg.norm(CELLS - p, dim=-1) < 0.05 - 1e-4
        assert not bool(out.blocked[0][near].any())
    assert float(out.score[0][out.blocked[0]].abs().sum()) == 0.0
    # no zones: the grid is returned as it was
    assert with_zones(grid, torch.zeros(0, 2), torch.zeros(0)) is grid


def test_a_zone_ahead_stops_the_front_disc_at_its_edge():
    """A robot facing a zone 0.3 m beyond its front disc: the zone is not shrunk, so a rollout
    may bring the front disc no nearer than the zone's radius (no creeping in, Delta by Delta)."""
    grid = build_cost_grid(torch.ones(1, NX, NY), torch.ones(NX, NY, dtype=torch.bool), ACM, CFG)
    fp = torch.tensor([[-0.25, 0.0], [0.0, 0.0], [0.25, 0.0]])
    out = with_zones(grid, torch.tensor([[2.55, 0.0]]), torch.tensor([2.0]), footprint=fp)
    x, y = CELLS[..., 0], CELLS[..., 1]
    on_axis = y.abs() < 0.05
    assert bool(out.blocked[0][on_axis & (x > 0.6) & (x < 2.5)].all())
    assert not bool(out.blocked[0][on_axis & (x < 0.5)].any())


def test_zones_bad_inputs():
    grid = build_cost_grid(torch.ones(1, NX, NY), torch.ones(NX, NY, dtype=torch.bool), ACM, CFG)
    with pytest.raises(ValueError, match="disagree"):
        with_zones(grid, torch.zeros(2, 2), torch.zeros(1))
    with pytest.raises(ValueError, match="NaN"):
        with_zones(grid, torch.tensor([[math.nan, 0.0]]), torch.ones(1))


@given(st.integers(0, 10_000), st.floats(0.0, 3.0), st.floats(0.0, 1.0))
def test_memory_selection_only_forgets_cells_and_keeps_what_its_mode_names(seed, radius, threshold):
    g = torch.Generator().manual_seed(seed)
    state = torch.randint(0, 3, (NX, NY), generator=g, dtype=torch.int8)
    score = torch.rand(NX, NY, generator=g)
    dist = torch.linalg.norm(CELLS, dim=-1)
    out = {
        m: select_memory(state, score, m, BEV, near_radius=radius, clear_score=threshold)
        for m in ("all", "blocked", "near", "clear")
    }
    assert torch.equal(out["all"], state)
    for o in out.values():
        assert o.dtype == state.dtype and bool(((o == state) | (o == 0)).all())  # never invents
    assert torch.equal(out["blocked"] == 2, state == 2) and not bool((out["blocked"] == 1).any())
    assert torch.equal(out["near"] == 2, (state == 2) & (dist <= radius))
    assert torch.equal(out["clear"] == 2, state == 2)
    assert torch.equal(out["clear"] == 1, (state == 1) & (score >= threshold))


def test_memory_selection_rejects_bad_modes_and_settings():
    state, score = torch.zeros(NX, NY, dtype=torch.int8), torch.zeros(NX, NY)
    with pytest.raises(ValueError, match="mode must be one of"):
        select_memory(state, score, "semantic", BEV)
    with pytest.raises(ValueError, match="near_radius >= 0"):
        select_memory(state, score, "near", BEV, near_radius=-1.0)
    with pytest.raises(ValueError, match="clear_score in"):
        select_memory(state, score, "clear", BEV, clear_score=1.5)
    with pytest.raises(ValueError, match="state"):
        select_memory(state[:-1], score, "all", BEV)


def _transport_reference(values: torch.Tensor, pose: torch.Tensor, bev) -> torch.Tensor:
    """transport_grid as torch operations (se2_apply, normalisation, grid_sample nearest), for
    one pose (B = 1: this broadcasting of se2_apply does not pair poses with batch entries)."""
    b = values.shape[0]
    cells = bev_cell_centres(bev, torch.float32).reshape(-1, 2)
    pts = se2_apply(pose.to(torch.float32)[:, None, :], cells[None].expand(b, -1, -1))
    gx = (pts[..., 1] - bev.y_min) / (bev.ny * bev.resolution) * 2.0 - 1.0
    gy = (pts[..., 0] - bev.x_min) / (bev.nx * bev.resolution) * 2.0 - 1.0
    grid = torch.stack([gx, gy], dim=-1).view(b, bev.nx, bev.ny, 2)
    return torch.nn.functional.grid_sample(
        values.to(torch.float32), grid, mode="nearest", padding_mode="zeros", align_corners=False
    )


@settings(max_examples=30, deadline=None)
@given(
    st.integers(0, 2**31 - 1),
    st.floats(-6.0, 6.0),
    st.floats(-6.0, 6.0),
    st.floats(-math.pi, math.pi),
    st.sampled_from([0.0, 0.05, 0.025, 0.5 * math.pi]),
)
def test_transport_grid_equals_the_torch_expression_bit_for_bit(seed, x, y, yaw, snap):
    # the compiled transport against se2_apply + grid_sample, on arbitrary and on cell-snapped
    # poses (exact quarter turns and whole-cell shifts put centres on cell borders)
    g = torch.Generator().manual_seed(seed)
    if snap:
        x, y, yaw = (
            round(x / 0.05) * 0.05,
            round(y / 0.05) * 0.05,
            round(yaw / (0.5 * math.pi)) * 0.5 * math.pi,
        )
    pose = torch.tensor([[x, y, yaw], [0.1 * x, -0.3 * y, 0.5 * yaw]])
    values = torch.rand(2, 3, BEV.nx, BEV.ny, generator=g)
    got = transport_grid(values, pose, BEV)  # a batch of two: each with its own pose
    for k in range(2):
        assert torch.equal(got[k : k + 1], _transport_reference(values[k : k + 1], pose[k : k + 1], BEV))


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**31 - 1), st.booleans())
def test_mark_cells_equals_the_torch_expression(seed, on_borders):
    g = torch.Generator().manual_seed(seed)
    pts = torch.rand(2, 500, 3, generator=g) * torch.tensor([14.0, 12.0, 1.0]) - torch.tensor([3.0, 6.0, 0.0])
    if on_borders:  # points exactly on cell borders
        pts[..., :2] = torch.round(pts[..., :2] / BEV.resolution) * BEV.resolution
    keep = torch.rand(2, 500, generator=g) > 0.3
    i = torch.floor((pts[..., 0] - BEV.x_min) / BEV.resolution).long()
    j = torch.floor((pts[..., 1] - BEV.y_min) / BEV.resolution).long()
    ok = keep & (i >= 0) & (i < BEV.nx) & (j >= 0) & (j < BEV.ny)
    want = torch.zeros(2, BEV.nx, BEV.ny, dtype=torch.bool)
    bb = torch.arange(2)[:, None].expand(2, 500)
    want[bb[ok], i[ok], j[ok]] = True
    assert torch.equal(_mark_cells(pts, keep, BEV), want)


def _escapable_grid() -> object:
    """A grid whose depth obstacles (escapable) fill two boxes, and a map-blocked patch."""
    score = torch.ones(1, NX, NY) * COV
    score[0, 100:110, 60:70] = 0.0  # blocked by the map: never escapable
    obst = torch.zeros(1, NX, NY, dtype=torch.bool)
    obst[0, 40:80, 80:120] = True  # x 0-2 m, y -1-1 m: in front of the robot
    obst[0, 150:170, 30:50] = True  # x 5.5-6.5 m, y -3.5 - -2.5 m: far off
    return build_cost_grid(score, COV, ACM, CFG, obstacles_cur=obst)


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.tuples(st.floats(-2.0, 8.0), st.floats(-5.0, 5.0)), min_size=0, max_size=4),
    st.floats(0.0, 3.0),
)
def test_escapable_near_keeps_exactly_the_escapable_cells_within_the_radius(points, radius):
    grid = _escapable_grid()
    out = escapable_near(grid, torch.tensor(points, dtype=torch.float32).reshape(-1, 2), radius)
    assert out.escapable is not None and grid.escapable is not None
    assert not bool((out.escapable & ~grid.escapable).any())  # never more than before
    for name in ("score", "blocked", "source", "score_cur"):
        assert torch.equal(getattr(out, name), getattr(grid, name))  # only escapability changes
    if points:
        pts = torch.tensor(points, dtype=torch.float32)
        d = torch.linalg.norm(CELLS[:, :, None, :] - pts[None, None], dim=-1).amin(-1)
        want = grid.escapable[0] & (d <= radius + 1e-5)
        strict = grid.escapable[0] & (d <= radius - 1e-5)
        assert bool((out.escapable[0] | ~strict).all()) and not bool((out.escapable[0] & ~want).any())
    else:
        assert not bool(out.escapable.any())


def test_escapable_near_a_person_frees_their_blob_and_not_a_far_obstacle_or_the_map_s_block():
    grid = _escapable_grid()
    out = escapable_near(grid, torch.tensor([[1.0, 0.0], [3.2, -1.7]]), 1.0)
    assert out.escapable is not None
    assert bool(out.escapable[0, 60, 100])  # (1.025, 0.025): the blob round the person
    assert not bool(out.escapable[0, 160, 40])  # (6.025, -2.975): the far obstacle may not be left
    assert bool(out.blocked[0, 105, 65])  # (3.275, -1.725): blocked by the map, next to a person,
    assert not bool(out.escapable[0, 105, 65])  # and still not escapable
    none = dataclasses.replace(grid, escapable=None)
    assert escapable_near(none, torch.tensor([[1.0, 0.0]]), 1.0) is none


@pytest.mark.parametrize(
    ("points", "radius", "match"),
    [
        (torch.tensor([[float("nan"), 0.0]]), 1.0, "points"),
        (torch.tensor([[1.0, 0.0]]), -0.1, "radius"),
        (torch.tensor([[1.0, 0.0]]), float("inf"), "radius"),
        (torch.tensor([[1.0, 0.0, 0.5, 0.0]]), 1.0, r"\(P, 2\)"),  # tracks (x, y, vx, vy), not points
    ],
)
def test_escapable_near_refuses_bad_input(points, radius, match):
    with pytest.raises(ValueError, match=match):
        escapable_near(_escapable_grid(), points, radius)


def _strided_pixels() -> torch.Tensor:
    """(P, 2) pixel centres (u, v) of `lift_depth_strided`'s points at CFG's stride, built
    independently of the grid module (`test_the_strided_pixels_are_the_strided_points_pixels`
    checks the module's own against the lift)."""
    return pixel_centres(ACM.camera)[:: CFG.depth_stride, :: CFG.depth_stride].reshape(-1, 2)


def _in_box(box: torch.Tensor) -> torch.Tensor:
    """(P,) bool: the strided points whose pixel lies in the box (1, 1, 4)."""
    uv = _strided_pixels()
    u0, v0, u1, v1 = box[0, 0].tolist()
    return (uv[:, 0] >= u0) & (uv[:, 0] <= u1) & (uv[:, 1] >= v0) & (uv[:, 1] <= v1)


def _person_scene(person=(2.5, 0.3, 0.25), behind=(3.3, 0.3, 0.3)):
    """Depth of a person cylinder with a post right behind them, the strided points, and the
    person's detection box (the pixel extent of their points) and ground point (near side)."""
    depth = render_depth([person, behind])
    pts, rng = lift_depth_strided(depth, ACM, CFG)
    uv = _strided_pixels()
    on_person = (torch.linalg.norm(pts[0, :, :2] - torch.tensor(person[:2]), dim=-1) < person[2] + 0.02) & (
        pts[0, :, 2] > CFG.depth_min_height
    )
    pad = 8.0  # a detector's box is looser than the body
    box = torch.cat([uv[on_person].min(0).values - pad, uv[on_person].max(0).values + pad])
    ground = torch.tensor([person[0] - person[2], person[1]])
    return depth, (pts, rng), box[None, None], ground[None, None], on_person


def test_person_points_take_the_person_and_not_the_post_behind_them():
    depth, lifted, box, ground, on_person = _person_scene()
    mine = person_points(
        lifted[0], ACM.camera, CFG.depth_stride, box, ground, 0.5, min_height=CFG.depth_min_height
    )
    assert mine.shape == lifted[0].shape[:2] and mine.dtype == torch.bool
    assert bool(mine[0][on_person].all()), "every point on the person is theirs"
    pts = lifted[0][0]
    post = torch.linalg.norm(pts[:, :2] - torch.tensor([3.3, 0.3]), dim=-1) < 0.32
    inside = _in_box(box)
    assert bool((post & inside).any()), "some of the post shows inside the person's box"
    assert not bool((mine[0] & post).any()), "the post behind them, in their box, is not theirs"
    feet = inside & (pts[:, 2].abs() < 0.02) & (torch.linalg.norm(pts[:, :2] - ground[0, 0], dim=-1) < 0.3)
    assert bool(feet.any()) and not bool(mine[0][feet].any()), "the ground round their feet is not theirs"
    full = depth_obstacles(depth, ACM, CFG, lifted=lifted)[0]
    soft = depth_obstacles(depth, ACM, CFG, lifted=lifted, exclude=mine)[0]
    near_person = torch.linalg.norm(CELLS - torch.tensor([2.5, 0.3]), dim=-1) < 0.3
    assert bool(full[near_person].any()) and not bool(soft[near_person].any())
    post_pts = post & (pts[:, 2] > CFG.depth_min_height) & (pts[:, 2] < CFG.depth_max_height)
    post_cells = _mark_cells(pts[None], post_pts[None], BEV)[0]
    assert bool(post_cells.any()) and bool(soft[post_cells].all()), "the post stays blocked"


@settings(max_examples=30, deadline=None)
@given(
    st.floats(1.2, 4.0),
    st.floats(-0.6, 0.6),
    st.floats(0.1, 1.0),
    st.floats(-2.0, 2.0),
    st.floats(-2.0, 2.0),
    st.floats(0.0, 0.5),
)
def test_person_points_lie_in_the_box_within_the_radius_and_above_the_ground(x, slope, radius, du, dv, h):
    """Whatever the box, the ground point and the height: a point is the person's only when
    its pixel is in the box, it lies within the radius and above the height; an empty list of
    people takes nothing. The person stands in view (bearing within 31 degrees)."""
    y = slope * x
    depth, lifted, box, _, _ = _person_scene(person=(x, y, 0.25), behind=(x + 1.0, y, 0.3))
    box = box + torch.tensor([du, dv, du, dv]) * 20.0
    ground = torch.tensor([[[x - 0.25 + du * 0.1, y + dv * 0.1]]])
    mine = person_points(lifted[0], ACM.camera, CFG.depth_stride, box, ground, radius, min_height=h)[0]
    inside = _in_box(box)
    near = torch.linalg.norm(lifted[0][0, :, :2] - ground[0, 0], dim=-1) < radius
    assert torch.equal(mine, inside & near & (lifted[0][0, :, 2] > h))
    none = person_points(
        lifted[0], ACM.camera, CFG.depth_stride, torch.zeros(1, 0, 4), torch.zeros(1, 0, 2), 0.5
    )
    assert not bool(none.any())
    assert torch.equal(
        depth_obstacles(depth, ACM, CFG, lifted=lifted, exclude=none),
        depth_obstacles(depth, ACM, CFG, lifted=lifted),
    )


def test_person_points_and_the_exclusion_refuse_bad_input():
    depth, lifted, box, ground, _ = _person_scene()
    pts = lifted[0]
    with pytest.raises(ValueError, match="radius"):
        person_points(pts, ACM.camera, CFG.depth_stride, box, ground, 0.0)
    with pytest.raises(ValueError, match="radius"):
        person_points(pts, ACM.camera, CFG.depth_stride, box, ground, math.nan)
    with pytest.raises(ValueError, match="centres"):
        person_points(pts, ACM.camera, CFG.depth_stride, box, ground[:, :, :1], 0.5)
    with pytest.raises(ValueError, match="boxes"):
        person_points(pts, ACM.camera, CFG.depth_stride, box[..., :3], ground, 0.5)
    with pytest.raises(ValueError, match="stride"):
        person_points(pts, ACM.camera, CFG.depth_stride + 1, box, ground, 0.5)
    with pytest.raises(ValueError, match="batch"):
        person_points(pts, ACM.camera, CFG.depth_stride, box.expand(2, -1, -1), ground.expand(2, -1, -1), 0.5)
    mine = person_points(pts, ACM.camera, CFG.depth_stride, box, ground, 0.5)
    with pytest.raises(ValueError, match="exclude"):
        depth_obstacles(depth, ACM, CFG, lifted=lifted, exclude=mine[:, :-1])
    with pytest.raises(ValueError, match="exclude"):
        depth_obstacles(depth, ACM, CFG, lifted=lifted, exclude=mine.float())
    with pytest.raises(ValueError, match="shadows"):
        depth_obstacles(depth, ACM, CFG, shadows=True, exclude=mine)


def test_person_cells_are_the_ground_a_person_hides_and_nothing_else():
    """The cells whose ground-plane projection reads a pixel on the person: behind the person
    along the camera's rays (the body seen as ground), never in front of them or off to the
    side; no person pixel, no cell."""
    _, lifted, box, ground, _ = _person_scene(person=(2.0, 0.0, 0.25), behind=(6.0, 3.0, 0.3))
    mine = person_points(lifted[0], ACM.camera, CFG.depth_stride, box, ground, 0.6)
    hidden = person_cells(mine, ACM, CFG.depth_stride)
    assert hidden.shape == (1, NX, NY) and hidden.dtype == torch.bool
    x, y = CELLS[..., 0], CELLS[..., 1]
    assert bool(hidden[0][(x > 2.6) & (x < 3.5) & (y.abs() < 0.05)].all()), "straight behind them"
    assert not bool(hidden[0][x < 1.6].any()), "nothing in front of them"
    assert not bool(hidden[0][y.abs() > 0.3 * x].any()), "nothing off to the side"
    none = torch.zeros_like(mine)
    assert not bool(person_cells(none, ACM, CFG.depth_stride).any())
    with pytest.raises(ValueError, match="mine"):
        person_cells(mine[:, :-1], ACM, CFG.depth_stride)
    with pytest.raises(ValueError, match="bool"):
        person_cells(mine.float(), ACM, CFG.depth_stride)


@pytest.mark.parametrize("stride", [1, 2, 3])
def test_the_strided_pixels_are_the_strided_points_pixels(stride):
    """`person_points` reads each strided point's pixel from `_strided_uv`: lifting those pixels
    through the camera at their own depth gives `lift_depth_strided`'s points, in order."""
    from recast_policy.acmap.camera import camera_rotation, pixel_rays
    from recast_policy.planning.grid import _strided_uv

    depth = render_depth([(3.0, 0.5, 0.3), (2.0, -1.0, 0.2)])
    cfg = dataclasses.replace(CFG, depth_stride=stride)
    pts, _ = lift_depth_strided(depth, ACM, cfg)
    uv = _strided_uv(ACM.camera, stride)
    assert uv.shape == (pts.shape[1], 2)
    col = (uv[:, 0] - 0.5).long()
    row = (uv[:, 1] - 0.5).long()
    d = depth[0, row, col]
    trans = camera_rotation(ACM.camera)[1].to(torch.float32)
    want = d[:, None] * pixel_rays(uv, ACM.camera).to(torch.float32) + trans
    assert torch.allclose(pts[0], want, atol=1e-4)
