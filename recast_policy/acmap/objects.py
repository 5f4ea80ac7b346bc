"""Per-frame object and gap-pair tensors shared by M^C and M^P (padded, batched)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import torch

from recast_policy.acmap._checks import check_finite, check_shape

__all__ = ["GapPairs", "ObjectSet"]


@dataclass(frozen=True)
class ObjectSet:
    """Detected objects with the judge's verdicts, padded to O per sample.

    Attributes:
        boxes: (B, O, 4) pixel boxes (u0, v0, u1, v1); may extend outside the image.
        ground_xy: (B, O, 2) body-frame ground point of each box (bottom centre + depth).
        scores: (B, O) traversability s_i in [0, 1] (0: must not be touched).
        obstacle: (B, O) bool, the traversability query's obstacle flag.
        radius: (B, O) optional per-object hole radius in metres (0: the config's R); the
            hole uses max(R, radius) before the robot half-width inflation.
        mask: (B, O) bool, False for padding.
    """

    boxes: torch.Tensor
    ground_xy: torch.Tensor
    scores: torch.Tensor
    obstacle: torch.Tensor
    radius: torch.Tensor
    mask: torch.Tensor

    def __post_init__(self) -> None:
        check_shape(self.boxes, "boxes", 3, (None, 4))
        b, o = self.boxes.shape[:2]
        check_shape(self.ground_xy, "ground_xy", 3, (o, 2))
        for name in ("scores", "obstacle", "radius", "mask"):
            t = getattr(self, name)
            if tuple(t.shape) != (b, o):
                raise ValueError(f"{name} must have shape {(b, o)}, got {tuple(t.shape)}")
        if tuple(self.ground_xy.shape[:1]) != (b,):
            raise ValueError(f"ground_xy batch {self.ground_xy.shape[0]} != boxes batch {b}")
        for name in ("boxes", "ground_xy", "scores", "radius"):
            check_finite(getattr(self, name), name)
        valid_scores = self.scores[self.mask]
        if bool(((valid_scores < 0) | (valid_scores > 1)).any()):
            raise ValueError("scores must lie in [0, 1]")
        if bool((self.radius < 0).any()):
            raise ValueError("radius must be >= 0")

    @classmethod
    def single(
        cls,
        ground_xy: Sequence[Sequence[float]],
        scores: Sequence[float],
        *,
        boxes: Sequence[Sequence[float]] | None = None,
        obstacle: Sequence[bool] | None = None,
        radius: Sequence[float] | None = None,
    ) -> ObjectSet:
        """A batch of one frame from plain lists (boxes default to empty boxes at (0, 0))."""
        o = len(scores)
        g = torch.tensor(ground_xy, dtype=torch.float32).reshape(1, o, 2)
        bx = (
            torch.zeros(1, o, 4)
            if boxes is None
            else torch.tensor(boxes, dtype=torch.float32).reshape(1, o, 4)
        )
        ob = torch.ones(1, o, dtype=torch.bool) if obstacle is None else torch.tensor(obstacle).reshape(1, o)
        rad = torch.zeros(1, o) if radius is None else torch.tensor(radius, dtype=torch.float32).reshape(1, o)
        sc = torch.tensor(scores, dtype=torch.float32).reshape(1, o)
        return cls(bx, g, sc, ob.bool(), rad, torch.ones(1, o, dtype=torch.bool))

    @classmethod
    def empty(cls, batch: int) -> ObjectSet:
        """A batch with no objects (M^C = 0 everywhere)."""
        z = torch.zeros(batch, 0)
        return cls(torch.zeros(batch, 0, 4), torch.zeros(batch, 0, 2), z, z.bool(), z, z.bool())

    @property
    def batch(self) -> int:
        return self.boxes.shape[0]


@dataclass(frozen=True)
class GapPairs:
    """Passable-gap pairs as indices into an `ObjectSet`.

    Attributes:
        pairs: (B, P, 2) long object indices.
        mask: (B, P) bool, False for padding.
    """

    pairs: torch.Tensor
    mask: torch.Tensor

    def __post_init__(self) -> None:
        check_shape(self.pairs, "pairs", 3, (None, 2))
        if tuple(self.mask.shape) != tuple(self.pairs.shape[:2]):
            raise ValueError(
                f"mask must have shape {tuple(self.pairs.shape[:2])}, got {tuple(self.mask.shape)}"
            )

    @classmethod
    def empty(cls, batch: int) -> GapPairs:
        return cls(torch.zeros(batch, 0, 2, dtype=torch.long), torch.zeros(batch, 0, dtype=torch.bool))

    def validate(self, objects: ObjectSet) -> None:
        """Raise `ValueError` for an index out of range, a padding object, or a self-pair."""
        if self.pairs.shape[0] != objects.batch:
            raise ValueError(f"pairs batch {self.pairs.shape[0]} != objects batch {objects.batch}")
        p = self.pairs[self.mask]
        if p.numel() == 0:
            return
        o = objects.boxes.shape[1]
        if bool(((p < 0) | (p >= o)).any()):
            raise ValueError(f"pairs holds an object index outside [0, {o})")
        if bool((p[:, 0] == p[:, 1]).any()):
            raise ValueError("pairs holds a gap between an object and itself")
        bidx = torch.arange(objects.batch)[:, None].expand_as(self.mask)[self.mask]
        if not bool(objects.mask[bidx, p[:, 0]].all() & objects.mask[bidx, p[:, 1]].all()):
            raise ValueError("pairs refers to a padding (masked) object")
