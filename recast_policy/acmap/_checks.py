"""Input checks shared by the AC map core: every bad input names its argument."""

from __future__ import annotations

import math

import torch

__all__ = ["check_finite", "check_shape"]


def check_finite(t: torch.Tensor, name: str) -> None:
    """Raise `ValueError` if `t` holds NaN or inf."""
    if not (t.is_floating_point() and t.numel()):
        return
    # A sum is finite iff every term is, barring overflow; only then pay for the full check.
    if not math.isfinite(float(t.sum())) and not bool(torch.isfinite(t).all()):
        raise ValueError(f"{name} contains NaN or inf values")


def check_shape(t: torch.Tensor, name: str, ndim: int, last: tuple[int | None, ...] = ()) -> None:
    """Raise `ValueError` unless `t.ndim == ndim` and its trailing dims match `last`.

    `None` in `last` is a wildcard.
    """
    if t.ndim != ndim:
        raise ValueError(f"{name} must have {ndim} dims, got shape {tuple(t.shape)}")
    if last:
        tail = tuple(t.shape[-len(last) :])
        if any(e is not None and e != s for e, s in zip(last, tail, strict=True)):
            raise ValueError(f"{name} must end in shape {last}, got shape {tuple(t.shape)}")
