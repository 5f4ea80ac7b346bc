"""A synthetic, geometrically consistent scene for the demo, the benchmark and tests.

Nothing here is a stand-in for the method: it only fabricates the *grounding outputs*
(segmentation probabilities, boxes, ground points) and the *judge answers* that a real
frame would produce, laid out through the same camera model the map core uses. The scene:
a paved sidewalk straight ahead flanked by grass, a gravel patch, two stones with a
passable gap, a traffic cone, a bench and a person.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from recast_policy.acmap.camera import pixel_centres, pixel_to_ground, project_points
from recast_policy.acmap.config import ACMapConfig
from recast_policy.acmap.objects import GapPairs, ObjectSet

__all__ = ["SyntheticScene", "synthetic_scene"]


@dataclass(frozen=True)
class SyntheticScene:
    """Grounding outputs and judge answers of one synthetic frame, batched as B = 1."""

    labels: list[str]
    probs: torch.Tensor  # (1, C, H, W)
    label_scores: torch.Tensor  # (1, C)
    object_labels: list[str]
    objects: ObjectSet
    zone_scores: torch.Tensor  # (1, 7)
    gaps: GapPairs
    goal: torch.Tensor  # (1, 2) body frame


# (label, x, y, half-width m, height m, traversability, obstacle)
_OBJECTS = [
    ("stone", 4.0, 0.75, 0.25, 0.4, 0.0, True),
    ("stone", 4.0, -0.75, 0.25, 0.4, 0.0, True),
    ("traffic cone", 2.5, 1.6, 0.15, 0.5, 0.1, True),
    ("bench", 6.5, -2.2, 0.8, 0.5, 0.0, True),
    ("person", 7.5, 1.2, 0.25, 1.7, 0.0, True),
]


def _surface(xy: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """Surface index per pixel: 0 sidewalk, 1 grass, 2 gravel, 3 building (above horizon)."""
    x, y = xy[..., 0], xy[..., 1]
    idx = torch.where(y.abs() <= 1.2, 0, 1)
    gravel = (x > 5.0) & (x < 8.0) & (y > 1.2) & (y < 3.5)
    idx = torch.where(gravel, 2, idx)
    far = torch.linalg.norm(xy, dim=-1) > 12.0
    return torch.where(valid & ~far, idx, 3)


def synthetic_scene(
    cfg: ACMapConfig | None = None, *, goal: tuple[float, float] = (9.0, 0.5)
) -> SyntheticScene:
    """Build the scene for the camera of `cfg` (default: the `sim` preset)."""
    cfg = cfg or ACMapConfig.preset("sim")
    cam = cfg.camera
    labels = ["sidewalk", "grass", "gravel", "building"]
    label_scores = torch.tensor([[1.0, 0.5, 0.7, 0.0]])
    xy, valid = pixel_to_ground(pixel_centres(cam), cam)
    surf = _surface(xy, valid)
    onehot = torch.nn.functional.one_hot(surf, len(labels)).permute(2, 0, 1).to(torch.float32)
    probs = (0.8 * onehot + 0.2 / len(labels))[None]

    boxes, ground, scores, flags = [], [], [], []
    for _, x, y, hw, hgt, s, obstacle in _OBJECTS:
        corners = torch.tensor(
            [[x - hw, y + sy * hw, z] for sy in (-1, 1) for z in (0.0, hgt)], dtype=torch.float32
        )
        uv, _ = project_points(corners, cam)
        boxes.append([uv[:, 0].min(), uv[:, 1].min(), uv[:, 0].max(), uv[:, 1].max()])
        ground.append([x, y])
        scores.append(s)
        flags.append(obstacle)
    o = len(_OBJECTS)
    objects = ObjectSet(
        boxes=torch.tensor(boxes)[None],
        ground_xy=torch.tensor(ground)[None],
        scores=torch.tensor(scores)[None],
        obstacle=torch.tensor(flags)[None],
        radius=torch.zeros(1, o),
        mask=torch.ones(1, o, dtype=torch.bool),
    )
    gaps = GapPairs(torch.tensor([[[0, 1]]]), torch.ones(1, 1, dtype=torch.bool))
    zone_scores = torch.tensor([[1.0, 2.0, 5.0, 9.0, 7.0, 3.0, 1.0]])
    return SyntheticScene(
        labels=labels,
        probs=probs,
        label_scores=label_scores,
        object_labels=[ob[0] for ob in _OBJECTS],
        objects=objects,
        zone_scores=zone_scores,
        gaps=gaps,
        goal=torch.tensor([goal], dtype=torch.float32),
    )
