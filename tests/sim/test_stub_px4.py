"""The stub's PX4 flavour answers as PX4 SIH SITL did (../shared/tools/px4-sitl.md's table,
docs/sitl.md): the health delay before arming, the two ACKs of every DO_SET_MODE, a take-off
accepted while disarmed, a disarm refused in flight, the offboard-loss failsafe."""

from __future__ import annotations

import math
import time

from swarm_isac.mission.modes import encode_mode
from tests.sim.gcs import Gcs, mavlink

ARM, SET_MODE, TAKEOFF = (
    mavlink.MAV_CMD_COMPONENT_ARM_DISARM,
    mavlink.MAV_CMD_DO_SET_MODE,
    mavlink.MAV_CMD_NAV_TAKEOFF,
)
ACCEPTED, BUSY = mavlink.MAV_RESULT_ACCEPTED, mavlink.MAV_RESULT_TEMPORARILY_REJECTED
OFFBOARD = (6, 0)


def acks(g: Gcs, cmd: int, *params: float, window_s: float = 0.5) -> list[int]:
    """Every COMMAND_ACK result for one command within ``window_s``."""
    g.send_command(cmd, *params)
    out, deadline = [], time.monotonic() + window_s
    while (left := deadline - time.monotonic()) > 0:
        ack = g.wait("COMMAND_ACK", lambda m: m.command == cmd, timeout=left)
        if ack is not None:
            out.append(ack.result)
    return out


def mode_of(g: Gcs, name: str, timeout: float = 3.0):
    return g.wait("HEARTBEAT", lambda m: m.custom_mode == encode_mode("px4", name), timeout)


def test_arming_waits_for_the_health_checks(gcs_for):
    g = gcs_for(flavour="px4", health_delay_s=1.5)
    assert g.command(ARM, 1) == BUSY
    denied = "Arming denied: Resolve system health failures first"[:50]  # STATUSTEXT's 50
    assert denied in g.texts
    status = g.wait("SYS_STATUS", timeout=2.0)
    prearm = mavlink.MAV_SYS_STATUS_PREARM_CHECK
    assert not status.onboard_control_sensors_present & prearm  # PX4 never sets it
    assert not status.onboard_control_sensors_health & prearm
    healthy = g.wait("SYS_STATUS", lambda m: m.onboard_control_sensors_health & prearm, 3.0)
    assert healthy is not None
    assert g.command(ARM, 1) == ACCEPTED


def test_every_mode_change_is_answered_twice(gcs_for):
    g = gcs_for(flavour="px4")
    assert acks(g, SET_MODE, 1, 4, 3) == [ACCEPTED, ACCEPTED]  # AUTO.LOITER
    assert acks(g, SET_MODE, 1, 99, 0) == [ACCEPTED, BUSY]
    assert "Unsupported main mode" in g.texts
    assert acks(g, SET_MODE, 1, 4, 99) == [ACCEPTED, BUSY]
    assert "Unsupported auto mode" in g.texts
    # disarmed, PX4 does not check a mode switch: OFFBOARD without any setpoint is entered
    assert acks(g, SET_MODE, 1, *OFFBOARD) == [ACCEPTED, ACCEPTED]
    assert mode_of(g, "OFFBOARD") is not None


def test_take_off_is_accepted_disarmed_and_disarm_refused_in_flight(gcs_for):
    g = gcs_for(flavour="px4", speedup=20.0)
    assert g.command(TAKEOFF, 0, 0, 0, 0, 0, 0, math.nan) == ACCEPTED  # disarmed
    hb = mode_of(g, "AUTO.TAKEOFF")
    assert hb is not None and not hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    assert g.command(ARM, 1) == ACCEPTED
    assert g.command(TAKEOFF, 0, 0, 0, 0, 0, 0, math.nan) == ACCEPTED
    assert "Using default takeoff altitude: 2.5 m" in g.texts
    assert g.wait("LOCAL_POSITION_NED", lambda m: m.z < -2.4, timeout=5.0) is not None
    assert mode_of(g, "AUTO.LOITER") is not None  # at the altitude: Hold
    assert g.command(ARM, 0) == BUSY
    assert "Disarming denied: not landed" in g.texts


def test_offboard_needs_a_stream_and_its_loss_returns_home(gcs_for):
    g = gcs_for(flavour="px4", speedup=20.0)
    assert g.command(ARM, 1) == ACCEPTED
    assert acks(g, SET_MODE, 1, *OFFBOARD) == [ACCEPTED, BUSY]  # armed, no setpoints
    for _ in range(5):
        g.target(0.0, 0.0, -5.0)
        time.sleep(0.05)
    assert acks(g, SET_MODE, 1, *OFFBOARD) == [ACCEPTED, ACCEPTED]
    assert g.wait("LOCAL_POSITION_NED", lambda m: m.z < -4.9, timeout=10.0) is not None
    assert mode_of(g, "AUTO.RTL", timeout=5.0) is not None  # the stream stopped
    assert "Failsafe activated" in g.texts


def test_gcs_loss_is_only_reported_and_rtl_near_home_does_not_climb(gcs_for):
    g = gcs_for(flavour="px4", speedup=2.0, gcs_failsafe_s=1.0)
    assert g.command(ARM, 1) == ACCEPTED
    assert g.command(TAKEOFF, 0, 0, 0, 0, 0, 0, math.nan) == ACCEPTED
    assert mode_of(g, "AUTO.LOITER", timeout=5.0) is not None
    g.heartbeat = False  # the ground station goes silent: NAV_DLL_ACT 0, no failsafe
    lost = g.wait("STATUSTEXT", lambda m: m.text == "Connection to ground station lost", 5.0)
    assert lost is not None
    assert mode_of(g, "AUTO.LOITER", timeout=2.0) is not None
    g.heartbeat = True
    assert acks(g, SET_MODE, 1, 4, 5) == [ACCEPTED, ACCEPTED]  # AUTO.RTL, over home
    heights, deadline = [], time.monotonic() + 10.0
    while "Disarming: landed" not in g.texts and time.monotonic() < deadline:
        if (m := g.wait("LOCAL_POSITION_NED", timeout=0.5)) is not None:
            heights.append(-m.z)
    assert "Disarming: landed" in g.texts
    assert max(heights) < 2.6  # it returned at 2.5 m (PX4 SIH: "10 m above destination")
