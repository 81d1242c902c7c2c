"""The runner copes with an autopilot that behaves as ArduCopter does: a late EKF origin,
a take-off refused just after arming, a resent command judged again, auto-disarm, and
climb, landing and return times that follow its speeds."""

from __future__ import annotations

import pytest

from sim.transport import Faults
from swarm_isac.mission.links.base import FlightSpeeds, wait_for
from swarm_isac.mission.links.mavlink import MavlinkLink
from swarm_isac.mission.phases import return_timeout_s
from tests.mission.helpers import SCALE, Recorder, fly, stub_spec


def reasons(rec: Recorder, state: str) -> list[str]:
    return [reason for s, reason in rec.states if s == state]


def test_freshly_booted_stubs_with_a_late_origin_fly_the_mission(stub_swarm):
    """Started with the vehicles, as a new user does: the mission waits for the origins and
    retries the take-offs ArduCopter refuses just after arming; nothing manual."""
    swarm = stub_swarm(2, speedup=SCALE, origin_delay_s=3.0)  # and the 2 s take-off refusal
    rec = Recorder()
    summary = fly(stub_spec(swarm.connection_strings, slots=20), rec)
    assert summary["state"] == "completed", summary["reason"]
    assert summary["slots_flown"] == 20
    waiting = reasons(rec, "preflight")
    assert any(r.startswith("waiting for EKF origin: vehicles 0, 1") for r in waiting), waiting
    # the refused take-offs are retried and counted, not shown the operator as a warning
    assert summary["takeoff_retries"][0] >= 1, summary["takeoff_retries"]
    assert "climbing" in reasons(rec, "taking_off")
    assert not any("retried" in r for r in reasons(rec, "taking_off"))


def test_a_vehicle_never_ready_fails_the_mission_naming_what_it_lacks(stub_swarm):
    faults = [None, Faults(refuse_arm="Battery below minimum")]
    swarm = stub_swarm(2, speedup=SCALE, origin_delay_s=0.0, faults=faults)
    summary = fly(stub_spec(swarm.connection_strings, ready_timeout_s=2.0))
    assert summary["state"] == "failed" and summary["slots_flown"] == 0
    reason = summary["reason"]
    assert reason.startswith("not ready to fly within ready_timeout_s = 2.0 s"), reason
    assert f"vehicle 1 ({swarm.connection_strings[1]})" in reason
    assert "pre-arm checks (PreArm: Battery below minimum)" in reason
    assert "vehicle 0" not in reason


def test_a_take_off_refused_every_time_fails_after_the_last_try(stub_swarm):
    swarm = stub_swarm(1, speedup=SCALE, origin_delay_s=0.0, takeoff_refusal_s=60.0)
    summary = fly(stub_spec(swarm.connection_strings))
    assert summary["state"] == "failed"
    assert "NAV_TAKEOFF FAILED (take-off tried 7 times)" in summary["reason"]


def test_a_lost_take_off_answer_then_a_refused_resend_is_a_take_off(stub_swarm):
    """The first NAV_TAKEOFF is accepted but its COMMAND_ACK is lost; the resent copy is
    judged again in flight and FAILED: the vehicle is climbing, so that is no failure."""
    swarm = stub_swarm(1, speedup=5.0, origin_delay_s=0.0, takeoff_refusal_s=0.0,
                       faults=Faults(lose_first_ack=22))  # fmt: skip
    link = MavlinkLink(swarm.connection_strings[0])
    try:
        link.connect(10.0)
        link.request_telemetry(20.0, 3.0)
        assert wait_for(lambda: not link.missing(), 5.0), link.missing()
        link.preflight(20.0, 3.0)
        link.arm(3.0)
        start = link.state().position_ned_m.copy()
        link.take_off(5.0, 3.0)
        assert wait_for(lambda: link.state().position_ned_m[2] < start[2] - 1.0, 5.0)
    finally:
        link.close()


def test_a_mission_with_a_lost_take_off_answer_completes(stub_swarm):
    faults = [Faults(lose_first_ack=22), None]
    swarm = stub_swarm(2, speedup=SCALE, origin_delay_s=0.0, faults=faults)
    summary = fly(stub_spec(swarm.connection_strings, slots=10))
    assert summary["state"] == "completed", summary["reason"]


def test_vehicles_take_off_before_they_disarm_themselves(stub_swarm):
    """Auto-disarm after 3 s on the ground, take-off refused for 1 s after arming, 3
    vehicles on a slow radio: all are armed and flying the whole mission."""
    swarm = stub_swarm(3, speedup=SCALE, origin_delay_s=0.0, takeoff_refusal_s=1.0,
                       params={"DISARM_DELAY": 3}, faults=Faults(latency_s=0.1))  # fmt: skip
    rec = Recorder()
    summary = fly(stub_spec(swarm.connection_strings, slots=10, position_tolerance_m=0.2), rec)
    assert summary["state"] == "completed", summary["reason"]
    assert all(v["armed"] for r in rec.records for v in r["vehicles"])


def test_the_link_reads_the_vehicles_speeds(stub_swarm):
    swarm = stub_swarm(1, origin_delay_s=0.0, params={"WPNAV_SPEED_UP": 400, "RTL_ALT": 3000,
                                                      "LAND_SPEED_HIGH": 120})  # fmt: skip
    link = MavlinkLink(swarm.connection_strings[0])
    try:
        link.connect(10.0)
        speeds = link.speeds(2.0)
    finally:
        link.close()
    assert speeds == FlightSpeeds(climb_mps=4.0, descent_mps=1.2, return_altitude_m=30.0)


def test_return_and_landing_times_cover_arducopters():
    """ArduCopter SITL: LAND from 5 m until disarmed 12 s, RTL from 70 m about 83 s."""
    speeds = FlightSpeeds()
    assert speeds.land_s(5.0) == pytest.approx(12.0)
    rtl = return_timeout_s([speeds], [70.0], [100.0])
    assert 83.0 < rtl < 3 * 83.0
    assert return_timeout_s([speeds] * 2, [5.0, 70.0], [0.0, 100.0]) == rtl  # the slowest


def test_the_cli_shows_what_it_waits_for_and_takes_a_ready_timeout(stub_swarm, tmp_path, capsys):
    from swarm_isac.cli import main

    swarm = stub_swarm(1, speedup=SCALE, origin_delay_s=60.0)
    argv = ["mission", "--vehicle", swarm.connection_strings[0], "--policy", "hover-zf",
            "--time-scale", str(SCALE), "--ready-timeout", "1.5"]  # fmt: skip
    code = main([*argv, "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 1
    assert "[preflight] waiting for EKF origin: vehicle 0" in err
    assert "not ready to fly within ready_timeout_s = 1.5 s; waiting for EKF origin" in err
