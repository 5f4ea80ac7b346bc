"""Loading transformers models and processors from a local folder or a hub id.

A path that exists is loaded with `local_files_only=True`; a string that looks like a path
(absolute, `./`, `~`, or more than one `/`) but does not exist is an error right away, before
any network access; anything else is a hub id. `HF_HUB_OFFLINE=1` (or `TRANSFORMERS_OFFLINE=1`)
is read at load time, not only when huggingface_hub is imported, and turns every hub load into
a cache-only one.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch

__all__ = ["hub_offline", "load_pretrained", "resolve_device"]

logger = logging.getLogger(__name__)

_TRUE = {"1", "on", "yes", "true"}


def hub_offline() -> bool:
    """True when `HF_HUB_OFFLINE` or `TRANSFORMERS_OFFLINE` is set to a true value."""
    return any(
        os.environ.get(k, "").strip().lower() in _TRUE for k in ("HF_HUB_OFFLINE", "TRANSFORMERS_OFFLINE")
    )


def _looks_like_path(s: str) -> bool:
    return os.path.isabs(s) or s.startswith((".", "~")) or s.count("/") > 1 or "\\" in s or s.endswith("/")


def load_pretrained[T](
    loader: Callable[..., T], name_or_path: str | os.PathLike, what: str, **kwargs: Any
) -> T:
    """`loader(name_or_path, local_files_only=..., **kwargs)` with clear errors.

    Args:
        loader: a `from_pretrained` classmethod.
        name_or_path: a local folder (as written by `save_pretrained`) or a hub id.
        what: what is being loaded, for messages ("CLIPSeg model").

    Raises:
        FileNotFoundError: a local path that does not exist, or a folder without a loadable
            model.
        OSError: a hub id that cannot be fetched (offline mode or no network).
    """
    s = os.fspath(name_or_path)
    if not s.strip():
        raise ValueError(f"{what}: the model path or hub id is empty")
    p = Path(s).expanduser()
    if p.exists():
        if not p.is_dir():
            raise FileNotFoundError(f"{what}: {p} is a file; pass the folder written by save_pretrained")
        try:
            return loader(str(p), local_files_only=True, **kwargs)
        except (OSError, ValueError) as e:
            raise FileNotFoundError(f"{what}: the folder {p} holds no loadable files ({e})") from e
    if _looks_like_path(s):
        raise FileNotFoundError(f"{what}: the model folder {p} does not exist")
    offline = hub_offline()
    try:
        return loader(s, local_files_only=offline, **kwargs)
    except OSError as e:
        hint = (
            "HF_HUB_OFFLINE is set, so only the local cache was searched"
            if offline
            else "is the network reachable? Set HF_HUB_OFFLINE=1 to use the local cache only"
        )
        raise OSError(
            f"{what}: cannot load {s!r} from the Hugging Face hub ({hint}); download it once with "
            f"save_pretrained into a folder and pass that folder instead. Cause: {e}"
        ) from e


def resolve_device(device: str | torch.device | None) -> torch.device:
    """`device`, or CUDA when available else CPU for None."""
    if device is None:
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    dev = torch.device(device)
    if dev.type == "cuda" and not torch.cuda.is_available():
        raise ValueError(f"device {device!r} requested but CUDA is not available")
    return dev
