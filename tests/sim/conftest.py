"""``gcs_for(...)``: a started stub swarm and a bare ground station on its first vehicle."""

from __future__ import annotations

import pytest

from tests.sim.gcs import Gcs


@pytest.fixture
def gcs_for(stub_swarm):
    """Factory: ``gcs_for(n=1, key=None, gcs_key=None, **StubSwarm kwargs)`` -> Gcs.

    Unless told otherwise the vehicles boot at once (origin_delay_s 0), with their origin on
    home (origin_offset_m 0) and no take-off refusal after arming, so that tests of other
    behaviour need not wait for them; the tests of those behaviours ask for them.
    """
    opened: list[Gcs] = []

    def make(n: int = 1, key: str | None = None, gcs_key: bytes | None = None, **kw) -> Gcs:
        kw = {"origin_delay_s": 0.0, "origin_offset_m": 0.0, "takeoff_refusal_s": 0.0,
              "health_delay_s": 0.0, **kw}  # fmt: skip
        swarm = stub_swarm(n, signing_key=key, **kw)
        g = Gcs(swarm.connection_strings[0], key=gcs_key)
        g.swarm = swarm
        opened.append(g)
        return g

    yield make
    for g in opened:
        g.close()
