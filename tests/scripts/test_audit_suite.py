import math
import sys
from pathlib import Path

import pytest
from floors import open_floor

from envs.layout import Body, Instruction

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))

import audit_suite as MOD  # noqa: E402

WALLS = (
    Body("wall", 6.0, -4.0, 0.0, "box", (16.0, 0.2, 3.0), name="wall_1"),
    Body("wall", 6.0, 4.0, 0.0, "box", (16.0, 0.2, 3.0), name="wall_2"),
    Body("wall", -1.0, 0.0, math.pi / 2, "box", (8.0, 0.2, 3.0), name="wall_3"),
    Body("wall", 13.0, 0.0, math.pi / 2, "box", (8.0, 0.2, 3.0), name="wall_4"),
    Body("wall", 6.0, 1.0, math.pi / 2, "box", (2.0, 0.2, 3.0), name="wall_5"),  # an inner wall
)
PASS = Instruction("pass_between", "Pass between the two boxes.", objects=("box_1", "box_2"))


def pair(y2: float):
    return (
        Body("box", 4.0, 0.0, 0.0, "box", (0.5, 0.5, 0.8), name="box_1"),
        Body("box", 4.0, y2, 0.0, "box", (0.5, 0.5, 0.8), name="box_2"),
    )


def test_the_interior_lies_between_the_outer_walls_inner_faces():
    assert MOD.interior(open_floor(bodies=WALLS)) == pytest.approx((-0.9, 12.9, -3.9, 3.9))
    assert MOD.interior(open_floor(bodies=WALLS[:3])) is None  # a side without a wall: no room
    assert MOD.interior(open_floor()) is None


def test_a_named_object_beyond_a_wall_is_flagged_and_one_inside_is_not():
    inside = open_floor(bodies=WALLS + pair(2.0), instruction=PASS)
    assert MOD.named_outside(inside) == []
    beyond = open_floor(bodies=WALLS + pair(-4.3), instruction=PASS)  # behind wall_1's outer face
    flagged = MOD.named_outside(beyond)
    assert [f["object"] for f in flagged] == ["box_2"] and flagged[0]["xy"] == [4.0, -4.3]
    # Without walls, or without an instruction naming objects, nothing can be said.
    assert MOD.named_outside(open_floor(bodies=pair(-4.3), instruction=PASS)) == []
    assert MOD.named_outside(open_floor(bodies=WALLS + pair(-4.3))) == []


def test_bad_offsets_are_named():
    assert MOD._offsets("0-2,5") == [0, 1, 2, 5]
    with pytest.raises(Exception, match="offsets"):
        MOD._offsets("-1")
