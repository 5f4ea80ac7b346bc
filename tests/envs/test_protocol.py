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

    assert check_frozen("dynanav85") == FROZEN["dynanav85"]


def test_a_drifted_frozen_suite_is_refused(monkeypatch):
    from envs import protocol

    monkeypatch.setattr(protocol, "suite_hash", lambda suite, offset=0: "0123456789abcdef")
    with pytest.raises(RuntimeError, match=r"frozen at hash .* new suite name"):
        protocol.check_frozen("dynanav85")
