import json

from fingerprint_helpers import PATH, fingerprint


def test_the_frozen_suites_dynamics_are_unchanged():
    """The suites' episodes as `goal` drives them (`tests/envs/fingerprint_helpers.py`): a change here that
    the suite hash did not catch (the footprint, blocking, forces, spawning, the metrics' code)
    changes a frozen suite and needs a new suite name."""
    assert fingerprint() == json.loads(PATH.read_text())
