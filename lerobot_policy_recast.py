"""LeRobot plugin entry point: LeRobot imports `lerobot_policy_*` distributions by name."""

import recast_policy  # noqa: F401  (registers the policy with LeRobot on import)
