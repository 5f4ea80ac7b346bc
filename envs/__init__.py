"""PyBullet Gymnasium environments for instruction-guided navigation among pedestrians.

`import envs` registers `recast_nav/Hospital-v0`, `recast_nav/Office-v0`,
`recast_nav/Warehouse-v0` and `recast_nav/Outdoor-v0` (the frozen `dynanav85` suite's
dynamics), and the same four as `-v1` (`ENV_IDS_V1`: the crowd's revision 1, see
`envs.nav_env`'s version history). The environments know nothing of the policy: they expose
observations and plain simulator data in `info`.
"""

from __future__ import annotations

import gymnasium as gym

from envs.layout import Body, Instruction, Pedestrian, SceneLayout, TerrainPatch
from envs.nav_env import RecastNavEnv
from envs.pedestrians import SocialForceParams

__all__ = [
    "ENV_IDS",
    "ENV_IDS_V1",
    "Body",
    "Instruction",
    "Pedestrian",
    "RecastNavEnv",
    "SceneLayout",
    "TerrainPatch",
]

ENV_IDS = {
    "hospital": "recast_nav/Hospital-v0",
    "office": "recast_nav/Office-v0",
    "warehouse": "recast_nav/Warehouse-v0",
    "outdoor": "recast_nav/Outdoor-v0",
}

ENV_IDS_V1 = {family: env_id.replace("-v0", "-v1") for family, env_id in ENV_IDS.items()}

for _family, _id in ENV_IDS.items():
    if _id not in gym.registry:
        gym.register(id=_id, entry_point="envs.nav_env:RecastNavEnv", kwargs={"family": _family})
    _id1 = ENV_IDS_V1[_family]
    if _id1 not in gym.registry:
        gym.register(
            id=_id1,
            entry_point="envs.nav_env:RecastNavEnv",
            kwargs={"family": _family, "pedestrians": SocialForceParams(revision=1)},
        )
