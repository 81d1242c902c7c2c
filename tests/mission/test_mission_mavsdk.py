"""A mission over MAVSDK (native 4.x binding) against the PX4-flavour stub."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from swarm_isac.mission.runner import MissionRunner
from tests.mission.helpers import SCALE, Recorder, fly, stub_spec


def test_mavsdk_mission_against_px4_stubs(stub_swarm):
    """approach-zf's UAVs fly toward the target: the link reports their velocities (the lead
    targets and the plans start from them), and the mission tracks as in-process."""
    swarm = stub_swarm(2, flavour="px4", speedup=SCALE)
    speeds: list[float] = []
    spec = stub_spec(swarm.connection_strings, link="mavsdk", slots=30, policy="approach-zf")
    runner = MissionRunner(spec, Recorder(lambda _: speeds.append(_speed(runner))))
    summary = runner.run()
    assert summary["state"] == "completed", summary["reason"]
    assert summary["slots_flown"] == 30 and summary["all_vehicles_landed"] is True
    assert {v["mode"] for v in runner.listener.records[-1]["vehicles"]} == {"OFFBOARD"}
    # m/s at the slots' ends: reported, not the zeros it starts from (0.97 once under make
    # test's load, where 1.0 was asserted; 0.0 where the link kept no velocities)
    assert max(speeds) > 0.5, speeds
    ref = fly(spec.model_copy(update={"vehicles": ["k"] * 2, "link": "kinematic",
                                      "time_scale": 1e5}))  # fmt: skip
    assert summary["mean_pcrb_trace"] == pytest.approx(ref["mean_pcrb_trace"], rel=0.02)


def _speed(runner: MissionRunner) -> float:
    """The fastest UAV's reported speed (m/s)."""
    return float(np.linalg.norm(runner.velocities_mps, axis=-1).max())


@pytest.mark.parametrize(
    ("given", "url"),
    [
        ("udpout:127.0.0.1:14550", "udpout://127.0.0.1:14550"),
        ("udpin:0.0.0.0:14540", "udpin://0.0.0.0:14540"),
        ("tcp:10.0.0.2:5760", "tcpout://10.0.0.2:5760"),
        ("/dev/ttyUSB0,57600", "serial:///dev/ttyUSB0:57600"),
        ("/dev/ttyACM0", "serial:///dev/ttyACM0:57600"),
        ("serial:///dev/ttyS1:921600", "serial:///dev/ttyS1:921600"),
    ],
)
def test_connection_strings_translate_to_mavsdk_urls(given, url):
    from swarm_isac.mission.links.mavsdk_link import mavsdk_url

    assert mavsdk_url(given) == url


class _Telemetry:
    """MAVSDK's telemetry plugin as a starved host meets it: ``answers`` are the results
    of successive rate requests (None, or once they run out: success)."""

    def __init__(self, answers):
        self.answers, self.asked = iter(answers), 0

    def set_rate_position_velocity_ned(self, rate_hz):
        from mavsdk.plugins.telemetry import TelemetryError

        self.asked += 1
        answer = next(self.answers, None)
        if answer is not None:
            raise TelemetryError(answer, "set_rate_position_velocity_ned()", rate_hz)


def _link_with(telemetry):
    from swarm_isac.mission.links.mavsdk_link import MavsdkLink

    link = object.__new__(MavsdkLink)  # the rate request alone, without a vehicle
    link.connection, link._telemetry, link._rate_hz = "udpout:127.0.0.1:9", telemetry, None
    return link


def test_a_rate_request_without_an_answer_is_asked_again():
    from mavsdk.plugins.telemetry import TelemetryResult

    telemetry = _Telemetry([TelemetryResult.UNKNOWN, TelemetryResult.TIMEOUT])
    link = _link_with(telemetry)
    link.request_telemetry(50.0, timeout_s=5.0)
    assert telemetry.asked == 3 and link._rate_hz == 50.0


def test_a_refused_rate_request_is_final():
    from mavsdk.plugins.telemetry import TelemetryResult

    from swarm_isac.mission.links.base import LinkError

    telemetry = _Telemetry([TelemetryResult.COMMAND_DENIED])
    with pytest.raises(LinkError, match="telemetry rate refused: COMMAND_DENIED"):
        _link_with(telemetry).request_telemetry(50.0, timeout_s=5.0)
    assert telemetry.asked == 1


def test_a_rate_request_gives_up_at_its_timeout():
    from mavsdk.plugins.telemetry import TelemetryResult

    from swarm_isac.mission.links.base import LinkError

    telemetry = _Telemetry(itertools.repeat(TelemetryResult.UNKNOWN))
    with pytest.raises(LinkError, match="telemetry rate refused: UNKNOWN"):
        _link_with(telemetry).request_telemetry(50.0, timeout_s=0.05)


class _Action:
    """MAVSDK's action plugin in front of a vehicle whose first ``lost`` commands never
    arrive; one that arrives sets the mode the vehicle reports."""

    MODES = {"hold": "HOLD", "return_to_launch": "RETURN_TO_LAUNCH"}

    def __init__(self, link, lost: int = 0):
        self.link, self.lost, self.asked = link, lost, []

    def __getattr__(self, name):
        def ask():
            self.asked.append(name)
            if len(self.asked) > self.lost:
                with self.link._lock:
                    self.link._state.mode = self.MODES[name]

        return ask


def _flying_link(lost: int = 0):
    import threading

    from swarm_isac.mission.links.base import VehicleState
    from swarm_isac.mission.links.mavsdk_link import MavsdkLink

    link = object.__new__(MavsdkLink)  # the mode requests alone, without a vehicle
    link._lock, link._closing = threading.Lock(), threading.Event()
    link._state = VehicleState(armed=True, mode="OFFBOARD")
    link._wanted, link._mode_keeper = None, None
    link._bridge = link.tap = link._sdk = None
    link._action = _Action(link, lost)
    return link


def _mode_of(link, modes, timeout_s=5.0):
    from swarm_isac.mission.links.base import wait_for

    assert wait_for(lambda: link.state().mode in modes and link._wanted is None, timeout_s), (
        link.state().mode,
        link._action.asked,
    )


def test_a_lost_return_command_is_asked_again_until_the_vehicle_returns():
    link = _flying_link(lost=2)
    link.return_home()
    _mode_of(link, {"RETURN_TO_LAUNCH"})
    link.close()
    assert link._action.asked == ["return_to_launch"] * 3


def test_the_return_asked_after_a_hold_is_the_mode_flown():
    link = _flying_link()
    link.hold()
    link.return_home()
    _mode_of(link, {"RETURN_TO_LAUNCH"})
    link.close()
    assert link._action.asked[-1] == "return_to_launch"


def test_a_mode_reached_is_not_fought_over():
    """Once returning, an operator (or a failsafe) may change the mode: no more asks."""
    import time

    from swarm_isac.mission.links import mavsdk_link

    link = _flying_link()
    link.return_home()
    _mode_of(link, {"RETURN_TO_LAUNCH"})
    with link._lock:
        link._state.mode = "POSCTL"
    time.sleep(3 * mavsdk_link.MODE_RETRY_S)
    link.close()
    assert link._action.asked == ["return_to_launch"] and link.state().mode == "POSCTL"
