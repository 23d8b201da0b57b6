"""What a run was measured or flown on: for ``an-envs bench`` and ``an-envs reproduce``.

The CPU matters to more than speed. NumPy picks its transcendental kernels (``exp``, ``sin``,
...) by the SIMD the CPU has, and they can differ in the last bit; the missions are chaotic, so
the same seed can fly a different mission on another CPU (``docs/paper-notes.md``, "Same seed,
another machine"). The report names the SIMD NumPy found.
"""

from __future__ import annotations

import os
import platform

import numpy as np


def numpy_simd() -> list[str]:
    """The SIMD targets NumPy dispatches to on this CPU (for example ``["X86_V3"]``)."""
    try:
        from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    except ImportError:  # a NumPy without the 2.x layout: not known
        return []
    return [name for name in __cpu_dispatch__ if __cpu_features__.get(name)]


def machine() -> dict:
    """Python, NumPy and its SIMD, the platform, the CPU model and its count."""
    info = {
        "python": platform.python_version(), "numpy": np.__version__,
        "numpy_simd": numpy_simd(), "platform": platform.platform(),
        "processor": platform.machine(), "cpus": os.cpu_count(),
    }  # fmt: skip
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    info["cpu"] = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return info


def describe(info: dict) -> str:
    """One line of :func:`machine`'s facts: CPU, count, Python, NumPy and its SIMD."""
    simd = ", ".join(info.get("numpy_simd") or ["baseline only"])
    return (f"{info.get('cpu', '?')}, {info['cpus']} CPUs, Python {info['python']}, "
            f"NumPy {info['numpy']} (SIMD: {simd})")  # fmt: skip
