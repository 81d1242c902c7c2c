"""Shared fixtures: the paper's configuration, a seeded generator, stub swarms that are
always cleaned up."""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import settings

from swarm_isac.config import SystemConfig

# Property tests draw the same examples on every run, so CI cannot fail by chance;
# HYPOTHESIS_PROFILE=explore searches afresh (and keeps failures in .hypothesis/).
settings.register_profile("repeatable", derandomize=True)
settings.register_profile("explore", max_examples=500)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "repeatable"))


@pytest.fixture
def cfg() -> SystemConfig:
    """The paper's system (Table SystemParameters)."""
    return SystemConfig()


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(1234)


OFFBOARD_LOSS_S = 5.0  # the stub's GCS-loss failsafe default too


@pytest.fixture
def stub_swarm():
    """Factory: ``stub_swarm(n, **kwargs)`` -> a started StubSwarm, closed after the test.

    PX4 vehicles start with COM_OF_LOSS_T = OFFBOARD_LOSS_S (wall s) unless ``params`` sets
    it: a host loaded by the other workers can starve the ground station of a second, and
    PX4's 1 s would then end a mission that tests something else (once seen in CI: "Failsafe
    activated" mid-mission). The offboard-loss failsafe itself: tests/sim/test_stub_px4.py.
    """
    from sim.swarm import StubSwarm

    swarms: list[StubSwarm] = []

    def start(n: int, **kwargs) -> StubSwarm:
        if kwargs.get("flavour") == "px4":
            kwargs["params"] = {"COM_OF_LOSS_T": OFFBOARD_LOSS_S, **(kwargs.get("params") or {})}
        swarm = StubSwarm(n, **kwargs)
        swarms.append(swarm)
        return swarm

    yield start
    for swarm in swarms:
        swarm.close()
