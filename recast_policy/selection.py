"""AC map-scored mode selection with the safety veto (Section III-C, Eq. 6-8).

Every function is pure and batched over (B, K). Candidates are body-frame waypoints of the
current frame, (B, K, H, 2); the pivot map is reached by carrying them with the SE(2)
odometry T_pv_cur (the current body pose expressed in the pivot body frame).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import torch

from recast_policy.acmap._checks import check_finite, check_shape
from recast_policy.acmap.bev import bev_lookup
from recast_policy.acmap.config import BEVConfig, SelectionConfig
from recast_policy.geometry import se2_apply, wrap_angle

__all__ = [
    "SelectionResult",
    "StopReason",
    "align_term",
    "current_term",
    "densify",
    "gate",
    "masked_percentile",
    "pivot_term",
    "select_mode",
]


class StopReason(enum.IntEnum):
    """Why selection returned no trajectory. The runtime decides what to do on each."""

    GO = 0
    """A candidate cleared the veto with a positive score."""
    ALL_VETOED = 1
    """Candidates had trusted samples in the window, but every r_cur < tau: stop."""
    EMPTY_WINDOW = 2
    """No candidate has a trusted sample inside the forward window (e.g. after a stop, or the
    goal out of view): the runtime may rotate in place."""
    NOTHING_TRUSTED = 3
    """No candidate has a single trusted sample on either map (unseen ground is unsafe)."""
    NO_CANDIDATES = 4
    """K = 0."""
    ALL_ZERO = 5
    """Candidates passed the veto but scored 0 on the pivot map or the alignment."""


def densify(candidates: torch.Tensor, spacing: float) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Resample polylines (B, K, H, 2), starting at the robot (origin), to <= `spacing`.

    Every segment (origin -> w_1, w_1 -> w_2, ...) of candidate (b, k) is split into n_bk equal
    steps, n_bk = ceil(its longest segment / spacing), so a candidate's samples, and the terms
    of Eq. 8 pooled over them, do not depend on the other candidates or batch elements. Shapes
    stay fixed at n = max n_bk samples per segment; the slots past a candidate's own n_bk are
    padding (`valid` False, placed on the segment's end so they stay finite).

    Returns `(points (B, K, H*n, 2), index (B, K, H*n), valid (B, K, H*n))` where `index` is the
    fractional waypoint index h - 1 + t of each sample (the sample at waypoint h has index h).
    """
    check_shape(candidates, "candidates", 4, (None, 2))
    if spacing <= 0:
        raise ValueError(f"spacing must be > 0, got {spacing}")
    b, k, h, _ = candidates.shape
    if h == 0:
        raise ValueError("candidates must have at least one waypoint (H >= 1)")
    start = torch.zeros(b, k, 1, 2, dtype=candidates.dtype)
    prev = torch.cat([start, candidates[:, :, :-1]], dim=2)
    seg = candidates - prev
    longest = torch.linalg.norm(seg, dim=-1).amax(dim=-1) if seg.numel() else torch.zeros(b, k)
    n_bk = torch.ceil(longest.to(torch.float64) / spacing - 1e-9).clamp_min(1).long()  # (B, K)
    n = int(n_bk.max()) if n_bk.numel() else 1
    j = torch.arange(1, n + 1)  # (n,)
    valid = j <= n_bk[..., None]  # (B, K, n)
    t = (j.to(candidates.dtype) / n_bk[..., None].to(candidates.dtype)).clamp_max(1.0)  # (B, K, n)
    pts = prev[:, :, :, None, :] + seg[:, :, :, None, :] * t[:, :, None, :, None]  # (B, K, H, n, 2)
    index = torch.arange(h, dtype=candidates.dtype)[:, None] + t[:, :, None, :]  # (B, K, H, n)
    valid = valid[:, :, None, :].expand(b, k, h, n)
    return pts.reshape(b, k, h * n, 2), index.reshape(b, k, h * n), valid.reshape(b, k, h * n)


def masked_percentile(
    values: torch.Tensor, mask: torch.Tensor, q: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """q-th percentile over the last dim restricted to `mask`, numpy's linear interpolation.

    Returns `(percentile (...), count (...))`; where count is 0 the percentile is 0.
    """
    if not 0.0 <= q <= 100.0:
        raise ValueError(f"q must be in [0, 100], got {q}")
    count = mask.sum(dim=-1)
    if values.shape[-1] == 0:
        return torch.zeros(values.shape[:-1], dtype=values.dtype), count
    s = torch.where(mask, values, torch.full_like(values, float("inf"))).sort(dim=-1).values
    pos = (q / 100.0) * (count - 1).clamp_min(0).to(values.dtype)
    lo = pos.floor().long()
    hi = torch.minimum(lo + 1, (count - 1).clamp_min(0))
    frac = pos - lo.to(values.dtype)
    vlo = torch.gather(s, -1, lo[..., None])[..., 0]
    vhi = torch.gather(s, -1, hi[..., None])[..., 0]
    out = vlo + (vhi - vlo) * frac
    # (inf - inf) cannot occur: lo and hi index valid samples whenever count > 0.
    return torch.where(count > 0, out, torch.zeros_like(out)), count


def current_term(
    points: torch.Tensor,
    score_cur: torch.Tensor,
    coverage_cur: torch.Tensor,
    bev: BEVConfig,
    sel: SelectionConfig,
    valid: torch.Tensor | None = None,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """r_cur = P_q{ M_score,cur(x_h) : h in T_cur }  (Eq. 8).

    `points` (B, K, S, 2) are densified current-frame samples (`valid` (B, K, S): which are
    samples, not `densify`'s padding; default all); T_cur holds those trusted by the current
    coverage and inside the forward window (Euclidean distance from the robot).
    Returns `(r_cur (B, K), n_window (B, K), any_trusted (B, K))`.
    """
    vals, trusted = bev_lookup(score_cur, coverage_cur, points, bev)
    if valid is not None:
        trusted = trusted & valid
    dist = torch.linalg.norm(points, dim=-1)
    lo, hi = sel.window
    in_window = trusted & (dist >= lo) & (dist <= hi)
    r_cur, n = masked_percentile(vals, in_window, sel.percentile)
    return r_cur, n, trusted.any(dim=-1)


def pivot_term(
    points: torch.Tensor,
    index: torch.Tensor,
    pose_pv_cur: torch.Tensor,
    score_pv: torch.Tensor,
    coverage_pv: torch.Tensor,
    bev: BEVConfig,
    valid: torch.Tensor | None = None,
) -> tuple[torch.Tensor, torch.Tensor]:
    """r_pv = sum_h h M_score,pv(x~_h) / sum_h h over h in T_pv  (Eq. 8).

    Samples (B, K, S, 2) are carried into the pivot frame by `pose_pv_cur` (B, 3); `index`
    ((B, K, S) or (S,)) holds each sample's (fractional) waypoint index h, the linear weight;
    `valid` (B, K, S) marks samples, not `densify`'s padding (default all). A candidate with
    no pivot-trusted sample gets r_pv = 0. Returns `(r_pv (B, K), any_trusted (B, K))`.
    """
    b, k, s, _ = points.shape
    carried = se2_apply(pose_pv_cur[:, None, :], points.reshape(b, 1, k * s, 2)).reshape(b, k, s, 2)
    vals, trusted = bev_lookup(score_pv, coverage_pv, carried, bev)
    if valid is not None:
        trusted = trusted & valid
    w = index.to(vals.dtype).expand_as(vals) * trusted
    den = w.sum(dim=-1)
    r_pv = torch.where(den > 0, (w * vals).sum(dim=-1) / den.clamp_min(1e-12), torch.zeros_like(den))
    return r_pv, trusted.any(dim=-1)


def align_term(candidates: torch.Tensor, goal: torch.Tensor, sel: SelectionConfig) -> torch.Tensor:
    """r_align = exp(-w |dtheta| / sigma_theta)  (Eq. 8).

    dtheta is the bearing of the candidate's last waypoint versus the goal bearing, both in
    the current body frame (DESIGN.md "Scoring details"). candidates (B, K, H, 2), goal (B, 2).
    """
    last = candidates[:, :, -1]
    bearing = torch.atan2(last[..., 1], last[..., 0])
    goal_bearing = torch.atan2(goal[:, 1], goal[:, 0])[:, None]
    dtheta = wrap_angle(bearing - goal_bearing).abs()
    return torch.exp(-sel.align_weight * dtheta / math.radians(sel.sigma_theta_deg))


def gate(
    r_cur: torch.Tensor, r_pv: torch.Tensor, r_align: torch.Tensor, tau: float, in_window: torch.Tensor
) -> torch.Tensor:
    """s = 0 if r_cur < tau else r_cur r_pv r_align  (Eq. 7); no window sample -> 0."""
    ok = in_window & (r_cur >= tau)
    return torch.where(ok, r_cur * r_pv * r_align, torch.zeros_like(r_cur))


@dataclass(frozen=True)
class SelectionResult:
    """Per-candidate terms (B, K) and the decision per sample (B,)."""

    scores: torch.Tensor
    r_cur: torch.Tensor
    r_pv: torch.Tensor
    r_align: torch.Tensor
    vetoed: torch.Tensor
    """(B, K) bool: had window samples and r_cur < tau."""
    n_window: torch.Tensor
    """(B, K) number of trusted samples in the r_cur window."""
    index: torch.Tensor
    """(B,) chosen candidate k* (Eq. 6), -1 on STOP."""
    reason: torch.Tensor
    """(B,) `StopReason` codes; GO when a candidate was chosen."""

    @property
    def stop(self) -> torch.Tensor:
        return self.index < 0

    def reasons(self) -> list[StopReason]:
        return [StopReason(int(r)) for r in self.reason]


def select_mode(
    candidates: torch.Tensor,
    goal: torch.Tensor,
    score_cur: torch.Tensor,
    coverage_cur: torch.Tensor,
    score_pv: torch.Tensor,
    coverage_pv: torch.Tensor,
    pose_pv_cur: torch.Tensor,
    bev: BEVConfig,
    sel: SelectionConfig,
) -> SelectionResult:
    """k* = argmax_k s^(k)  (Eq. 6) with the veto of Eq. 7 and the terms of Eq. 8.

    Args:
        candidates: (B, K, H, 2) body-frame waypoints on the current frame.
        goal: (B, 2) goal position in the current body frame.
        score_cur, score_pv: (B, nx, ny) M_score on the current and pivot frames.
        coverage_cur, coverage_pv: (nx, ny) or (B, nx, ny) bool coverage masks.
        pose_pv_cur: (B, 3) current body pose in the pivot body frame (SE(2) odometry).
    """
    check_shape(candidates, "candidates", 4, (None, 2))
    check_shape(goal, "goal", 2, (2,))
    check_shape(pose_pv_cur, "pose_pv_cur", 2, (3,))
    b, k = candidates.shape[:2]
    for name, t in (("goal", goal), ("pose_pv_cur", pose_pv_cur)):
        if t.shape[0] != b:
            raise ValueError(f"{name} batch {t.shape[0]} != candidates batch {b}")
        check_finite(t, name)
    check_finite(candidates, "candidates")
    check_finite(score_cur, "score_cur")
    check_finite(score_pv, "score_pv")
    if k == 0:
        z = torch.zeros(b, 0)
        return SelectionResult(
            z,
            z,
            z,
            z,
            z.bool(),
            z.long(),
            torch.full((b,), -1, dtype=torch.long),
            torch.full((b,), int(StopReason.NO_CANDIDATES), dtype=torch.long),
        )
    cand = candidates.to(torch.float32)
    points, index, valid = densify(cand, sel.densify_spacing)
    r_cur, n_window, cur_trusted = current_term(points, score_cur, coverage_cur, bev, sel, valid)
    r_pv, pv_trusted = pivot_term(
        points, index, pose_pv_cur.to(torch.float32), score_pv, coverage_pv, bev, valid
    )
    r_align = align_term(cand, goal.to(torch.float32), sel)
    in_window = n_window > 0
    scores = gate(r_cur, r_pv, r_align, sel.tau, in_window)
    vetoed = in_window & (r_cur < sel.tau)

    best, arg = scores.max(dim=1)
    go = best > 0
    reason = torch.full((b,), int(StopReason.ALL_ZERO), dtype=torch.long)
    reason = torch.where(in_window.any(1) & ~(in_window & ~vetoed).any(1), int(StopReason.ALL_VETOED), reason)
    reason = torch.where(~in_window.any(1), int(StopReason.EMPTY_WINDOW), reason)
    reason = torch.where(~(cur_trusted | pv_trusted).any(1), int(StopReason.NOTHING_TRUSTED), reason)
    reason = torch.where(go, int(StopReason.GO), reason)
    index_out = torch.where(go, arg, torch.full_like(arg, -1))
    return SelectionResult(scores, r_cur, r_pv, r_align, vetoed, n_window, index_out, reason)
