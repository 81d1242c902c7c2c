"""The ArduPilot-flavour stub answers as ArduCopter SITL (V4.7.0-dev) was seen to answer
(issue 10's table), and answers other ground stations' housekeeping."""

from __future__ import annotations

import math
import struct
import time

import pytest

from sim.params import ARDUCOPTER
from tests.sim.gcs import Gcs, mavlink

GUIDED, STABILIZE, LAND, RTL = 4, 0, 9, 6
ACCEPTED, FAILED = mavlink.MAV_RESULT_ACCEPTED, mavlink.MAV_RESULT_FAILED
ARM, TAKEOFF = mavlink.MAV_CMD_COMPONENT_ARM_DISARM, mavlink.MAV_CMD_NAV_TAKEOFF
ARMED = mavlink.MAV_MODE_FLAG_SAFETY_ARMED
PREARM, FENCE = mavlink.MAV_SYS_STATUS_PREARM_CHECK, mavlink.MAV_SYS_STATUS_GEOFENCE


def take_off(g: Gcs, alt: float) -> None:
    assert g.set_mode(GUIDED) == ACCEPTED
    assert g.command(ARM, 1) == ACCEPTED
    assert g.command(TAKEOFF, 0, 0, 0, 0, 0, 0, alt) == ACCEPTED


def disarmed(g: Gcs, timeout: float):
    return g.wait("HEARTBEAT", lambda m: not m.base_mode & ARMED, timeout=timeout)


def test_refusals_are_failed_without_a_statustext(gcs_for):
    g = gcs_for()
    assert g.command(TAKEOFF, 0, 0, 0, 0, 0, 0, 10) == FAILED  # disarmed, STABILIZE
    assert g.set_mode(GUIDED) == ACCEPTED
    assert g.command(TAKEOFF, 0, 0, 0, 0, 0, 0, 10) == FAILED  # disarmed, GUIDED
    assert g.set_mode(123) == FAILED
    g.wait("STATUSTEXT", lambda m: m.text == "No such mode 123", timeout=0.5)
    assert "No such mode 123" in g.texts
    assert g.command(ARM, 1) == ACCEPTED
    assert g.command(TAKEOFF, 0, 0, 0, 0, 0, 0, 10) == ACCEPTED
    texts = len(g.texts)
    assert g.command(ARM, 0) == FAILED  # disarm while flying
    g.wait("STATUSTEXT", timeout=0.5)
    assert g.texts[texts:] == []
    assert g.wait("HEARTBEAT", lambda m: m.base_mode & ARMED, timeout=2.0) is not None


def test_take_off_too_soon_after_arming_is_refused_then_accepted(gcs_for):
    g = gcs_for(takeoff_refusal_s=1.0)
    assert g.set_mode(GUIDED) == ACCEPTED
    assert g.command(ARM, 1) == ACCEPTED
    armed_at = time.monotonic()
    assert g.command(TAKEOFF, 0, 0, 0, 0, 0, 0, 5) == FAILED
    time.sleep(max(0.0, armed_at + 1.2 - time.monotonic()))
    assert g.command(TAKEOFF, 0, 0, 0, 0, 0, 0, 5) == ACCEPTED


def test_a_resent_command_is_judged_again(gcs_for):
    g = gcs_for(speedup=10.0)
    take_off(g, 5.0)
    resent = g.command(TAKEOFF, 0, 0, 0, 0, 0, 0, 5, confirmation=1)
    assert resent == FAILED  # airborne now: the copy of the accepted take-off is refused
    assert g.command(ARM, 1, confirmation=1) == ACCEPTED  # armed already: accepted again


def test_armed_on_the_ground_it_disarms_itself_after_disarm_delay(gcs_for):
    g = gcs_for()
    g.conn.mav.param_set_send(g.sysid, 1, b"DISARM_DELAY", 2, mavlink.MAV_PARAM_TYPE_INT8)
    echo = g.wait("PARAM_VALUE", lambda m: m.param_id == "DISARM_DELAY", timeout=2.0)
    assert echo is not None and echo.param_value == 2
    assert g.set_mode(GUIDED) == ACCEPTED
    assert g.command(ARM, 1) == ACCEPTED
    armed_at = time.monotonic()
    assert disarmed(g, timeout=6.0) is not None
    assert time.monotonic() - armed_at > 1.5  # not at once: after the delay


def test_without_a_take_off_it_stays_armed_while_disarm_delay_is_zero(gcs_for):
    g = gcs_for(params={"DISARM_DELAY": 0})
    assert g.set_mode(GUIDED) == ACCEPTED
    assert g.command(ARM, 1) == ACCEPTED
    assert disarmed(g, timeout=2.5) is None


def test_the_ekf_origin_arrives_late_and_above_home(gcs_for):
    g = gcs_for(origin_delay_s=2.0, origin_offset_m=0.09)
    home = g.swarm.origins[0]
    assert g.command(mavlink.MAV_CMD_REQUEST_MESSAGE, 49) == ACCEPTED  # accepted, not sent
    assert g.wait("GPS_GLOBAL_ORIGIN", timeout=0.3) is None
    assert g.wait("LOCAL_POSITION_NED", timeout=0.3) is None
    status = g.wait("SYS_STATUS", timeout=2.0)
    assert status.onboard_control_sensors_present & PREARM
    assert not status.onboard_control_sensors_health & PREARM
    assert g.command(ARM, 1) == FAILED
    assert "PreArm: Need Position Estimate" in g.texts
    assert g.set_mode(GUIDED) == FAILED
    origin = g.wait("GPS_GLOBAL_ORIGIN", timeout=5.0)
    assert origin is not None
    assert origin.altitude * 1e-3 == pytest.approx(home[2] + 0.09, abs=1e-3)  # 584.09 for 584
    g.send_command(mavlink.MAV_CMD_REQUEST_MESSAGE, 242)
    assert g.wait("HOME_POSITION", lambda m: abs(m.altitude * 1e-3 - home[2]) < 1e-3) is not None
    assert g.position().z == pytest.approx(0.09, abs=1e-3)  # home lies below the origin
    healthy = g.wait("SYS_STATUS", lambda m: m.onboard_control_sensors_health & PREARM)
    assert healthy is not None
    assert g.set_mode(GUIDED) == ACCEPTED
    assert g.command(ARM, 1) == ACCEPTED


def test_sys_status_shows_no_fence_breach(gcs_for):
    s = gcs_for().wait("SYS_STATUS", timeout=2.0)
    assert s.onboard_control_sensors_present & FENCE  # present, disabled, healthy
    assert not s.onboard_control_sensors_enabled & FENCE
    assert s.onboard_control_sensors_health & FENCE


def _all_params(g: Gcs) -> dict[int, object]:
    g.conn.mav.param_request_list_send(g.sysid, 1)
    got: dict[int, object] = {}
    while (m := g.wait("PARAM_VALUE", timeout=1.0)) is not None:
        got[m.param_index] = m
    return got


def test_parameter_protocol(gcs_for):
    g = gcs_for()
    got = _all_params(g)
    assert sorted(got) == list(range(len(ARDUCOPTER)))
    assert {m.param_count for m in got.values()} == {len(ARDUCOPTER)}
    values = {m.param_id: m.param_value for m in got.values()}
    assert values["DISARM_DELAY"] == 10 and values["RTL_ALT"] == 1500
    assert values["WPNAV_SPEED_UP"] == 250 and values["LAND_SPEED"] == 50
    g.conn.mav.param_request_read_send(g.sysid, 1, b"WPNAV_SPEED_DN", -1)
    by_name = g.wait("PARAM_VALUE", lambda m: m.param_id == "WPNAV_SPEED_DN")
    assert by_name.param_value == 150 and got[by_name.param_index].param_id == "WPNAV_SPEED_DN"
    g.conn.mav.param_request_read_send(g.sysid, 1, b"", 3)
    by_index = g.wait("PARAM_VALUE", lambda m: m.param_index == 3)
    assert by_index.param_id == got[3].param_id
    g.conn.mav.param_set_send(g.sysid, 1, b"LAND_SPEED", 80, mavlink.MAV_PARAM_TYPE_INT16)
    assert g.wait("PARAM_VALUE", lambda m: m.param_id == "LAND_SPEED").param_value == 80
    g.conn.mav.param_set_send(g.sysid, 1, b"NO_SUCH_PARAM", 1, mavlink.MAV_PARAM_TYPE_INT8)
    assert g.wait("PARAM_VALUE", timeout=0.5) is None  # ignored, as ArduPilot does
    assert {m.param_id: m.param_value for m in _all_params(g).values()}["LAND_SPEED"] == 80


def test_mission_lists_are_empty_and_mavftp_is_nacked(gcs_for):
    g = gcs_for()
    for mission_type in (mavlink.MAV_MISSION_TYPE_MISSION, mavlink.MAV_MISSION_TYPE_FENCE):
        g.conn.mav.mission_request_list_send(g.sysid, 1, mission_type)
        count = g.wait("MISSION_COUNT", timeout=2.0)
        assert count is not None and count.count == 0 and count.mission_type == mission_type
    name = b"@PARAM/param.pck"
    request = struct.pack("<HBBBBBBI", 7, 0, 4, len(name), 0, 0, 0, 0) + name  # OpenFileRO
    g.conn.mav.file_transfer_protocol_send(0, g.sysid, 1, list(request.ljust(251, b"\0")))
    reply = g.wait("FILE_TRANSFER_PROTOCOL", timeout=2.0)
    assert reply is not None and reply.target_system == 250
    seq, _session, opcode, size, req_opcode = struct.unpack_from("<HBBBB", bytes(reply.payload))
    assert (seq, opcode, size, req_opcode) == (8, 129, 1, 4)  # NAK of OpenFileRO
    assert reply.payload[12] == 10  # FileNotFound


def _track(g: Gcs, until, timeout: float) -> list:
    seen = []
    while (m := g.wait("LOCAL_POSITION_NED", timeout=timeout)) is not None:
        seen.append(m)
        if until(m):
            return seen
    raise AssertionError(f"not reached; last {seen[-1:]}")


def test_climb_and_land_speeds_follow_the_parameters(gcs_for):
    g = gcs_for(speedup=20.0)
    g.conn.mav.request_data_stream_send(g.sysid, 1, mavlink.MAV_DATA_STREAM_POSITION, 50, 1)
    take_off(g, 13.0)
    climb = _track(g, lambda m: m.z < -12.95, timeout=5.0)
    assert min(m.vz for m in climb) == pytest.approx(-2.5, abs=0.01)  # WPNAV_SPEED_UP
    assert g.set_mode(LAND) == ACCEPTED
    landing = _track(g, lambda m: m.z > -0.01, timeout=10.0)
    high = [m.vz for m in landing if m.z < -10.5]
    low = [m.vz for m in landing if m.z > -8.0]  # WPNAV_ACCEL_Z's 1 m/s^2 slows it by then
    assert max(high) == pytest.approx(1.5, abs=0.01)  # LAND_SPEED_HIGH 0: WPNAV_SPEED_DN
    assert max(low) == pytest.approx(0.5, abs=0.01)  # LAND_SPEED below LAND_ALT_LOW
    assert disarmed(g, timeout=5.0) is not None


def test_rtl_climbs_to_rtl_alt_hovers_over_home_and_lands(gcs_for):
    g = gcs_for(speedup=5.0, params={"RTL_ALT": 600, "RTL_LOIT_TIME": 2000})
    g.conn.mav.request_data_stream_send(g.sysid, 1, mavlink.MAV_DATA_STREAM_POSITION, 50, 1)
    take_off(g, 3.0)
    _track(g, lambda m: m.z < -2.95, timeout=5.0)
    g.target(10.0, 0.0, -3.0)
    _track(g, lambda m: m.x > 9.95, timeout=5.0)
    assert g.set_mode(RTL) == ACCEPTED
    path = _track(g, lambda m: m.z > -0.01, timeout=15.0)
    assert min(m.z for m in path) == pytest.approx(-6.0, abs=0.1)  # up to RTL_ALT first
    # over home: within the 0.1 m at which the stub's return ends, still at RTL_ALT
    hover = [m for m in path if math.hypot(m.x, m.y) < 0.1 and abs(m.z + 6.0) < 0.05]
    hover_s = (hover[-1].time_boot_ms - hover[0].time_boot_ms) * 1e-3  # simulated time
    assert hover_s == pytest.approx(2.0, abs=0.6)  # RTL_LOIT_TIME over home, then down
    assert disarmed(g, timeout=5.0) is not None


def test_px4_disarms_itself_when_it_does_not_take_off(gcs_for):
    g = gcs_for(flavour="px4")
    g.conn.mav.param_set_send(g.sysid, 1, b"COM_DISARM_PRFLT", 1.0, mavlink.MAV_PARAM_TYPE_REAL32)
    echo = g.wait("PARAM_VALUE", lambda m: m.param_id == "COM_DISARM_PRFLT", timeout=2.0)
    assert echo is not None and echo.param_value == 1.0
    assert g.command(ARM, 1) == ACCEPTED
    assert disarmed(g, timeout=4.0) is not None


def test_sim_command_takes_the_boot_and_parameter_options():
    from tests.sim.test_sim_cli import sim_command

    with sim_command("--origin-delay", "0", "--param", "DISARM_DELAY=4", vehicles=1) as conns:
        g = Gcs(conns[0])
        try:
            g.send_command(mavlink.MAV_CMD_REQUEST_MESSAGE, 49)
            assert g.wait("GPS_GLOBAL_ORIGIN", timeout=2.0) is not None  # booted at once
            g.conn.mav.param_request_read_send(g.sysid, 1, b"DISARM_DELAY", -1)
            value = g.wait("PARAM_VALUE", lambda m: m.param_id == "DISARM_DELAY", timeout=2.0)
            assert value is not None and value.param_value == 4
        finally:
            g.close()
