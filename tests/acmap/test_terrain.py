import pytest
import torch
from hypothesis import given
from hypothesis import strategies as st

from recast_policy.acmap import terrain_map

scores_st = st.lists(st.floats(0, 1), min_size=1, max_size=6)


def random_probs(c: int, seed: int, h: int = 24, w: int = 20) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    return torch.rand(1, c, h, w, generator=g).softmax(dim=1)


@given(scores_st, st.integers(0, 10_000), st.floats(0, 4))
def test_range_and_argmax_label_score(scores, seed, sigma):
    c = len(scores)
    probs = random_probs(c, seed)
    s = torch.tensor([scores])
    mt = terrain_map(probs, s, sigma=sigma)
    assert mt.shape == (1, 24, 20)
    assert float(mt.min()) >= 0.0 and float(mt.max()) <= 1.0
    if sigma == 0:
        expected = s[0][probs[0].argmax(0)]
        assert torch.allclose(mt[0], expected)


@given(scores_st, st.integers(0, 10_000), st.integers(0, 5), st.floats(0, 1))
def test_lowering_a_label_score_never_raises_the_map(scores, seed, which, drop):
    c = len(scores)
    which = which % c
    probs = random_probs(c, seed)
    s = torch.tensor([scores])
    lower = s.clone()
    lower[0, which] = lower[0, which] * drop
    assert bool((terrain_map(probs, lower, sigma=2.0) <= terrain_map(probs, s, sigma=2.0) + 1e-6).all())


def test_masked_labels_are_ignored_and_no_label_is_conservative():
    probs = torch.zeros(1, 2, 8, 8)
    probs[:, 1] = 1.0  # label 1 wins everywhere...
    s = torch.tensor([[1.0, 0.2]])
    mask = torch.tensor([[True, False]])  # ...but is padding
    assert torch.allclose(terrain_map(probs, s, mask, sigma=0), torch.ones(1, 8, 8))
    none = terrain_map(torch.zeros(1, 0, 8, 8), torch.zeros(1, 0), sigma=0, unlabelled_score=0.0)
    assert float(none.abs().max()) == 0.0
    all_masked = terrain_map(probs, s, torch.zeros(1, 2, dtype=torch.bool), sigma=0, unlabelled_score=0.25)
    assert torch.allclose(all_masked, torch.full((1, 8, 8), 0.25))


def test_bad_inputs_name_the_argument():
    probs = torch.rand(1, 2, 8, 8)
    with pytest.raises(ValueError, match="probs"):
        terrain_map(torch.full((1, 2, 8, 8), float("nan")), torch.ones(1, 2))
    with pytest.raises(ValueError, match="scores"):
        terrain_map(probs, torch.ones(1, 3))
    with pytest.raises(ValueError, match="scores"):
        terrain_map(probs, torch.tensor([[0.5, 1.5]]))
    with pytest.raises(ValueError, match="scores"):
        terrain_map(probs, torch.tensor([[0.5, float("inf")]]))
    with pytest.raises(ValueError, match="probs"):
        terrain_map(torch.rand(2, 8, 8), torch.ones(1, 2))
    with pytest.raises(ValueError, match="label_mask"):
        terrain_map(probs, torch.ones(1, 2), torch.ones(1, 3, dtype=torch.bool))


def test_pixels_no_surface_claims_are_not_ground():
    # a wall column (no label's P_c reaches min_prob) must not inherit the argmax label's score
    probs = torch.zeros(1, 2, 4, 6)
    probs[0, 0, :, :3] = 1.0  # floor on the left half
    probs[0, 1, :, 3:5] = 0.2  # a faint, unlikely second label
    scores = torch.tensor([[1.0, 0.8]])
    literal = terrain_map(probs, scores, sigma=0.0)
    assert torch.all(literal[0, :, 3:] > 0.5)  # Eq. 1 to the letter: the argmax leaks everywhere
    m = terrain_map(probs, scores, sigma=0.0, unlabelled_score=0.0, min_prob=0.5)
    assert torch.all(m[0, :, :3] == 1.0) and torch.all(m[0, :, 3:] == 0.0)
