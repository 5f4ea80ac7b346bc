"""An open office floor for scenario tests (the scenario API), shared by the env and runtime tests."""

from __future__ import annotations

import dataclasses

from envs.layout import SceneLayout


def open_floor(**kw) -> SceneLayout:
    """A 16 x 10 m carpet floor with nothing on it, start at the origin facing +x, goal at
    (8, 0); keyword arguments replace fields of the layout."""
    base = SceneLayout(
        "office",
        (-2.0, 14.0, -5.0, 5.0),
        "carpet",
        (0.5, 0.3, 0.3, 1),
        (),
        (),
        (),
        (0.0, 0.0, 0.0),
        (8.0, 0.0),
    )
    return dataclasses.replace(base, **kw)


def drive(method: str, layout: SceneLayout, steps: int) -> tuple[dict, dict]:
    """Run a registered method (`envs.methods.make_method`) on `layout` in the office env for up
    to `steps` steps. Returns `(episode_metrics or {} when it has not ended, extras)` with
    extras `ever_in_contact`, `final_pose` and the last `info`."""
    from envs.methods import make_method
    from envs.nav_env import RecastNavEnv

    env = RecastNavEnv("office")
    m = make_method(method)
    obs, info = env.reset(options={"layout": layout})
    m.reset(obs, info, env)
    touched = False
    for _ in range(steps):
        obs, _, term, trunc, info = env.step(m.act(obs, info))
        touched |= bool(info["in_contact"])
        if term or trunc:
            break
    env.close()
    return info.get("episode_metrics", {}), {
        "ever_in_contact": touched,
        "final_pose": obs["pose"],
        "info": info,
    }
