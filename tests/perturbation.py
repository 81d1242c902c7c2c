"""Perturbations that the learning tests must survive (``make test-perturbed`` runs them all).

A training run's last bits depend on the CPU's instruction set, the BLAS kernels and the
thread counts, and a policy-gradient run amplifies them: a test that pins one seed's outcome
passes on one machine and fails on the next. The tests that train therefore take their
seeds and torch thread count from here, so the same tests can be run shifted:

- ``SWARM_ISAC_TEST_SEED_OFFSET=K`` adds K to every training seed of the tests (default 0);
- ``SWARM_ISAC_TEST_TORCH_THREADS=T`` trains with T torch intra-op threads (default 1);
- ``OMP_NUM_THREADS`` (numpy's BLAS and torch's defaults) is read by the libraries themselves.
"""

from __future__ import annotations

import os


def _env_int(name: str, default: int, low: int) -> int:
    text = os.environ.get(name, str(default))
    try:
        value = int(text)
    except ValueError:
        value = low - 1
    if value < low:
        raise ValueError(f"{name}: must be an integer >= {low}, got {text!r}")
    return value


SEED_OFFSET = _env_int("SWARM_ISAC_TEST_SEED_OFFSET", 0, 0)
TORCH_THREADS = _env_int("SWARM_ISAC_TEST_TORCH_THREADS", 1, 1)


def train_seed(seed: int) -> int:
    """The training seed ``seed`` shifted by ``SWARM_ISAC_TEST_SEED_OFFSET``."""
    return seed + SEED_OFFSET


def thread_hp() -> list[str]:
    """Training overrides that apply ``SWARM_ISAC_TEST_TORCH_THREADS``."""
    return [f"torch_threads={TORCH_THREADS}"]
