import pytest
import torch
from hypothesis import given
from hypothesis import strategies as st

from recast_policy.acmap import compose_input, score_map

GAMMA = 1.3


def maps(seed: int) -> tuple[torch.Tensor, ...]:
    g = torch.Generator().manual_seed(seed)
    mt, mc, mh = (torch.rand(2, 16, 16, generator=g) for _ in range(3))
    mp = 1 + (GAMMA - 1) * torch.rand(2, 16, 16, generator=g)
    return mt, mc, mh, mp


@given(st.integers(0, 10_000))
def test_eq2_value_range_and_clamp_after_boost(seed):
    mt, mc, mh, mp = maps(seed)
    m_in = compose_input(mt, mc, mh, mp, gamma=GAMMA)
    assert float(m_in.min()) >= 0.0 and float(m_in.max()) <= 1.0
    expected = (mt * (1 - mc) * mh * mp / GAMMA).clamp(0, 1)
    assert torch.allclose(m_in, expected)


def test_full_boost_reaches_one_and_current_frame_has_no_heading_or_gap():
    ones = torch.ones(1, 4, 4)
    assert torch.allclose(compose_input(ones, 0 * ones, ones, GAMMA * ones, gamma=GAMMA), ones)
    cur = compose_input(0.5 * ones, 0.2 * ones, gamma=GAMMA)
    assert torch.allclose(cur, torch.full((1, 4, 4), 0.5 * 0.8 / GAMMA))
    with pytest.raises(ValueError, match="gamma"):
        compose_input(ones, ones, gamma=0.9)


@given(st.integers(0, 10_000))
def test_eq5_ranges_pivot_and_current(seed):
    mt, mc, mh, mp = maps(seed)
    pv = score_map(mt * mh, mc, mp)
    cur = score_map(mt, mc)
    assert float(pv.min()) >= 0 and float(pv.max()) <= GAMMA + 1e-6
    assert float(cur.min()) >= 0 and float(cur.max()) <= 1.0
    assert torch.allclose(pv, mt * mh * mp * (1 - mc))


def test_nan_or_mismatched_components_name_the_argument():
    ones = torch.ones(1, 4, 4)
    with pytest.raises(ValueError, match="collision"):
        compose_input(ones, torch.full((1, 4, 4), float("nan")))
    with pytest.raises(ValueError, match="heading"):
        compose_input(ones, ones, torch.ones(1, 4, 5))
    with pytest.raises(ValueError, match="bev_collision"):
        score_map(ones, torch.full((1, 4, 4), float("inf")))


def _pixels(lo: float, hi: float):
    """Per-pixel values with the edges drawn often (a map of exactly lo or hi is common)."""
    return st.one_of(st.just(lo), st.just(hi), st.floats(lo, hi))


@given(
    st.floats(1.0, 3.0),
    st.lists(st.tuples(_pixels(0, 1), _pixels(0, 1), _pixels(0, 1), _pixels(0, 1)), min_size=1, max_size=16),
)
def test_eq2_and_eq5_at_the_edges_of_each_component(gamma, px):
    mt, mc, mh, u = (torch.tensor([list(c)]) for c in zip(*px, strict=True))
    mp = 1 + (gamma - 1) * u  # M^P in [1, gamma], its edges included
    m_in = compose_input(mt, mc, mh, mp, gamma=gamma)
    pv = score_map(mt * mh, mc, mp)
    assert bool(((m_in >= 0) & (m_in <= 1)).all()) and bool(((pv >= 0) & (pv <= gamma + 1e-6)).all())
    hit = mc == 1.0  # a full collision hole zeroes both, whatever the rest
    assert bool((m_in[hit] == 0).all()) and bool((pv[hit] == 0).all())
    assert bool((m_in[mt == 0] == 0).all()) and bool((pv[mt == 0] == 0).all())
    full = (mt == 1) & (mc == 0) & (mh == 1) & (u == 1)  # the full boost reaches exactly 1
    assert torch.allclose(m_in[full], torch.ones_like(m_in[full]))
    # a deeper hole never raises either map
    deeper = (mc + 0.5).clamp(max=1.0)
    assert bool((compose_input(mt, deeper, mh, mp, gamma=gamma) <= m_in + 1e-7).all())
    assert bool((score_map(mt * mh, deeper, mp) <= pv + 1e-7).all())
