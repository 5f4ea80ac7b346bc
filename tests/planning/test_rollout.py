import dataclasses

import numpy as np
import pytest
import torch
from hypothesis import given
from hypothesis import strategies as st

from envs.geometry import Footprints
from envs.robot import RobotLimits, RobotState, step_robot
from recast_policy.planning import MPCConfig, clip_controls, footprint_points, unicycle_rollout

CFG = MPCConfig()


def test_limits_equal_the_benchmark_robot():
    lim = RobotLimits()
    assert (CFG.v_max, CFG.w_max, CFG.a_max, CFG.alpha_max) == (
        lim.v_max,
        lim.w_max,
        lim.a_max,
        lim.alpha_max,
    )
    assert lim.v_min <= CFG.v_min <= 0.0


@given(
    st.lists(st.tuples(st.floats(-0.5, 1.5), st.floats(-1.5, 1.5)), min_size=10, max_size=10),
    st.floats(0.0, 1.0),
    st.floats(-1.0, 1.0),
)
def test_rollout_matches_the_base_step_for_step(cmds, v0, w0):
    u = clip_controls(torch.tensor([cmds], dtype=torch.float32), CFG)
    roll = unicycle_rollout(u, v0, w0, CFG)
    state = RobotState(0.0, 0.0, 0.0, v0, w0)
    free, lim = Footprints.empty(), RobotLimits()
    for n in range(CFG.steps):
        k = n // CFG.substeps
        state = step_robot(state, float(u[0, k, 0]), float(u[0, k, 1]), CFG.dt, lim, free)
        assert float(roll.xy[0, n, 0]) == pytest.approx(state.x, abs=2e-4)
        assert float(roll.xy[0, n, 1]) == pytest.approx(state.y, abs=2e-4)
        assert float(roll.v[0, n]) == pytest.approx(state.v, abs=1e-5)
        assert float(roll.w[0, n]) == pytest.approx(state.w, abs=1e-5)


def test_rollout_respects_limits_and_shapes():
    torch.manual_seed(0)
    u = clip_controls(torch.randn(64, CFG.horizon, 2) * 3, CFG)
    assert float(u[..., 0].min()) >= CFG.v_min and float(u[..., 0].max()) <= CFG.v_max
    assert float(u[..., 1].abs().max()) <= CFG.w_max
    roll = unicycle_rollout(u, 0.5, 0.0, CFG)
    assert roll.xy.shape == (64, CFG.steps, 2) and roll.theta.shape == (64, CFG.steps)
    dv = torch.diff(torch.cat([torch.full((64, 1), 0.5), roll.v], 1), dim=1)
    dw = torch.diff(torch.cat([torch.zeros(64, 1), roll.w], 1), dim=1)
    assert float(dv.abs().max()) <= CFG.a_max * CFG.dt + 1e-6
    assert float(dw.abs().max()) <= CFG.alpha_max * CFG.dt + 1e-6
    assert roll.waypoints(CFG.substeps).shape == (64, CFG.horizon, 2)
    # consecutive samples at most v_max dt apart: the rollout is densified to 0.1 m
    step = torch.linalg.norm(torch.diff(roll.xy, dim=1), dim=-1)
    assert float(step.max()) <= CFG.v_max * CFG.dt + 1e-6


@given(
    st.integers(1, 40),
    st.floats(-0.5, 1.5),
    st.floats(-1.5, 1.5),
    st.integers(0, 2**31 - 1),
)
def test_the_numpy_rate_limit_equals_the_differentiable_one_bit_for_bit(n, v0, w0, seed):
    # The MPC's rollouts take the numpy path (cheaper per call); a rollout of controls that
    # require grad takes the torch one. Both must give the very same floats.
    u = torch.randn(n, CFG.horizon, 2, generator=torch.Generator().manual_seed(seed)) * 2.0
    fast = unicycle_rollout(u, v0, w0, CFG)
    slow = unicycle_rollout(u.clone().requires_grad_(True), v0, w0, CFG)
    for a, b in ((fast.xy, slow.xy), (fast.theta, slow.theta), (fast.v, slow.v), (fast.w, slow.w)):
        assert torch.equal(a, b.detach())


def test_the_rollout_is_differentiable_in_its_controls():
    u = torch.full((2, CFG.horizon, 2), 0.3, requires_grad=True)
    unicycle_rollout(u, 0.0, 0.0, CFG).xy[..., 0].sum().backward()
    assert u.grad is not None and float(u.grad[..., 0].abs().sum()) > 0


def test_footprint_points_lie_on_the_body_axis():
    u = torch.tensor([[[0.8, 0.5]] * CFG.horizon])
    roll = unicycle_rollout(u, 0.0, 0.0, CFG)
    fp = footprint_points(roll, CFG.footprint_offsets)
    assert fp.shape == (1, CFG.steps, 3, 2)
    d = fp[0, :, 2] - fp[0, :, 0]
    heading = torch.stack([torch.cos(roll.theta[0]), torch.sin(roll.theta[0])], -1)
    assert torch.allclose(d, 0.4 * heading, atol=1e-6)
    assert torch.allclose(fp[0, :, 1], roll.xy[0])


def test_bad_controls_raise():
    with pytest.raises(ValueError, match="controls"):
        unicycle_rollout(torch.zeros(3, 10), 0.0, 0.0, CFG)
    with pytest.raises(ValueError, match="NaN"):
        unicycle_rollout(torch.full((1, 10, 2), float("nan")), 0.0, 0.0, CFG)


def test_config_rejects_bad_values():
    with pytest.raises(ValueError, match="temperature"):
        MPCConfig(temperature=0.0)
    with pytest.raises(ValueError, match="footprint_offsets"):
        MPCConfig(footprint_offsets=(0.1, 0.2))
    with pytest.raises(ValueError, match="v_min"):
        MPCConfig(v_min=0.5)
    assert dataclasses.replace(CFG, num_samples=64).num_samples == 64
    assert np.isclose(CFG.dt, 0.1) and CFG.steps == 50
