import importlib.metadata
import sys

from lerobot.utils.import_utils import register_third_party_plugins


def test_lerobot_discovers_the_distribution_as_a_policy_plugin():
    names = {d.metadata.get("Name") for d in importlib.metadata.distributions()}
    assert "lerobot_policy_recast" in names
    sys.modules.pop("lerobot_policy_recast", None)
    register_third_party_plugins()
    assert "lerobot_policy_recast" in sys.modules
    assert "recast_policy" in sys.modules
