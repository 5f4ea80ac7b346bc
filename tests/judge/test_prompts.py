import base64
import dataclasses
import logging

import cv2
import numpy as np
import pytest
from judge_scenes import Thing

from recast_policy.judge import DEFAULT_GUIDE, JudgeRequest, build_prompts
from recast_policy.judge.marks import MAX_MARKS, draw_marks, encode_image, select_marks
from recast_policy.judge.prompts import MAX_INSTRUCTION_CHARS, clean_instruction
from recast_policy.perception import Detection


def test_three_prompts_carry_the_query(scene):
    frame, dets = scene(
        [Thing("chair", 3.0, 0.8), Thing("person", 4.0, -1.0, 0.4, 1.7)],
        goal=(4.0, 4.0),
        instruction="Stay 1.5 m away from the chair.",
    )
    before = frame.rgb.copy()
    p = build_prompts(JudgeRequest(frame, dets))
    assert p.marks == (0, 1)
    for prompt in (p.traversability, p.heading, p.gaps):
        assert "Stay 1.5 m away from the chair." in prompt.text
        assert "JSON" in prompt.system
        assert prompt.image.dtype == np.uint8 and prompt.image.shape == (448, 448, 3)
    t = p.traversability.text
    assert "0: chair" in t and "1: person" in t and '"surfaces"' in t and '"objects"' in t
    assert all(word in t for word in DEFAULT_GUIDE.terrain) and "traffic cone" in t
    assert (
        "zone 0" in p.heading.text
        and "45 degrees to the left" in p.heading.text
        and '"zones"' in p.heading.text
    )
    assert '"gaps"' in p.gaps.text and "0: chair" in p.gaps.text
    # Marks are drawn on the image; the heading image shows the zones instead.
    plain = cv2.resize(frame.rgb, (448, 448), interpolation=cv2.INTER_LINEAR)
    assert np.abs(p.traversability.image.astype(int) - plain).sum() > 0
    assert not np.array_equal(p.heading.image, p.traversability.image)
    assert np.array_equal(frame.rgb, before)  # the input is not drawn on


def test_goal_descriptions(scene):
    for goal, words in [
        ((8.0, 0.0), "straight ahead, in zone 3"),
        ((2.0, -6.0), "to the right, outside the view on the right"),
        ((-6.0, 1.0), "behind the robot"),
        ((np.nan, 0.0), "unknown bearing"),
    ]:
        frame, _ = scene([], goal=goal)
        assert words in build_prompts(JudgeRequest(frame, [])).heading.text


def test_bad_inputs(scene, caplog):
    frame, dets = scene([Thing("chair", 3.0, 0.8)])
    long = dataclasses.replace(frame, instruction="Keep off the rug. " * 600)  # 10 800 characters
    with caplog.at_level(logging.WARNING):
        p = build_prompts(JudgeRequest(long, dets))
    assert "cut to" in caplog.text
    assert len(p.instruction) <= MAX_INSTRUCTION_CHARS + 4 and p.instruction.endswith("...")
    assert len(p.traversability.text) < 5000
    black = dataclasses.replace(frame, rgb=np.zeros_like(frame.rgb), depth=np.full_like(frame.depth, np.nan))
    blank = dataclasses.replace(frame, rgb=np.full_like(frame.rgb, 255))
    for f in (black, blank):
        p = build_prompts(JudgeRequest(f, dets))
        assert p.traversability.image.shape == (448, 448, 3)
    none = build_prompts(JudgeRequest(frame, []))
    assert none.marks == () and "No objects were detected." in none.traversability.text
    tiny = dataclasses.replace(frame, rgb=np.zeros((1, 1, 3), np.uint8), depth=np.zeros((1, 1), np.float32))
    assert build_prompts(JudgeRequest(tiny, dets)).traversability.image.shape[2] == 3
    assert clean_instruction("go\x00 left\n\tnow ") == "go  left  now"


def test_hundreds_of_objects_are_capped_people_first(scene, caplog):
    frame, _ = scene([])
    dets = [Detection("chair", (k % 200, 10, k % 200 + 5 + k % 7, 40)) for k in range(300)]
    dets[250] = Detection("person", (0, 0, 2, 2))  # tiny, but a person
    dets[5] = Detection("chair", (0, 0, float("inf"), 5))  # never marked
    with caplog.at_level(logging.WARNING):
        p = build_prompts(JudgeRequest(frame, dets))
    assert len(p.marks) == MAX_MARKS and 250 in p.marks and 5 not in p.marks
    assert list(p.marks) == sorted(p.marks)
    assert "marking only" in caplog.text
    listed = [line for line in p.traversability.text.splitlines() if line.startswith("  ") and ": " in line]
    assert len(listed) == MAX_MARKS
    assert select_marks(dets[:3]) == [0, 1, 2]
    img = draw_marks(frame.rgb, dets, p.marks, 224)
    assert img.shape == (224, 224, 3)


def test_encode_image_round_trip():
    rgb = np.zeros((20, 30, 3), np.uint8)
    rgb[..., 0] = 200
    for fmt in ("png", "jpeg"):
        url = encode_image(rgb, fmt)
        head, data = url.split(",", 1)
        assert head == f"data:image/{fmt};base64"
        dec = cv2.imdecode(np.frombuffer(base64.b64decode(data), np.uint8), cv2.IMREAD_COLOR)
        assert dec.shape == (20, 30, 3) and abs(int(dec[..., 2].mean()) - 200) < 5  # BGR: red last
    with pytest.raises(ValueError):
        encode_image(rgb, "gif")
    with pytest.raises(ValueError):
        encode_image(np.zeros((4, 4), np.uint8))
