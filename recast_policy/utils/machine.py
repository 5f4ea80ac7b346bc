"""What machine a measurement ran on, for the records of the benchmark scripts.

RECAST-MPC's closed-loop episodes differ between CPUs (torch's kernels differ in their last
bits between, e.g., AVX-512 and AVX2, and the loop grows the difference), and timings differ
with the CPU, so every record says which machine made it.
"""

from __future__ import annotations

import os
import platform
from pathlib import Path

import numpy as np
import torch

__all__ = ["machine_info"]


def _cpu_model() -> str:
    """The CPU's model name from /proc/cpuinfo (Linux), else `platform.processor()`."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def machine_info() -> dict[str, object]:
    """CPU model, logical cores, torch's CPU capability (the SIMD level its kernels use) and
    the Python, torch and numpy versions."""
    return {
        "cpu": _cpu_model(),
        "cores": os.cpu_count(),
        "torch_cpu_capability": torch.backends.cpu.get_cpu_capability(),
        "python": platform.python_version(),
        "torch": torch.__version__,
        "numpy": np.__version__,
    }
