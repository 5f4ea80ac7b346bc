"""Fixtures of the judge tests: synthetic frames (`judge_scenes`) and two real env frames."""

from __future__ import annotations

import pytest
from judge_scenes import render

from recast_policy.perception import Detection


@pytest.fixture
def scene():
    """The `render` function."""
    return render


@pytest.fixture(scope="session")
def env_frames():
    """Two real simulator frames (Office and Outdoor) with detections from visible_objects."""
    import gymnasium as gym

    import envs  # noqa: F401  (registers the environments)
    from recast_policy.perception import frame_from_env

    out = []
    for env_id, seed in (("recast_nav/Office-v0", 3), ("recast_nav/Outdoor-v0", 22)):
        env = gym.make(env_id)
        try:
            obs, info = env.reset(seed=seed)
            frame = frame_from_env(obs, info)
        finally:
            env.close()
        dets = [
            Detection(o["label"], tuple(float(v) for v in o["box"]), index=k)
            for k, o in enumerate(info["visible_objects"])
        ]
        out.append((frame, dets))
    return out
