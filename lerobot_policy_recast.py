"""LeRobot plugin entry point: LeRobot imports `lerobot_policy_*` distributions by name.

For now importing this module only imports the `recast_policy` package (the AC map core,
the judge and grounding backends, the scheduler and the training-free MPC navigator live
there); it registers nothing with LeRobot, since the LeRobot policy class (`RecastPolicy`)
does not exist yet. Registration with LeRobot comes with that policy class.
"""

import recast_policy  # noqa: F401  (the package; nothing is registered with LeRobot yet)
