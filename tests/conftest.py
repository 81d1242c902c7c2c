"""Shared fixtures."""

from __future__ import annotations

import numpy as np
import pytest

from swarm_isac.config import SystemConfig


@pytest.fixture
def cfg() -> SystemConfig:
    """The paper's system (Table SystemParameters)."""
    return SystemConfig()


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(1234)
