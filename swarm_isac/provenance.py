"""Where a result was made: the CPU, the thread counts and the versions of the packages whose
arithmetic it depends on.

A training run is bit-exact only on the machine and package versions that made it (the CPU's
instruction set, the BLAS kernels and the thread count all move the last bits of floating
point, and a policy-gradient run amplifies them). Every cached experiment run and every
shipped policy therefore records ``machine()`` beside its numbers.
"""

from __future__ import annotations

import os
import platform
from importlib import metadata
from pathlib import Path
from typing import Any

PACKAGES = ("swarm-isac", "numpy", "scipy", "torch", "filterpy")
"""The distributions whose versions a result records."""


def cpu_model(cpuinfo: Path = Path("/proc/cpuinfo")) -> str:
    """The CPU's model name as the kernel reports it (``platform.processor()`` elsewhere)."""
    try:
        for line in cpuinfo.read_text().splitlines():
            key, _, value = line.partition(":")
            if key.strip() == "model name":
                return value.strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def package_versions() -> dict[str, str]:
    """Installed version of each of ``PACKAGES`` ("not installed" for one that is not)."""
    out = {}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def machine() -> dict[str, Any]:
    """This machine and its numeric stack, as a JSON-ready dict."""
    import torch

    return {
        "cpu": cpu_model(),
        "cpus": os.cpu_count(),
        "machine": platform.machine(),
        "python": platform.python_version(),
        "torch_threads": torch.get_num_threads(),
        "omp_num_threads": os.environ.get("OMP_NUM_THREADS"),
        "packages": package_versions(),
    }
