import collections

import pytest

from envs.protocol import SUITES, suite_episodes


def test_dynanav85_mix_instructions_and_kinds():
    eps = suite_episodes("dynanav85")
    assert len(eps) == 85
    assert collections.Counter(e.family for e in eps) == SUITES["dynanav85"]
    kinds = collections.Counter(e.instruction for e in eps if e.instruction)
    assert sum(kinds.values()) >= 0.6 * 85
    assert min(kinds.values()) >= 8 and len(kinds) == 5


def test_offsets_never_share_seeds_and_arguments_are_deterministic():
    a = {e.seed for e in suite_episodes("dynanav85", 0)}
    b = {e.seed for e in suite_episodes("dynanav85", 1)}
    assert not a & b
    assert suite_episodes("dynanav85", 3) == suite_episodes("dynanav85", 3)


@pytest.mark.parametrize("limit", [1, 4, 8, 17, 85, 200])
def test_limit_is_stratified(limit):
    eps = suite_episodes("dynanav85", limit=limit)
    assert len(eps) == min(limit, 85)
    fams = collections.Counter(e.family for e in eps)
    for fam, n in SUITES["dynanav85"].items():
        assert abs(fams.get(fam, 0) - n * min(limit, 85) / 85) <= 1.0


def test_bad_suite_and_limit():
    with pytest.raises(ValueError, match="dynanav85"):
        suite_episodes("dynanav86")
    with pytest.raises(ValueError, match="limit"):
        suite_episodes("dynanav85", limit=0)


def test_suite_hash_covers_the_dynamics_not_only_the_layouts(monkeypatch):
    from envs import pedestrians
    from envs.protocol import dynamics_definition, suite_hash

    before = suite_hash("dynanav85")
    assert "pedestrians" in dynamics_definition() and "metrics" in dynamics_definition()
    monkeypatch.setattr(pedestrians, "SPAWN_CLEARANCE", pedestrians.SPAWN_CLEARANCE + 0.5)
    assert suite_hash("dynanav85") != before


def test_frozen_suite_definition_is_unchanged():
    """A change to a frozen suite's generators, dynamics or metrics must be a new suite name."""
    from envs.protocol import FROZEN, check_frozen

    for suite in ("dynanav85", "dynanav85r1"):
        assert check_frozen(suite) == FROZEN[suite]


def test_dynanav85r1_is_dynanav85s_layouts_under_the_crowds_revision_1():
    import gymnasium as gym

    import envs
    from envs.protocol import dynamics_definition, episode_env, episode_layout, suite_episodes

    old, new = suite_episodes("dynanav85", 3), suite_episodes("dynanav85r1", 3)
    assert [(s.family, s.index, s.seed, s.instruction) for s in old] == [
        (s.family, s.index, s.seed, s.instruction) for s in new
    ]
    assert episode_layout(old[0]).digest() == episode_layout(new[0]).digest()
    a, b = dynamics_definition("dynanav85"), dynamics_definition("dynanav85r1")
    assert "revision" not in a["pedestrians"] and b["pedestrians"]["revision"] == 1  # frozen hash kept
    assert {k for k in a if a[k] != b.get(k)} == {"pedestrians"} and set(b) - set(a) == {"spawn_person_gap"}
    assert episode_env(old[0]).pedestrian_params.revision == 0
    assert episode_env(new[0]).pedestrian_params.revision == 1
    for family, env_id in envs.ENV_IDS_V1.items():
        env = gym.make(env_id).unwrapped
        assert env.family == family and env.pedestrian_params.revision == 1
        assert gym.make(envs.ENV_IDS[family]).unwrapped.pedestrian_params.revision == 0


def test_a_drifted_frozen_suite_is_refused(monkeypatch):
    from envs import protocol

    monkeypatch.setattr(protocol, "suite_hash", lambda suite, offset=0: "0123456789abcdef")
    with pytest.raises(RuntimeError, match=r"frozen at hash .* new suite name"):
        protocol.check_frozen("dynanav85")


def test_the_layout_digest_ignores_last_bit_differences_but_not_real_changes():
    """The walkway patch lengths of warehouse 0 came out a last bit apart on another CPU;
    the digest must not see that, but must see a change a robot could feel (0.1 mm)."""
    import dataclasses

    import numpy as np

    from envs.layout import canonical
    from envs.protocol import episode_layout

    spec = next(s for s in suite_episodes("dynanav85") if s.family == "warehouse" and s.index == 0)
    lay = episode_layout(spec)
    patch = lay.terrain[-1]
    nudged = dataclasses.replace(
        lay,
        terrain=(*lay.terrain[:-1], dataclasses.replace(patch, sx=float(np.nextafter(patch.sx, np.inf)))),
    )
    moved = dataclasses.replace(
        lay, terrain=(*lay.terrain[:-1], dataclasses.replace(patch, sx=patch.sx + 1e-4))
    )
    assert nudged.terrain[-1].sx != patch.sx
    assert nudged.digest() == lay.digest()
    assert moved.digest() != lay.digest()
    assert canonical({"a": (np.float64(-0.0), np.int64(3), True, None)}) == {"a": [0.0, 3, True, None]}
    with pytest.raises(TypeError, match="set"):
        canonical({1, 2})
