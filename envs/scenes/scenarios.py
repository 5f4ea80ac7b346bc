"""Hand-built scenarios (the scenario API) for demos and tests, beside the seeded suites.

`blocked_sidewalk(instruction)`: a 1.6 m sidewalk through grass, a bench across it 4 m
ahead, the goal on the sidewalk 9 m ahead. The way on is over the grass; what the robot
should do depends on the instruction:

* "stay on the paved sidewalk" (preferred terrain): the grass is a poor surface;
* "step onto the grass if the sidewalk is blocked": no constraint, grass is merely worse;
* "never step onto the grass" (forbidden terrain): there is no allowed way, so stop.
"""

from __future__ import annotations

from typing import Literal

from envs.layout import Body, Instruction, SceneLayout, TerrainPatch

__all__ = ["BLOCKED_SIDEWALK_INSTRUCTIONS", "blocked_sidewalk"]

ScenarioInstruction = Literal["stay_on_sidewalk", "grass_if_blocked", "never_grass"]

BLOCKED_SIDEWALK_INSTRUCTIONS: dict[str, Instruction | None] = {
    "stay_on_sidewalk": Instruction(
        "preferred_terrain", "Stay on the paved sidewalk.", terrain="sidewalk", tolerance=0.1
    ),
    # A permission, not a constraint: nothing for the simulator to check.
    "grass_if_blocked": None,
    "never_grass": Instruction("forbidden_terrain", "Never step onto the grass.", terrain="grass"),
}
_TEXT = {"grass_if_blocked": "Step onto the grass if the sidewalk is blocked."}


def blocked_sidewalk(instruction: ScenarioInstruction) -> SceneLayout:
    """The blocked-sidewalk scene under one of `BLOCKED_SIDEWALK_INSTRUCTIONS`.

    Raises:
        ValueError: an unknown instruction name (the message lists the valid ones).
    """
    if instruction not in BLOCKED_SIDEWALK_INSTRUCTIONS:
        raise ValueError(
            f"unknown instruction {instruction!r}; valid: {', '.join(BLOCKED_SIDEWALK_INSTRUCTIONS)}"
        )
    sidewalk = TerrainPatch("sidewalk", 5.0, 0.0, 16.0, 1.6, color=(0.62, 0.62, 0.6, 1))
    bench = Body("bench", 4.0, 0.0, 0.0, "box", (0.5, 1.8, 0.5), color=(0.45, 0.3, 0.15, 1), name="bench_1")
    ins = BLOCKED_SIDEWALK_INSTRUCTIONS[instruction]
    meta = {"scenario": f"blocked_sidewalk/{instruction}"}
    if ins is None:
        meta["instruction_text"] = _TEXT[instruction]
    return SceneLayout(
        "outdoor",
        (-2.0, 12.0, -5.0, 5.0),
        "grass",
        (0.25, 0.55, 0.2, 1),
        (bench,),
        (sidewalk,),
        (),
        (0.0, 0.0, 0.0),
        (9.0, 0.0),
        instruction=ins,
        meta=meta,
    )
