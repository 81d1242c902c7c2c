"""A position report is moved on at its velocity for its age, capped, in mission time."""

from __future__ import annotations

import time

import numpy as np
import pytest

from swarm_isac.mission.frames import VehicleFrame
from swarm_isac.mission.links.base import VehicleState
from swarm_isac.mission.runner import DEAD_RECKON_PERIODS, MissionRunner
from swarm_isac.mission.spec import MissionSpec

BS = (51.0, -1.5, 80.0)


class _Reported:
    """A link whose vehicle reported ``position_ned_m`` ``age_s`` wall seconds ago."""

    track_mode = "GUIDED"

    def __init__(self, position_ned_m, velocity_ned_mps, age_s: float | None) -> None:
        now = time.monotonic()
        self._state = VehicleState(
            armed=True, mode="GUIDED", position_ned_m=np.asarray(position_ned_m, float),
            velocity_ned_mps=np.asarray(velocity_ned_mps, float), last_heartbeat=now,
            position_time=None if age_s is None else now - age_s,
        )  # fmt: skip

    def state(self) -> VehicleState:
        return self._state.snapshot()


def _runner(time_scale: float) -> MissionRunner:
    spec = MissionSpec(policy="hover-zf", vehicles=["udp:127.0.0.1:14550"], link="mavlink",
                       time_scale=time_scale, telemetry_rate_hz=10.0)  # fmt: skip
    runner = MissionRunner(spec)
    runner.frames = [VehicleFrame(BS, BS)]  # NED about the BS: mission ENU = (e, n, -d)
    return runner


@pytest.mark.parametrize(("age_s", "time_scale", "moved_s"), [
    (0.04, 1.0, 0.04),  # a report 40 ms old: moved on 40 ms
    (0.01, 5.0, 0.05),  # at a time scale of 5, 10 ms of wall time are 50 ms of mission time
    (1.0, 1.0, DEAD_RECKON_PERIODS / 10.0),  # an old one: at most two 10 Hz periods
    (None, 1.0, 0.0),  # a link without arrival times: as reported
])  # fmt: skip
def test_a_report_is_moved_on_for_its_age(age_s, time_scale, moved_s):
    runner = _runner(time_scale)
    runner.links = [_Reported([10.0, 20.0, -70.0], [3.0, -4.0, 1.0], age_s)]  # NED m, m/s
    positions = runner._read_positions()
    enu, velocity = np.array([20.0, 10.0, 70.0]), np.array([-4.0, 3.0, -1.0])
    expected = enu + moved_s * velocity
    # the read comes a moment after the report: 20 ms of mission time
    np.testing.assert_allclose(positions[0], expected, atol=0.02 * np.linalg.norm(velocity))
