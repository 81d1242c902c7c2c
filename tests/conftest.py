"""Shared fixtures: the paper's configuration, a seeded generator, stub swarms that are
always cleaned up."""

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


@pytest.fixture
def stub_swarm():
    """Factory: ``stub_swarm(n, **kwargs)`` -> a started StubSwarm, closed after the test."""
    from sim.swarm import StubSwarm

    swarms: list[StubSwarm] = []

    def start(n: int, **kwargs) -> StubSwarm:
        swarm = StubSwarm(n, **kwargs)
        swarms.append(swarm)
        return swarm

    yield start
    for swarm in swarms:
        swarm.close()
