"""Shared finishing of the world-frame comparison figures (`fig_*.py` scripts)."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt


def finish_side_by_side(fig: plt.Figure, axes, title: str, out: str, dpi: int) -> Path:
    """Label a row of world-frame panels (x, y in metres; the legend beside the last one),
    title the figure and save it to `out` (parents created)."""
    axes[0].set_ylabel("y (m)")
    axes[-1].legend(loc="center left", bbox_to_anchor=(1.02, 0.5), fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    print(f"wrote {path}")
    return path
