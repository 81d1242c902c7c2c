"""Shared fixtures: stub swarms that are always cleaned up."""

from __future__ import annotations

import pytest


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
