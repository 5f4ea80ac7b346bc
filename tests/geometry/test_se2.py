import math

import torch
from hypothesis import given
from hypothesis import strategies as st

from recast_policy.geometry import se2_apply, se2_compose, se2_inverse, se2_relative, wrap_angle

coord = st.floats(-20, 20, allow_nan=False)
angle = st.floats(-math.pi, math.pi, allow_nan=False)
pose = st.tuples(coord, coord, angle).map(lambda t: torch.tensor(t, dtype=torch.float64))


def close_pose(a: torch.Tensor, b: torch.Tensor, tol: float = 1e-9) -> bool:
    d = (a - b).abs()
    return bool(d[..., :2].max() < tol) and bool(wrap_angle(a[..., 2] - b[..., 2]).abs().max() < tol)


@given(pose)
def test_inverse_composes_to_identity(p):
    ident = torch.zeros(3, dtype=torch.float64)
    assert close_pose(se2_compose(p, se2_inverse(p)), ident)
    assert close_pose(se2_compose(se2_inverse(p), p), ident)


@given(pose, pose, pose)
def test_composition_is_associative(a, b, c):
    assert close_pose(se2_compose(se2_compose(a, b), c), se2_compose(a, se2_compose(b, c)), 1e-8)


@given(pose, pose, st.tuples(coord, coord))
def test_apply_agrees_with_composition(a, b, pt):
    p = torch.tensor([pt], dtype=torch.float64)
    lhs = se2_apply(se2_compose(a, b), p)
    rhs = se2_apply(a, se2_apply(b, p))
    assert torch.allclose(lhs, rhs, atol=1e-8)


@given(pose, pose)
def test_relative_pose_carries_points_between_frames(w_a, w_b):
    # A point fixed in the world, seen from frame b, lands at the same world point via frame a.
    p_b = torch.tensor([[1.0, -2.0]], dtype=torch.float64)
    p_a = se2_apply(se2_relative(w_a, w_b), p_b)
    assert torch.allclose(se2_apply(w_a, p_a), se2_apply(w_b, p_b), atol=1e-8)


def test_known_values_and_batching():
    a = torch.tensor([[1.0, 0.0, math.pi / 2], [0.0, 0.0, 0.0]])
    pts = torch.tensor([[[1.0, 0.0]], [[2.0, 3.0]]])
    out = se2_apply(a, pts)
    assert torch.allclose(out, torch.tensor([[[1.0, 1.0]], [[2.0, 3.0]]]), atol=1e-6)
    assert float(wrap_angle(torch.tensor(3 * math.pi))) == float(wrap_angle(torch.tensor(-math.pi)))
