import pytest
import torch
from hypothesis import given
from hypothesis import strategies as st

from recast_policy.acmap import heading_map


@given(st.lists(st.floats(0, 10), min_size=7, max_size=7))
def test_zone_centres_interpolation_and_range(zones):
    w = 7 * 31  # odd multiple of 7: zone centres fall on pixel centres
    mh = heading_map(torch.tensor([zones]), 10, w)
    assert mh.shape == (1, 10, w)
    assert float(mh.min()) >= 0 and float(mh.max()) <= 1
    assert torch.allclose(mh[0, 0], mh[0, -1])  # every row is the same field
    row = mh[0, 0]
    for i, z in enumerate(zones):
        col = round((i + 0.5) / 7 * w - 0.5)  # pixel whose centre is the zone centre
        assert abs(float(row[col]) - z / 10) < 1e-5
        if i < 6:  # linear between neighbouring centres
            mid = col + 15
            assert abs(float(row[mid]) - (z + zones[i + 1]) / 20) < 1e-5 + abs(z - zones[i + 1]) / 10 / 31
    # Constant beyond the outer centres.
    assert torch.allclose(row[:10], torch.tensor(zones[0] / 10))
    assert torch.allclose(row[-10:], torch.tensor(zones[-1] / 10))


def test_batched_and_monotone_in_scores():
    a = torch.tensor([[0, 1, 2, 10, 2, 1, 0.0], [5, 5, 5, 5, 5, 5, 5.0]])
    mh = heading_map(a, 4, 70, sigma=2.0)
    assert mh.shape == (2, 4, 70)
    assert torch.allclose(mh[1], torch.full((4, 70), 0.5), atol=1e-6)
    assert int(mh[0, 0].argmax()) in range(30, 40)
    assert bool((heading_map(a * 0.5, 4, 70) <= heading_map(a, 4, 70) + 1e-7).all())


def test_bad_inputs():
    with pytest.raises(ValueError, match="zone_scores"):
        heading_map(torch.tensor([[float("nan")] * 7]), 4, 4)
    with pytest.raises(ValueError, match="zone_scores"):
        heading_map(torch.tensor([[11.0] * 7]), 4, 4)
    with pytest.raises(ValueError, match="zone_scores"):
        heading_map(torch.zeros(7), 4, 4)
    with pytest.raises(ValueError, match="zone"):
        heading_map(torch.zeros(1, 0), 4, 4)
