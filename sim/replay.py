"""Fly a logged flight's commands on a stub vehicle: the stub against the real autopilot under
the same position targets (``benchmarks/response_fit.py``, ``tests/vehicles``).

One stub vehicle (its own process, MAVLink over loopback UDP, as every stub) takes off to the
flight's start height, settles at the flight's first reported position (relative to its own
take-off point, as the log's is to the logged hover), and gets each logged target at its
logged time (divided by the speed-up); its reported position at each slot's end is kept.
"""

from __future__ import annotations

import time

import numpy as np

from sim.swarm import StubSwarm
from swarm_isac.mission.links.base import wait_for
from swarm_isac.mission.links.mavlink import MavlinkLink
from swarm_isac.vehicles import NED_TO_UP
from swarm_isac.vehicles.fit import Flight, slot_ends

SETTLE_M = 0.02  # how close to the start the stub must be, at rest, before the first command


def fly_on_stub(flight: Flight, speedup: float = 1.0, telemetry_hz: float = 20.0) -> np.ndarray:
    """The stub's reported positions (C, 3) m, z up, at each of the flight's slot ends, in
    the flight's own frame (its first reported position is the stub's settled start)."""
    start = flight.position_at(np.array(0.0))
    with StubSwarm(1, speedup=speedup, takeoff_refusal_s=0.0) as swarm:
        link = MavlinkLink(swarm.connection_strings[0])
        try:
            link.connect(10.0)
            link.request_telemetry(telemetry_hz, 5.0)  # in simulated time, as SITL's streams
            if not wait_for(lambda: not link.missing(), 60.0, 0.05):
                raise RuntimeError(f"the stub is not ready to fly: {link.missing()}")
            link.preflight(telemetry_hz, 30.0)
            link.arm(5.0)
            link.take_off(float(start[2]), 10.0)

            def settled() -> bool:
                st = link.state()
                return (
                    st.position_ned_m is not None
                    and st.velocity_ned_mps is not None
                    and (
                        abs(-st.position_ned_m[2] - start[2]) < SETTLE_M
                        and np.linalg.norm(st.velocity_ned_mps) < 0.01
                    )
                )

            if not wait_for(settled, 120.0 / speedup + 10.0, 0.01):
                raise RuntimeError("the stub did not settle at the flight's start height")
            here = link.state().position_ned_m * NED_TO_UP
            home = here - start  # the flight's frame in the stub's
            out = np.empty((len(flight.command_s), 3))
            begin = time.monotonic()
            for c, end in enumerate(slot_ends(flight)):
                target = (flight.target_m[c] + home) * NED_TO_UP
                velocity = (
                    flight.feedforward_mps[c] * NED_TO_UP if flight.with_velocity[c] else None
                )
                _sleep_until(begin + flight.command_s[c] / speedup)
                link.send_position(target, velocity)
                _sleep_until(begin + end / speedup)
                out[c] = link.state().position_ned_m * NED_TO_UP - home
            return out
        finally:
            link.close()


def _sleep_until(deadline: float) -> None:
    pause = deadline - time.monotonic()
    if pause > 0:
        time.sleep(pause)
