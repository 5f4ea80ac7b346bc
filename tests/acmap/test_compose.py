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
