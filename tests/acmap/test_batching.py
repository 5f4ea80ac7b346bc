"""Batching of the component maps (Section III-A, Eq. 1): a batch of different frames, each
padded to the batch's object count, gives each frame's own map."""

import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from recast_policy.acmap import (
    ACMapConfig,
    GapPairs,
    ObjectSet,
    collision_map_bev,
    collision_map_image,
    gap_map_bev,
    gap_map_image,
    terrain_map,
)
from recast_policy.acmap.gap import object_half_widths

CFG = ACMapConfig.preset("sim")
CAM, BEV = CFG.camera, CFG.bev
KW = dict(radius=CFG.radius, half_width=CFG.robot_half_width, skirt_sigma=CFG.collision_skirt_sigma)


def _frame_objects(g: torch.Generator, o: int) -> dict[str, torch.Tensor]:
    """O objects ahead of the robot with random boxes, ground points, scores and flags."""
    x = 1.5 + 6.0 * torch.rand(o, generator=g)
    y = (torch.rand(o, generator=g) - 0.5) * 4.0
    u0 = torch.rand(o, generator=g) * 180.0
    v1 = 120.0 + torch.rand(o, generator=g) * 100.0
    w = 5.0 + torch.rand(o, generator=g) * 40.0
    return {
        "boxes": torch.stack([u0, v1 - 30.0, u0 + w, v1], -1),
        "ground_xy": torch.stack([x, y], -1),
        "scores": torch.rand(o, generator=g),
        "obstacle": torch.rand(o, generator=g) > 0.3,
        "radius": torch.where(torch.rand(o, generator=g) > 0.7, torch.rand(o, generator=g), torch.zeros(o)),
    }


def _batch(frames: list[dict[str, torch.Tensor]]) -> ObjectSet:
    """Frames stacked into one batch, padded to the largest object count with masked rows."""
    o = max(f["scores"].shape[0] for f in frames)

    def pad(t: torch.Tensor, fill: float | bool) -> torch.Tensor:
        extra = o - t.shape[0]
        return torch.cat([t, torch.full((extra, *t.shape[1:]), fill, dtype=t.dtype)]) if extra else t

    mask = torch.stack([pad(torch.ones(f["scores"].shape[0], dtype=torch.bool), False) for f in frames])
    return ObjectSet(
        torch.stack([pad(f["boxes"], 0.0) for f in frames]),
        torch.stack([pad(f["ground_xy"], 0.0) for f in frames]),
        torch.stack([pad(f["scores"], 0.0) for f in frames]),
        torch.stack([pad(f["obstacle"], False) for f in frames]),
        torch.stack([pad(f["radius"], 0.0) for f in frames]),
        mask,
    )


def _pairs(counts: list[int], p: int) -> GapPairs:
    """Up to `p` pairs (i, i + 1) per frame over its own objects, padded."""
    pairs, mask = (
        torch.zeros(len(counts), p, 2, dtype=torch.long),
        torch.zeros(len(counts), p, dtype=torch.bool),
    )
    for b, n in enumerate(counts):
        for k in range(min(p, n - 1)):
            pairs[b, k] = torch.tensor([k, k + 1])
            mask[b, k] = True
    return GapPairs(pairs, mask)


@given(st.integers(0, 10_000), st.lists(st.integers(0, 5), min_size=2, max_size=3))
@settings(max_examples=25, deadline=None)
def test_collision_and_gap_maps_of_a_padded_batch_are_each_frames_own(seed, counts):
    g = torch.Generator().manual_seed(seed)
    frames = [_frame_objects(g, n) for n in counts]
    batch = _batch(frames)
    gaps = _pairs(counts, 2)
    hw = object_half_widths(batch, CAM)
    maps = {
        "collision_bev": collision_map_bev(batch, BEV, **KW),
        "collision_image": collision_map_image(batch, CAM, **KW),
        "gap_image": gap_map_image(batch, gaps, CAM.height, CAM.width, gamma=CFG.gamma),
        "gap_bev": gap_map_bev(batch, gaps, hw, BEV, gamma=CFG.gamma),
    }
    for b, n in enumerate(counts):
        one = _batch([frames[b]]) if n else ObjectSet.empty(1)
        one_gaps = (
            _pairs([n], 2)
            if n > 1
            else GapPairs(torch.zeros(1, 0, 2, dtype=torch.long), torch.zeros(1, 0, dtype=torch.bool))
        )
        own = {
            "collision_bev": collision_map_bev(one, BEV, **KW),
            "collision_image": collision_map_image(one, CAM, **KW),
            "gap_image": gap_map_image(one, one_gaps, CAM.height, CAM.width, gamma=CFG.gamma),
            "gap_bev": gap_map_bev(one, one_gaps, object_half_widths(one, CAM), BEV, gamma=CFG.gamma),
        }
        for name, m in maps.items():
            assert torch.allclose(m[b], own[name][0], atol=1e-6), (name, b, n)


@given(st.integers(0, 10_000), st.integers(2, 3), st.integers(1, 5))
@settings(max_examples=25, deadline=None)
def test_terrain_map_of_a_batch_is_each_frames_own(seed, b, c):
    g = torch.Generator().manual_seed(seed)
    probs = torch.rand(b, c, 32, 40, generator=g)
    probs = probs / probs.sum(1, keepdim=True)
    scores = torch.rand(b, c, generator=g)
    label_mask = torch.rand(b, c, generator=g) > 0.2
    out = terrain_map(probs, scores, label_mask, sigma=1.5, min_prob=0.3, unlabelled_score=0.1)
    for i in range(b):
        own = terrain_map(
            probs[i : i + 1],
            scores[i : i + 1],
            label_mask[i : i + 1],
            sigma=1.5,
            min_prob=0.3,
            unlabelled_score=0.1,
        )
        assert torch.allclose(out[i], own[0], atol=1e-6)
