"""Pictures of AC maps: the four components, the composite and the BEV scoring map.

Matplotlib is imported lazily with the Agg backend so the library never needs a display.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch

from recast_policy.acmap.config import BEVConfig
from recast_policy.acmap.maps import FrameMaps

__all__ = ["plot_acmap_panel"]


def _bev_extent(bev: BEVConfig) -> tuple[float, float, float, float]:
    # Displayed with forward (x) up and left (y) to the left: imshow of grid.T flipped.
    return (bev.y_max, bev.y_min, bev.x_min, bev.x_max)


def plot_acmap_panel(
    maps: FrameMaps,
    bev: BEVConfig,
    path: str | Path,
    *,
    labels_image: np.ndarray | None = None,
    candidates: torch.Tensor | None = None,
    chosen: int | None = None,
    title: str = "",
) -> Path:
    """Write a figure with M^T, M^C, M^H, M^P, M_in and M_score (+ candidates) to `path`.

    `labels_image` (H, W, 3) uint8 is shown first when given (e.g. a colour-coded
    segmentation); `candidates` (K, H, 2) body-frame waypoints are drawn on the BEV map in
    grey, the `chosen` one in green.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels: list[tuple[str, np.ndarray, tuple[float, float]]] = []
    comps: Sequence[tuple[str, torch.Tensor | None, tuple[float, float]]] = (
        ("terrain $M^T$", maps.terrain, (0, 1)),
        ("collision $M^C$", maps.collision, (0, 1)),
        ("heading $M^H$", maps.heading, (0, 1)),
        ("gap $M^P$", maps.gap, (1, 1.3)),
        ("composite $M_{in}$ (Eq. 2)", maps.m_in, (0, 1)),
    )
    for name, t, rng in comps:
        if t is not None:
            panels.append((name, t[0].detach().cpu().numpy(), rng))
    n = len(panels) + 1 + (labels_image is not None)
    fig, axes = plt.subplots(1, n, figsize=(3.1 * n, 3.6))
    ax_iter = iter(axes)
    if labels_image is not None:
        ax = next(ax_iter)
        ax.imshow(labels_image)
        ax.set_title("frame (segmentation)")
        ax.axis("off")
    for name, img, (lo, hi) in panels:
        ax = next(ax_iter)
        im = ax.imshow(img, cmap="viridis", vmin=lo, vmax=hi)
        ax.set_title(name)
        ax.axis("off")
        fig.colorbar(im, ax=ax, fraction=0.046, pad=0.02)
    ax = next(ax_iter)
    score = maps.score[0].detach().cpu().numpy()
    shown = np.where(maps.coverage.cpu().numpy(), score, np.nan)
    im = ax.imshow(shown[::-1, ::-1], cmap="magma", extent=_bev_extent(bev), vmin=0)
    ax.set_title("$M_{score}$ in BEV (Eq. 5)")
    ax.set_xlabel("y (m, left)")
    ax.set_ylabel("x (m, forward)")
    fig.colorbar(im, ax=ax, fraction=0.046, pad=0.02)
    if candidates is not None:
        c = candidates.detach().cpu().numpy()
        for k in range(c.shape[0]):
            pts = np.concatenate([np.zeros((1, 2)), c[k]], axis=0)
            good = k == chosen
            ax.plot(
                pts[:, 1],
                pts[:, 0],
                color="lime" if good else "0.7",
                lw=2.2 if good else 1.0,
                zorder=3 if good else 2,
            )
    ax.plot([0], [0], marker="^", color="cyan", ms=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
