import math

import numpy as np
import pytest
import torch
from hypothesis import given
from hypothesis import strategies as st

from recast_policy.acmap import ACMapConfig, ObjectSet, collision_map_bev, ground_coverage
from recast_policy.selection import (
    StopReason,
    align_term,
    densify,
    masked_percentile,
    select_mode,
)

CFG = ACMapConfig.preset("sim")
BEV, SEL = CFG.bev, CFG.selection
COV = ground_coverage(CFG.camera, BEV)


def fan(k: int = 5, h: int = 10, spread: float = 0.5, length: float = 5.0) -> torch.Tensor:
    ang = torch.linspace(-spread, spread, k)
    r = torch.linspace(length / h, length, h)
    return torch.stack([r[None] * torch.cos(ang[:, None]), r[None] * torch.sin(ang[:, None])], -1)[None]


def uniform(v: float) -> torch.Tensor:
    return torch.full((1, BEV.nx, BEV.ny), v)


def run(cand, score_cur, score_pv=None, goal=(8.0, 0.0), odom=(0.0, 0.0, 0.0), cov_cur=COV, cov_pv=COV):
    score_pv = uniform(1.0) if score_pv is None else score_pv
    return select_mode(
        cand, torch.tensor([goal]), score_cur, cov_cur, score_pv, cov_pv, torch.tensor([odom]), BEV, SEL
    )


@given(st.lists(st.floats(0, 1), min_size=1, max_size=40), st.floats(0, 100))
def test_masked_percentile_matches_numpy(values, q):
    v = torch.tensor([*values, 9.0, -9.0])
    mask = torch.tensor([True] * len(values) + [False, False])
    got, n = masked_percentile(v, mask, q)
    assert int(n) == len(values)
    assert float(got) == pytest.approx(float(np.percentile(values, q)), abs=1e-5)


def test_masked_percentile_empty_is_zero():
    got, n = masked_percentile(torch.ones(2, 3), torch.zeros(2, 3, dtype=torch.bool), 10)
    assert got.tolist() == [0.0, 0.0] and n.tolist() == [0, 0]


@given(st.floats(0.05, 0.5), st.integers(1, 12))
def test_densify_spacing_and_weights(spacing, h):
    cand = fan(3, h, length=0.9 * h)
    pts, idx, valid = densify(cand, spacing)
    assert bool(valid.all())  # a fan of equal speeds: no candidate needs padding
    full = torch.cat([torch.zeros(1, 3, 1, 2), pts], dim=2)
    steps = torch.linalg.norm(full[:, :, 1:] - full[:, :, :-1], dim=-1)
    assert float(steps.max()) <= spacing + 1e-5
    n = pts.shape[2] // h
    assert torch.allclose(pts[:, :, n - 1 :: n], cand)  # waypoints are kept
    assert torch.allclose(idx[:, :, n - 1 :: n], torch.arange(1, h + 1, dtype=idx.dtype).expand(1, 3, h))


def test_thin_obstacle_between_sparse_waypoints_is_caught():
    # Waypoints 0.5 m apart; a 0.4 m-wide band of zero score (a 0.2 m-radius obstacle core)
    # between two of them. P10 over the 1-4 m window needs >= ~10% of its samples unsafe, which
    # the densified samples inside the band provide.
    cand = torch.stack([torch.arange(1, 11) * 0.5, torch.zeros(10)], -1)[None, None].float()
    score = uniform(1.0)
    xs = BEV.x_min + (torch.arange(BEV.nx) + 0.5) * BEV.resolution
    score[0, (xs > 2.05) & (xs < 2.45)] = 0.0
    res = run(cand, score)
    assert res.reasons() == [StopReason.ALL_VETOED]
    # Looked up at the waypoints alone, the wall is never sampled.
    sparse = SEL.__class__(densify_spacing=0.5)
    res_sparse = select_mode(
        cand, torch.tensor([[8.0, 0.0]]), score, COV, uniform(1.0), COV, torch.zeros(1, 3), BEV, sparse
    )
    assert res_sparse.reasons() == [StopReason.GO]


def test_veto_rejects_the_candidate_through_an_obstacle():
    cand = fan(5, spread=0.6)
    hole = collision_map_bev(
        ObjectSet.single([[3.0, 0.0]], [0.0]), BEV, radius=0.25, half_width=0.25, skirt_sigma=0.15
    )
    res = run(cand, 1.0 - hole)
    assert bool(res.vetoed[0, 2]) and float(res.scores[0, 2]) == 0.0
    assert res.reasons() == [StopReason.GO] and int(res.index[0]) != 2
    assert bool((res.scores[~res.vetoed] > 0).all())


def test_all_vetoed_stops():
    res = run(fan(), uniform(0.2))
    assert res.reasons() == [StopReason.ALL_VETOED] and int(res.index[0]) == -1 and bool(res.stop[0])
    assert bool(res.vetoed.all())


def test_empty_window_and_nothing_trusted():
    short = fan(length=0.95)  # seen ground (from ~0.6 m), but never reaches the 1 m window
    assert run(short, uniform(1.0)).reasons() == [StopReason.EMPTY_WINDOW]
    behind = -fan()  # all behind the robot, outside both coverages
    assert run(behind, uniform(1.0)).reasons() == [StopReason.NOTHING_TRUSTED]


def test_pivot_untrusted_scores_zero_and_reports_it():
    none = torch.zeros_like(COV)
    res = run(fan(), uniform(1.0), cov_pv=none)
    assert bool((res.r_pv == 0).all()) and res.reasons() == [StopReason.ALL_ZERO]


def test_zero_candidates_is_a_stop_not_an_error():
    res = run(torch.zeros(1, 0, 10, 2), uniform(1.0))
    assert res.reasons() == [StopReason.NO_CANDIDATES] and res.scores.shape == (1, 0)


def test_alignment_prefers_the_goal_side():
    cand = fan(5, spread=0.6)
    r = align_term(cand, torch.tensor([[5.0, 5.0]]), SEL)  # goal at +45 degrees
    assert int(r[0].argmax()) == 4
    assert float(r[0, 4]) == pytest.approx(math.exp(-(math.pi / 4 - 0.6) / math.radians(45)), rel=1e-4)
    res = run(cand, uniform(1.0), goal=(5.0, 5.0))
    assert int(res.index[0]) == 4


def test_pivot_term_uses_odometry_and_linear_weights():
    # Pivot map: left half good, right half bad. The robot has since turned 90 degrees left,
    # so its forward candidates lie on the pivot's left: straight ahead scores well there.
    pv = uniform(0.1)
    ys = BEV.y_min + (torch.arange(BEV.ny) + 0.5) * BEV.resolution
    pv[0, :, ys > 0.5] = 1.0
    cand = fan(1, spread=0.0)
    cov = torch.ones_like(COV)
    straight = run(cand, uniform(1.0), pv, cov_pv=cov)
    turned = run(cand, uniform(1.0), pv, odom=(0.0, 0.0, math.pi / 2), cov_pv=cov)
    assert float(straight.r_pv[0, 0]) == pytest.approx(0.1, abs=1e-5)  # the y = 0 line is bad
    assert float(turned.r_pv[0, 0]) > 0.98  # only the first few, lightly weighted samples are bad
    # Linear weights: good ground only beyond 2.55 m gives sum(x > 2.55) / sum(x) over the
    # 0.1 m samples = 95 / 127.5, where an unweighted mean would give 0.5.
    far = uniform(0.0)
    xs = BEV.x_min + (torch.arange(BEV.nx) + 0.5) * BEV.resolution
    far[0, xs > 2.57] = 1.0
    res = run(cand, uniform(1.0), far, cov_pv=cov)
    assert float(res.r_pv[0, 0]) == pytest.approx(95 / 127.5, abs=1e-4)


def test_batched_matches_single():
    cand = fan()
    a = run(cand, uniform(1.0))
    b = run(cand, uniform(0.2))
    both = select_mode(
        torch.cat([cand, cand]),
        torch.tensor([[8.0, 0.0]] * 2),
        torch.cat([uniform(1.0), uniform(0.2)]),
        COV,
        uniform(1.0).expand(2, -1, -1),
        COV,
        torch.zeros(2, 3),
        BEV,
        SEL,
    )
    assert torch.allclose(both.scores, torch.cat([a.scores, b.scores]))
    assert both.reasons() == a.reasons() + b.reasons()


def test_bad_inputs_name_the_argument():
    with pytest.raises(ValueError, match="candidates"):
        run(torch.full((1, 2, 10, 2), float("nan")), uniform(1.0))
    with pytest.raises(ValueError, match="candidates"):
        run(torch.zeros(1, 2, 10), uniform(1.0))
    with pytest.raises(ValueError, match="score_cur"):
        run(fan(), uniform(float("nan")))
    with pytest.raises(ValueError, match="goal"):
        select_mode(
            fan(),
            torch.tensor([[float("inf"), 0.0]]),
            uniform(1.0),
            COV,
            uniform(1.0),
            COV,
            torch.zeros(1, 3),
            BEV,
            SEL,
        )
