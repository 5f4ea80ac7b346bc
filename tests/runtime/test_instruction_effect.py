"""The instruction changes what RECAST-MPC does in the same scene (scripts/demo_instruction.py)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _demo():
    spec = importlib.util.spec_from_file_location("demo_instr", ROOT / "scripts" / "demo_instruction.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses resolve their module by name
    spec.loader.exec_module(mod)
    return mod


def test_same_scene_different_instructions_different_paths_and_forbidding_every_way_stops():
    demo = _demo()
    permissive = demo.run_scenario("grass_if_blocked", seconds=25.0)
    strict = demo.run_scenario("stay_on_sidewalk", seconds=25.0)
    # the demo's own 45 s: with nowhere to go, the robot searches once (a turn, a back-off and
    # a last approach to the blockage, all off the grass) before it holds still. The search
    # was over by 30 s on the machines of sessions 1 to 12 but still under way at 30 s on
    # session 13's AMD EPYC (the closed loop's last bits differ between CPUs), where it
    # held by 40 s. Since session 20 the route memory records only judged ground
    # (`NavigatorConfig.unnamed_ground`), which adds one more short approach: it holds from
    # 38 s on, so the last 5 s before 40 s still hold a move of more than 0.3 m.
    forbidden = demo.run_scenario("never_grass", seconds=45.0)
    # "step onto the grass if the sidewalk is blocked": around the bench over the grass
    assert permissive["success"] and permissive["on_grass"] > 0.1 and not permissive["collision"]
    # "stay on the paved sidewalk": a different path, which never leaves the pavement
    assert strict["on_grass"] == 0.0 and not strict["success"]
    # "never step onto the grass" with the pavement blocked: it stops short, off the grass
    assert forbidden["stopped"] and forbidden["on_grass"] == 0.0 and forbidden["max_x"] < 4.0 - 0.25 - 0.2
    assert not forbidden["collision"]


def test_unknown_scenario_instruction_lists_the_valid_ones():
    from envs.scenes.scenarios import blocked_sidewalk

    with pytest.raises(ValueError, match="stay_on_sidewalk"):
        blocked_sidewalk("fly")
