"""A fingerprint of the frozen suites' dynamics: four episodes driven by `goal` for 10 s.

The suite hash covers the layouts and the parameters the dynamics read (`dynamics_definition`),
not the code. This fingerprint covers the code too: the robot's footprint and blocking, the
crowd's forces and spawning, and the metrics' record. dynanav85r1's office 13 holds a person
held back from a spawn someone stands on (revision 1) and a collision with a person during a
sustained contact. Regenerate it only with a new suite:

    python tests/envs/fingerprint_helpers.py --write
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

PATH = Path(__file__).parent / "data" / "fingerprint.json"
EPISODES = (
    ("dynanav85", "hospital", 1),
    ("dynanav85", "warehouse", 4),
    ("dynanav85r1", "hospital", 1),
    ("dynanav85r1", "office", 13),
)
STEPS = 100


def fingerprint() -> dict:
    from envs.methods import make_method
    from envs.protocol import episode_env, episode_layout, suite_episodes

    out = {}
    for suite, family, index in EPISODES:
        spec = next(s for s in suite_episodes(suite, 0) if (s.family, s.index) == (family, index))
        env = episode_env(spec)
        method = make_method("goal")
        obs, info = env.reset(options={"layout": episode_layout(spec)})
        method.reset(obs, info, None)
        poses = []
        for k in range(STEPS):
            obs, _, term, trunc, info = env.step(method.act(obs, info))
            if k % 10 == 9:
                st = env.state  # the heading as a unit vector: a yaw near +-pi has two spellings
                poses.append([round(float(v), 2) for v in (st.x, st.y, np.cos(st.yaw), np.sin(st.yaw))])
            if term or trunc:
                break
        m = env.monitor
        rec = m.summary(env.state, env.success)
        out[f"{suite}/{family}/{index}"] = {
            "record": {
                k: round(v, 2) if isinstance(v, float) else v
                for k, v in rec.items()
                if k in ("success", "NE", "SPL", "collision", "compliant", "violation", "min_person_dist")
            },
            "robot": poses,
            "people": np.round(env.crowd.pos, 1).tolist(),
            "started": env.crowd.started.tolist(),
            "collisions": [(c["kind"], c.get("person"), c["t"]) for c in m.collisions],
            "exposure": round(m.exposure, 1),
            "path_length": round(m.path_length, 2),
        }
        env.close()
    return json.loads(json.dumps(out))


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        raise SystemExit("usage: python tests/envs/fingerprint_helpers.py --write")
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    PATH.write_text(json.dumps(fingerprint(), indent=1) + "\n")
    print(f"wrote {PATH}")
