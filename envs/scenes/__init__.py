"""Procedural scene families, each driven by the episode seed."""

from __future__ import annotations

import logging

from envs.layout import SceneLayout
from envs.scenes import hospital, office, outdoor, warehouse
from envs.scenes.common import INSTRUCTION_KINDS, FamilySpec, GenerationError

__all__ = ["FAMILIES", "INSTRUCTION_KINDS", "SPECS", "default_instruction", "generate"]

log = logging.getLogger(__name__)

FAMILIES = {
    "hospital": hospital.generate,
    "office": office.generate,
    "warehouse": warehouse.generate,
    "outdoor": outdoor.generate,
}
SPECS: dict[str, FamilySpec] = {
    "hospital": hospital.SPEC,
    "office": office.SPEC,
    "warehouse": warehouse.SPEC,
    "outdoor": outdoor.SPEC,
}
_UNSET = object()


def default_instruction(family: str, seed: int) -> str | None:
    """The instruction kind a bare seed implies: 70% instructed, the family's kinds cycling."""
    if seed % 10 >= 7:
        return None
    kinds = SPECS[family].kinds
    return kinds[(seed // 10) % len(kinds)]


def generate(
    family: str, seed: int, instruction: str | object | None = _UNSET, attempts: int = 40
) -> SceneLayout:
    """The layout of `family` for `seed` (deterministic); `instruction` picks the kind (None: none)."""
    if family not in FAMILIES:
        raise ValueError(f"unknown scene family {family!r}; valid: {', '.join(sorted(FAMILIES))}")
    kind = default_instruction(family, seed) if instruction is _UNSET else instruction
    if kind is not None and kind not in SPECS[family].kinds:
        raise ValueError(
            f"instruction kind {kind!r} not available in {family}; "
            f"valid: {', '.join(SPECS[family].kinds)} or None"
        )
    last = None
    for k in range(attempts):
        sub = (int(seed) * 1_000_003 + k * 7_919) % (2**31 - 1)
        try:
            layout = FAMILIES[family](sub, kind)
        except GenerationError as err:
            last = err
            continue
        return layout
    raise GenerationError(f"{family} seed {seed}: no valid layout in {attempts} attempts (last: {last})")
