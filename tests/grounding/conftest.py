"""Fixtures of the grounding tests: real env frames and tiny transformers model folders."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from recast_policy.grounding import tiny
from recast_policy.perception import Frame, frame_from_env


@pytest.fixture(scope="session")
def office_frames() -> list[tuple[Frame, dict]]:
    """Four (frame, info) pairs of one Office episode, 5 steps (one Delta) apart, driving."""
    import gymnasium

    import envs  # noqa: F401  (registers the ids)

    env = gymnasium.make("recast_nav/Office-v0")
    obs, info = env.reset(seed=1)
    out = [(frame_from_env(obs, info), info)]
    for _ in range(3):
        for _ in range(5):
            obs, _, _, _, info = env.step(np.array([0.6, 0.1], np.float32))
        out.append((frame_from_env(obs, info), info))
    env.close()
    return out


@pytest.fixture(scope="session")
def tiny_models(tmp_path_factory) -> dict[str, Path]:
    """Folders of tiny random CLIPSeg, OWLv2 and Depth Anything (metric and relative) models."""
    root = tmp_path_factory.mktemp("tiny_grounding")
    return {
        "clipseg": tiny.build_clipseg(root),
        "owlv2": tiny.build_owlv2(root),
        "depth_anything": tiny.build_depth_anything(root),
        "depth_anything_relative": tiny.build_depth_anything(root, kind="relative", max_depth=1),
    }
