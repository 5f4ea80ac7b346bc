import torch
from hypothesis import given
from hypothesis import strategies as st

from recast_policy.acmap import gaussian_blur


@given(st.floats(0.5, 6.0), st.integers(0, 2**31 - 1))
def test_blur_stays_in_range_and_paths_agree(sigma, seed):
    g = torch.Generator().manual_seed(seed)
    x = torch.rand(2, 40, 30, generator=g)
    y = gaussian_blur(x, sigma)
    assert y.shape == x.shape
    assert float(y.min()) >= float(x.min()) - 1e-6 and float(y.max()) <= float(x.max()) + 1e-6
    # The OpenCV fast path and the differentiable conv path compute the same blur.
    y_grad = gaussian_blur(x.clone().requires_grad_(True), sigma)
    if min(x.shape[-2:]) > 3 * sigma + 1:
        assert torch.allclose(y, y_grad.detach(), atol=1e-5)


def test_constant_is_preserved_and_zero_sigma_is_identity():
    x = torch.full((1, 20, 20), 0.7)
    assert torch.allclose(gaussian_blur(x, 3.0), x, atol=1e-6)
    assert gaussian_blur(x, 0.0) is x


def test_blur_differentiates_after_a_first_call_in_inference_mode():
    # the kernel cache must not hold an inference tensor (the navigator runs in inference mode)
    from recast_policy.acmap import smoothing

    smoothing._kernel.cache_clear()
    with torch.inference_mode():
        gaussian_blur(torch.rand(1, 8, 8), 1.7)
    x = torch.rand(1, 8, 8, requires_grad=True)
    gaussian_blur(x, 1.7).sum().backward()
    assert x.grad is not None and torch.isfinite(x.grad).all()
