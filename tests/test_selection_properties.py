"""Property tests of the mode selection (Section III-C): Eq. 6 (argmax), Eq. 7 (veto) and the
three terms of Eq. 8, each against what its formula promises for any input."""

import math

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from recast_policy.acmap import ACMapConfig, ground_coverage
from recast_policy.selection import align_term, current_term, densify, gate, pivot_term, select_mode

CFG = ACMapConfig.preset("sim")
BEV, SEL = CFG.bev, CFG.selection
COV = ground_coverage(CFG.camera, BEV)

unit = st.floats(0.0, 1.0, allow_nan=False)


def _candidates(seed: int, b: int, k: int, h: int = 6) -> torch.Tensor:
    """(B, K, H, 2) forward polylines inside the camera's ground coverage, random headings."""
    g = torch.Generator().manual_seed(seed)
    heading = (torch.rand(b, k, 1, generator=g) - 0.5) * 1.2  # within +-0.6 rad
    step = 0.3 + 0.4 * torch.rand(b, k, 1, generator=g)
    r = step * torch.arange(1, h + 1, dtype=torch.float32)
    bend = (torch.rand(b, k, 1, generator=g) - 0.5) * 0.1 * torch.arange(h, dtype=torch.float32)
    ang = heading + bend
    return torch.stack([r * torch.cos(ang), r * torch.sin(ang)], -1)


def _map(seed: int, b: int) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    return torch.rand(b, BEV.nx, BEV.ny, generator=g)


@given(
    st.lists(st.tuples(unit, unit, unit, st.booleans()), min_size=1, max_size=12),
    st.floats(0.0, 1.0),
)
def test_eq7_the_veto_zeroes_exactly_the_unsafe_and_keeps_the_product_otherwise(terms, tau):
    r_cur, r_pv, r_align, win = (torch.tensor([list(c)]) for c in zip(*terms, strict=True))
    s = gate(r_cur, r_pv, r_align, tau, win.bool())
    safe = win.bool() & (r_cur >= tau)
    assert torch.equal(s[~safe], torch.zeros_like(s[~safe]))
    assert torch.allclose(s[safe], (r_cur * r_pv * r_align)[safe])
    assert bool((s >= 0).all()) and bool((s <= r_cur * r_pv * r_align + 1e-7).all())


@given(st.floats(-3.0, 3.0), st.floats(-3.0, 3.0), st.floats(0.5, 8.0), st.floats(1.0, 10.0))
def test_eq8_alignment_is_one_on_the_goal_bearing_symmetric_and_falls_off(theta, goal_theta, r, d):
    def cand(a: float) -> torch.Tensor:
        return torch.tensor([[[[r * math.cos(a), r * math.sin(a)]]]])

    goal = torch.tensor([[d * math.cos(goal_theta), d * math.sin(goal_theta)]])
    mirror = torch.tensor([[d * math.cos(-goal_theta), d * math.sin(-goal_theta)]])
    a = float(align_term(cand(theta), goal, SEL))
    assert 0.0 < a <= 1.0
    assert a == pytest.approx(float(align_term(cand(-theta), mirror, SEL)), abs=1e-6)  # mirrored
    assert float(align_term(cand(goal_theta), goal, SEL)) == pytest.approx(1.0, abs=1e-6)
    # farther off the goal's bearing (wrapped): never better aligned
    off = math.remainder(theta - goal_theta, 2 * math.pi)
    wider = goal_theta + math.copysign(min(abs(off) + 0.3, math.pi), off if off else 1.0)
    assert float(align_term(cand(wider), goal, SEL)) <= a + 1e-6


@given(st.integers(0, 10_000), st.integers(1, 3), st.integers(1, 6))
@settings(max_examples=40, deadline=None)
def test_eq8_the_current_term_is_a_percentile_of_its_window_samples(seed, b, k):
    cand = _candidates(seed, b, k)
    points, _, valid = densify(cand, SEL.densify_spacing)
    score = _map(seed + 1, b)
    r_cur, n, _ = current_term(points, score, COV, BEV, SEL, valid)
    const, _, _ = current_term(points, torch.full_like(score, 0.37), COV, BEV, SEL, valid)
    with_samples = n > 0
    assert torch.allclose(const[with_samples], torch.full_like(const[with_samples], 0.37), atol=1e-5)
    assert bool((r_cur[~with_samples] == 0).all())
    assert bool(((r_cur >= 0) & (r_cur <= 1)).all())


@given(st.integers(0, 10_000), st.integers(1, 3), st.integers(1, 6), st.floats(0.0, 1.0))
@settings(max_examples=40, deadline=None)
def test_eq8_the_pivot_term_is_a_weighted_mean_of_what_it_reads(seed, b, k, c):
    cand = _candidates(seed, b, k)
    points, index, valid = densify(cand, SEL.densify_spacing)
    pose = torch.zeros(b, 3)
    score = _map(seed + 2, b)
    r_pv, trusted = pivot_term(points, index, pose, score, COV, BEV, valid)
    assert bool((r_pv[~trusted] == 0).all())
    assert bool(((r_pv >= 0) & (r_pv <= 1 + 1e-6)).all())  # a mean of values in [0, 1]
    flat, _ = pivot_term(points, index, pose, torch.full_like(score, c), COV, BEV, valid)
    assert torch.allclose(flat[trusted], torch.full_like(flat[trusted], c), atol=1e-5)


@given(st.integers(0, 10_000), st.integers(1, 3), st.integers(1, 7))
@settings(max_examples=40, deadline=None)
def test_eq6_the_choice_is_the_best_safe_candidate_and_follows_a_reordering(seed, b, k):
    cand = _candidates(seed, b, k)
    goal = torch.tensor([[6.0, 0.5]]).expand(b, 2)
    score_cur, score_pv = _map(seed + 3, b), _map(seed + 4, b)
    odom = torch.zeros(b, 3)
    res = select_mode(cand, goal, score_cur, COV, score_pv, COV, odom, BEV, SEL)
    for i in range(b):
        s = res.scores[i]
        assert bool((s[res.vetoed[i]] == 0).all())  # Eq. 7: a vetoed candidate scores 0
        bound = res.r_cur[i] * res.r_pv[i] * res.r_align[i]
        assert bool((s <= bound + 1e-6).all())
        if int(res.index[i]) >= 0:
            assert float(s[res.index[i]]) == pytest.approx(float(s.max()))  # Eq. 6
            assert float(s.max()) > 0
        else:
            assert float(s.max()) <= 0
    # the same candidates in another order: the same trajectory is chosen
    perm = torch.randperm(k, generator=torch.Generator().manual_seed(seed))
    again = select_mode(cand[:, perm], goal, score_cur, COV, score_pv, COV, odom, BEV, SEL)
    assert torch.allclose(again.scores, res.scores[:, perm], atol=1e-6)
    for i in range(b):
        if int(res.index[i]) < 0:
            assert int(again.index[i]) < 0
        else:  # ties aside, the chosen candidate is the same polyline
            best = res.scores[i].max()
            assert float(again.scores[i, again.index[i]]) == pytest.approx(float(best))


@given(st.integers(0, 10_000), st.integers(1, 5), st.floats(0.7, 1.2))
@settings(max_examples=30, deadline=None)
def test_eq8_a_candidate_s_terms_do_not_depend_on_the_others(seed, k, fast_step):
    """Scored alone or beside a faster candidate (whose longer segments need more samples), a
    candidate gets the same r_cur, r_pv and veto (before session 56 the sample count was shared
    across the batch, and an unrelated fast mode moved r_cur by up to 0.03)."""
    cand = _candidates(seed, 1, k)
    fast = 0.5 * fast_step * torch.arange(1, 7, dtype=torch.float32)
    both = torch.cat([cand, torch.stack([fast, 0.1 * fast], -1)[None, None]], dim=1)
    goal = torch.tensor([[6.0, 0.5]])
    score_cur, score_pv = _map(seed + 5, 1), _map(seed + 6, 1)
    odom = torch.tensor([[0.3, -0.1, 0.05]])
    alone = select_mode(cand, goal, score_cur, COV, score_pv, COV, odom, BEV, SEL)
    beside = select_mode(both, goal, score_cur, COV, score_pv, COV, odom, BEV, SEL)
    assert torch.allclose(beside.r_cur[:, :k], alone.r_cur, atol=1e-6)
    assert torch.allclose(beside.r_pv[:, :k], alone.r_pv, atol=1e-6)
    assert torch.equal(beside.vetoed[:, :k], alone.vetoed) and torch.equal(
        beside.n_window[:, :k], alone.n_window
    )
