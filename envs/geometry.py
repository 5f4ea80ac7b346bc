"""2-D footprint geometry of the world: signed distances to boxes and discs, batched in numpy.

PyBullet renders the scene; contacts, blocking and the expert's occupancy are decided on
these exact 2-D footprints (every body in these scenes is a vertical prism), which keeps a
step cheap and bit-for-bit deterministic.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy.ndimage import distance_transform_edt

__all__ = ["Footprints", "segment_blocked"]


@dataclass(frozen=True)
class Footprints:
    """Oriented boxes (cx, cy, hx, hy, yaw) and discs (cx, cy, r) of the static obstacles."""

    boxes: np.ndarray  # (M, 5)
    discs: np.ndarray  # (D, 3)

    @classmethod
    def empty(cls) -> Footprints:
        return cls(np.zeros((0, 5)), np.zeros((0, 3)))

    def sdf_each(self, pts: np.ndarray) -> np.ndarray:
        """(N, M + D) signed distance of points (N, 2) to every footprint (negative inside)."""
        pts = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
        out = []
        if len(self.boxes):
            b = self.boxes
            d = pts[:, None, :] - b[None, :, :2]
            c, s = np.cos(b[:, 4]), np.sin(b[:, 4])
            lx = c * d[..., 0] + s * d[..., 1]
            ly = -s * d[..., 0] + c * d[..., 1]
            qx = np.abs(lx) - b[:, 2]
            qy = np.abs(ly) - b[:, 3]
            outside = np.hypot(np.maximum(qx, 0), np.maximum(qy, 0))
            inside = np.minimum(np.maximum(qx, qy), 0)
            out.append(outside + inside)
        if len(self.discs):
            dd = self.discs
            out.append(np.hypot(pts[:, None, 0] - dd[:, 0], pts[:, None, 1] - dd[:, 1]) - dd[:, 2])
        if not out:
            return np.full((len(pts), 0), np.inf)
        return np.concatenate(out, axis=1)

    def sdf(self, pts: np.ndarray) -> np.ndarray:
        """(N,) signed distance to the nearest footprint (inf when there is none)."""
        each = self.sdf_each(pts)
        return each.min(axis=1) if each.shape[1] else np.full(each.shape[0], np.inf)

    def distance_grid(self, x0: float, y0: float, res: float, shape: tuple[int, int]) -> np.ndarray:
        """(ny, nx) approximate distance (m) from each cell centre to the nearest footprint.

        Footprints are rasterised at `res` and a Euclidean distance transform measures the rest:
        exact to about one cell, and ~100x faster than `sdf` over a whole grid. Cells inside a
        footprint read 0.
        """
        ny, nx = shape
        occ = np.zeros((ny, nx), np.uint8)

        def to_px(pts: np.ndarray) -> np.ndarray:
            return np.round(
                np.stack([(pts[:, 0] - x0) / res - 0.5, (pts[:, 1] - y0) / res - 0.5], 1) * 16
            ).astype(np.int32)

        for cx, cy, hx, hy, yaw in self.boxes:
            c, s = np.cos(yaw), np.sin(yaw)
            corners = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
            pts = np.stack(
                [cx + c * corners[:, 0] - s * corners[:, 1], cy + s * corners[:, 0] + c * corners[:, 1]], 1
            )
            cv2.fillPoly(occ, [to_px(pts)], 1, lineType=cv2.LINE_8, shift=4)
        for cx, cy, r in self.discs:
            centre = to_px(np.array([[cx, cy]]))[0]
            cv2.circle(occ, (int(centre[0]), int(centre[1])), round(r / res * 16), 1, -1, shift=4)
        if not occ.any():
            return np.full((ny, nx), np.inf)
        return distance_transform_edt(occ == 0) * res

    def sdf_grad(self, pts: np.ndarray, eps: float = 1e-3) -> tuple[np.ndarray, np.ndarray]:
        """Distance (N,) and its unit gradient (N, 2) by central differences."""
        pts = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
        d = self.sdf(pts)
        ex, ey = np.array([eps, 0.0]), np.array([0.0, eps])
        gx = self.sdf(pts + ex) - self.sdf(pts - ex)
        gy = self.sdf(pts + ey) - self.sdf(pts - ey)
        g = np.stack([gx, gy], axis=1)
        n = np.linalg.norm(g, axis=1, keepdims=True)
        return d, np.where(n > 1e-9, g / np.maximum(n, 1e-9), 0.0)


def segment_blocked(
    fp: Footprints, a: np.ndarray, b: np.ndarray, clearance: float, step: float = 0.1
) -> bool:
    """True when the straight segment a -> b passes within `clearance` of any footprint."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    n = max(2, int(np.ceil(np.linalg.norm(b - a) / step)) + 1)
    t = np.linspace(0.0, 1.0, n)[:, None]
    return bool((fp.sdf(a + t * (b - a)) < clearance).any())
