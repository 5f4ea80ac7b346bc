"""The three queries of Section III-A as prompts a real VLM can answer.

Each prompt is a system message, a user text and an image: the frame with numbered boxes
(traversability and gap queries) or with the seven zones outlined (heading query). The
replies are JSON in the shapes `recast_policy.judge.parse` reads. Instructions longer than
`MAX_INSTRUCTION_CHARS` are cut (with a logged warning); at most `MAX_MARKS` boxes are drawn.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from recast_policy.acmap.config import CameraConfig
from recast_policy.judge.answer import NUM_ZONES
from recast_policy.judge.base import JudgeRequest
from recast_policy.judge.camera import frame_camera, goal_zone
from recast_policy.judge.marks import MAX_MARKS, draw_marks, draw_zones, select_marks

__all__ = [
    "MAX_INSTRUCTION_CHARS",
    "SYSTEM_PROMPT",
    "Prompt",
    "QueryPrompts",
    "build_prompts",
    "clean_instruction",
]

log = logging.getLogger(__name__)

MAX_INSTRUCTION_CHARS = 1000
_MAX_LABEL_CHARS = 48

SYSTEM_PROMPT = (
    "You are the visual judgment module of a legged robot that walks among people. You look at "
    "the robot's front camera image and judge the scene for navigation. Reply with one JSON object "
    "only, exactly in the requested shape, with no other text."
)

_TRAVERSABILITY = """{instruction}
The image is the robot's front camera view. {objects_intro}
{objects}
Surfaces to watch for: {terrain}.
Objects to watch for: {guide_objects}.

1. Name every ground surface you can see (use the words above where they fit) and score its
traversability from 0 (the robot must not walk on it) to 1 (preferred ground). Apply the user's
instruction: a surface the user forbids scores 0; if the user asks to stay on a surface, give
every other surface a low score.
2. For every numbered object, score its traversability from 0 (must not be touched; people
always 0) to 1 (can be walked over, like a flat rug); set "obstacle" to true when the robot must
go around it; set "radius" to a distance in metres only when the instruction asks to keep that
distance from the object, otherwise 0.
3. Under "keep_away", list every kind of object the instruction asks to keep a distance from,
with that distance in metres, whether or not one is in view (an empty list when there is none).
4. Under "yield_distance", give the distance in metres within which the instruction asks the
robot to give way to people, whether or not a person is in view (0 when it asks no yield).

Reply with this JSON:
{{"surfaces": [{{"label": "<surface>", "score": <0 to 1>}}],
 "objects": [{{"index": <number>, "label": "<what it is>", "score": <0 to 1>, "obstacle": <true or false>, \
"radius": <metres>}}],
 "keep_away": [{{"label": "<kind of object>", "distance": <metres>}}],
 "yield_distance": <metres>}}"""

_HEADING = """{instruction}
The image is the robot's front camera view, divided into {zones} vertical zones of equal width,
numbered 0 (far left) to {last} (far right).
The goal is {distance:.1f} m away, {where}.

Score every zone from 0 to 10 for heading that way: high only when walking through the zone
both leads toward the goal and is free, traversable ground that obeys the instruction; low for a
zone that leads away from the goal; 0 for a zone blocked by obstacles, people or forbidden ground.

Reply with this JSON:
{{"zones": [<zone 0>, <zone 1>, ..., <zone {last}>]}}"""

_GAPS = """{instruction}
The image is the robot's front camera view. {objects_intro}
{objects}

The robot is {width:.1f} m wide. Name the pairs of numbered objects with a passable gap between
them: free, walkable ground between the two, at least {min_gap:.1f} m wide. If the instruction
asks to pass between certain objects, include that pair when it is visible and also give it
as "through" (null otherwise). List under "named" every visible numbered object that is one
of the objects the instruction asks to pass between, even when its partner is not visible.
Under "pair_classes", name the kind of the objects the instruction asks to pass between,
whether or not one is in view (an empty list when it asks for none).

Reply with this JSON (an empty list when there is no such pair):
{{"gaps": [[<index>, <index>], ...], "through": [<index>, <index>] or null, "named": [<index>, ...], \
"pair_classes": ["<kind of object>", ...]}}"""


@dataclass(frozen=True)
class Prompt:
    """One query for a chat model: system text, user text and the image (H, W, 3) uint8 RGB."""

    query: str
    system: str
    text: str
    image: np.ndarray


@dataclass(frozen=True)
class QueryPrompts:
    """The three queries of one frame, and which detections carry a mark."""

    traversability: Prompt
    heading: Prompt
    gaps: Prompt
    marks: tuple[int, ...]
    instruction: str


def clean_instruction(text: str, max_chars: int = MAX_INSTRUCTION_CHARS) -> str:
    """The instruction with control characters turned into spaces, stripped, and cut to
    `max_chars` characters (a warning is logged when it is cut)."""
    t = "".join(ch if ch.isprintable() else " " for ch in str(text)).strip()
    if len(t) > max_chars:
        log.warning("instruction of %d characters cut to %d", len(t), max_chars)
        t = t[:max_chars].rstrip() + " ..."
    return t


def _instruction_line(text: str) -> str:
    return (
        f'User instruction: "{text}"' if text else "The user gave no instruction; just reach the goal safely."
    )


def _where(bearing: float, cam: CameraConfig) -> str:
    deg = math.degrees(math.atan2(math.sin(bearing), math.cos(bearing)))
    side = "left" if deg > 0 else "right"
    _, zone = goal_zone(bearing, cam, NUM_ZONES)
    if abs(deg) < 1.0:
        return f"straight ahead, in zone {zone}"
    if zone is not None:
        return f"{abs(deg):.0f} degrees to the {side}, in zone {zone}"
    if abs(deg) > 120.0:
        return f"behind the robot ({abs(deg):.0f} degrees to the {side}), outside the view"
    return f"{abs(deg):.0f} degrees to the {side}, outside the view on the {side}"


def build_prompts(
    request: JudgeRequest,
    *,
    max_marks: int = MAX_MARKS,
    max_instruction_chars: int = MAX_INSTRUCTION_CHARS,
    image_size: int = 448,
    robot_width: float = 0.5,
    min_gap: float = 0.9,
    camera: CameraConfig | None = None,
) -> QueryPrompts:
    """The traversability, heading and passable-gap prompts for one request.

    Args:
        request: frame, detections (mark k = detections[k]) and guide vocabulary.
        max_marks: most numbered boxes drawn (people first, then the largest).
        max_instruction_chars: the instruction is cut beyond this.
        image_size: the image's long side after upscaling, pixels.
        robot_width: the robot's width stated in the gap query, metres.
        min_gap: the narrowest passable gap stated in the gap query, metres.
        camera: the camera model for the goal's zone (default: from the frame).
    """
    frame, dets = request.frame, request.detections
    instruction = clean_instruction(frame.instruction, max_instruction_chars)
    marks = select_marks(dets, max_marks)
    if marks:
        intro = "Detected objects are outlined and numbered:"
        listing = "\n".join(f"  {k}: {str(dets[k].label)[:_MAX_LABEL_CHARS]}" for k in marks)
    else:
        intro = "No objects were detected."
        listing = ""
    rgb = np.asarray(frame.rgb)
    marked = draw_marks(rgb, dets, marks, image_size)
    line = _instruction_line(instruction)
    trav = _TRAVERSABILITY.format(
        instruction=line,
        objects_intro=intro,
        objects=listing,
        terrain=", ".join(request.guide.terrain) or "any",
        guide_objects=", ".join(request.guide.detector_labels()) or "any",
    )
    cam = camera or frame_camera(frame)
    goal = np.asarray(frame.goal, dtype=np.float64)
    distance = float(np.hypot(goal[0], goal[1])) if np.isfinite(goal).all() else float("nan")
    if math.isfinite(distance):
        where = _where(frame.goal_bearing, cam)
    else:
        distance, where = 0.0, "at an unknown bearing"
    heading = _HEADING.format(
        instruction=line, zones=NUM_ZONES, last=NUM_ZONES - 1, distance=distance, where=where
    )
    gaps = _GAPS.format(
        instruction=line, objects_intro=intro, objects=listing, width=robot_width, min_gap=min_gap
    )
    return QueryPrompts(
        traversability=Prompt("traversability", SYSTEM_PROMPT, trav, marked),
        heading=Prompt("heading", SYSTEM_PROMPT, heading, draw_zones(rgb, NUM_ZONES, image_size)),
        gaps=Prompt("gaps", SYSTEM_PROMPT, gaps, marked),
        marks=tuple(marks),
        instruction=instruction,
    )
