"""The privileged expert on explicit scenarios (the scenario API)."""

from __future__ import annotations

import pytest
from floors import drive, open_floor

from envs.layout import Body, Instruction, Pedestrian, SceneLayout
from envs.methods import make_method
from envs.nav_env import RecastNavEnv


def floor(**kw) -> SceneLayout:
    return open_floor(**{"goal": (9.0, 0.0), **kw})


def rollout(layout: SceneLayout, method: str = "expert", steps: int = 400) -> dict:
    metrics, extra = drive(method, layout, steps)
    return {**metrics, "ever_in_contact": extra["ever_in_contact"]} if metrics else extra["info"]


def test_the_expert_needs_the_environment():
    env = RecastNavEnv("office")
    obs, info = env.reset(options={"layout": floor()})
    with pytest.raises(ValueError, match="privileged"):
        make_method("expert").reset(obs, info, None)
    env.close()


def test_it_goes_round_a_wall_through_its_gap():
    walls = (
        Body("wall", 4.0, -2.75, 0.0, "box", (0.2, 4.5, 2.0), name="wall_1"),
        Body("wall", 4.0, 3.25, 0.0, "box", (0.2, 3.5, 2.0), name="wall_2"),
    )  # a 1.0 m gap at y = 0..1
    m = rollout(floor(bodies=walls))
    assert m["success"] and not m["ever_in_contact"] and not m["collision"]


def test_keep_away_is_kept_only_when_instructed():
    cart = Body("medical cart", 4.5, 0.7, 0.0, "box", (0.9, 0.6, 1.0), name="medical_cart_1")
    ins = Instruction(
        "keep_away", "Stay at least 1.0 m away from the medical cart.", objects=(cart.name,), distance=1.0
    )
    told = rollout(floor(bodies=(cart,), instruction=ins))
    blind = rollout(floor(bodies=(cart,), instruction=ins), method="expert_no_instruction")
    assert told["success"] and told["compliant"]
    assert blind["success"] and blind["compliant"] is False


def test_it_gets_out_of_the_way_of_someone_who_ignores_it():
    walker = Pedestrian(((9.0, 0.0), (-1.5, 0.0)), speed=1.2, ignores_robot=True, loop=False)
    m = rollout(floor(pedestrians=(walker,)))
    assert m["success"] and not m["collision"] and m["min_person_dist"] > 0.2


def test_the_constant_velocity_expert_is_the_expert_without_foresight():
    m = make_method("expert_cv")
    assert not m.p.simulate_people and m.p.w_future == 0.0 and m.use_instruction
    crossing = Pedestrian(((4.5, -3.0), (4.5, 3.0)), speed=1.0, ignores_robot=True, loop=False)
    assert rollout(floor(pedestrians=(crossing,)), method="expert_cv")["success"]


def test_make_method_rejects_options_the_method_does_not_take():
    with pytest.raises(ValueError, match=r"unknown method 'nope'; valid: "):
        make_method("nope")
    with pytest.raises(
        ValueError,
        match=r"method 'expert_cv' does not take the keyword options \['use_instruction'\] .*"
        r"expert: params, use_instruction; expert_cv: none;.* goal: v_max, w_max, k_turn",
    ):
        make_method("expert_cv", use_instruction=False)
    with pytest.raises(ValueError, match=r"method 'goal' does not take the keyword options \['vmax'\]"):
        make_method("goal", vmax=0.5)
    assert make_method("goal", v_max=0.5).v_max == 0.5
    assert make_method("expert", use_instruction=False).use_instruction is False
