"""The stub vehicle speaks MAVLink the way ArduCopter / PX4 SITL do."""

from __future__ import annotations

import time

import numpy as np

from sim.transport import Faults
from swarm_isac.mission.spec import signing_secret
from tests.sim.gcs import Gcs, mavlink

GUIDED, STABILIZE, RTL = 4, 0, 6
ACCEPTED, DENIED = mavlink.MAV_RESULT_ACCEPTED, mavlink.MAV_RESULT_DENIED
FAILED, UNSUPPORTED = mavlink.MAV_RESULT_FAILED, mavlink.MAV_RESULT_UNSUPPORTED


def airborne(g: Gcs, alt: float = 10.0) -> None:
    assert g.set_mode(GUIDED) == ACCEPTED
    assert g.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == ACCEPTED
    assert g.command(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, alt) == ACCEPTED
    assert g.wait("LOCAL_POSITION_NED", lambda m: m.z < -alt + 0.05, timeout=10.0) is not None


def test_heartbeat_origin_and_streams(gcs_for):
    g = gcs_for(speedup=20.0)
    assert g.hb.type == mavlink.MAV_TYPE_QUADROTOR
    assert g.hb.autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
    assert g.hb.custom_mode == STABILIZE
    g.send_command(mavlink.MAV_CMD_REQUEST_MESSAGE, 49)
    origin = g.wait("GPS_GLOBAL_ORIGIN", timeout=1.0)
    assert origin is not None and abs(origin.latitude * 1e-7 - g.swarm.origins[0][0]) < 1e-6
    for kind in ("SYS_STATUS", "GLOBAL_POSITION_INT", "ATTITUDE"):
        assert g.wait(kind, timeout=2.0) is not None, kind
    g.send_command(mavlink.MAV_CMD_REQUEST_MESSAGE, 242)
    assert g.wait("HOME_POSITION", timeout=1.0) is not None
    assert g.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 32, -1) == ACCEPTED
    g.conn.recv_match(type="LOCAL_POSITION_NED", blocking=True, timeout=0.3)  # one in flight
    assert g.position(timeout=1.0) is None
    g.conn.mav.request_data_stream_send(g.sysid, 1, mavlink.MAV_DATA_STREAM_POSITION, 20, 1)
    assert g.position(timeout=1.0) is not None
    assert g.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 9999, 1000) == FAILED


def test_command_ack_results(gcs_for):
    g = gcs_for(faults=Faults(refuse_arm="Throttle below failsafe"))
    assert g.command(mavlink.MAV_CMD_DO_FLIGHTTERMINATION, 1) == UNSUPPORTED
    assert g.command(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 10) == FAILED  # disarmed
    assert g.set_mode(12345) == FAILED  # as ArduCopter: "No such mode"
    assert g.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == FAILED
    assert "PreArm: Throttle below failsafe" in g.texts


def test_arming_checks_the_mode(gcs_for):
    g = gcs_for()
    assert g.set_mode(RTL) == ACCEPTED
    assert g.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == FAILED
    assert g.set_mode(GUIDED) == ACCEPTED
    assert g.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == ACCEPTED
    assert g.wait("HEARTBEAT", lambda m: m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)


def test_position_targets_only_in_guided_and_type_mask_honoured(gcs_for):
    g = gcs_for(speedup=20.0)
    airborne(g)
    g.conn.mav.set_mode_send(g.sysid, 1, 5)  # SET_MODE -> LOITER: targets ignored
    assert g.wait("HEARTBEAT", lambda m: m.custom_mode == 5) is not None
    g.target(30.0, 0.0, -10.0)
    time.sleep(0.3)
    assert abs(g.position().x) < 0.05
    assert g.set_mode(GUIDED) == ACCEPTED
    g.target(30.0, 5.0, -99.0, mask=0x0DF8 | 0b100)  # z ignored: altitude kept
    reached = g.wait("LOCAL_POSITION_NED", lambda m: abs(m.x - 30) < 0.05 and abs(m.y - 5) < 0.05,
                     timeout=10.0)  # fmt: skip
    # altitude kept (to within the report's 0.1 s of motion between the model's steps)
    assert reached is not None and abs(reached.z + 10.0) < 0.1
    g.target(0, 0, 0, mask=0b110111000111, vel=(0.0, -2.0, 0.0))  # velocity only: west
    moving = g.wait("LOCAL_POSITION_NED", lambda m: m.y < 0.0, timeout=10.0)
    assert moving is not None and abs(moving.vy + 2.0) < 0.05 and abs(moving.z + 10) < 0.1
    g.target(1.0, 0.0, 0.0, frame=mavlink.MAV_FRAME_LOCAL_OFFSET_NED)
    assert g.wait("LOCAL_POSITION_NED", lambda m: abs(m.vy) < 1e-3, timeout=10.0) is not None


def test_speed_and_acceleration_limits(gcs_for):
    g = gcs_for(speedup=10.0)
    airborne(g, 5.0)
    g.target(200.0, 0.0, -5.0)
    speeds, last_v, accels, t_last = [], None, [], None
    while (m := g.position()) is not None and m.x < 150.0:
        v = np.array([m.vx, m.vy, m.vz])
        speeds.append(np.hypot(m.vx, m.vy))
        if last_v is not None and m.time_boot_ms > t_last:
            dt_sim = (m.time_boot_ms - t_last) * 1e-3  # simulated time, as SITL reports it
            accels.append(np.linalg.norm(v - last_v) / dt_sim)
        last_v, t_last = v, m.time_boot_ms
    assert max(speeds) <= 10.0 + 1e-3 and max(speeds) > 9.0
    assert max(accels) <= 5.0 * 1.5  # sampled once per loop tick: a loose bound


def test_gcs_heartbeat_loss_triggers_rtl_and_landing_disarms(gcs_for):
    g = gcs_for(speedup=20.0, gcs_failsafe_s=0.5)
    airborne(g, 10.0)
    g.heartbeat = False
    assert g.wait("HEARTBEAT", lambda m: m.custom_mode == RTL, timeout=5.0) is not None
    assert "GCS Failsafe: RTL" in g.texts
    landed = g.wait("HEARTBEAT", lambda m: not m.base_mode & 128, timeout=20.0)
    assert landed is not None
    home = g.position()
    assert np.hypot(home.x, home.y) < 0.2 and home.z > -0.1


def test_signing_rejects_unsigned_and_wrongly_signed_commands(gcs_for):
    key = "swarm secret"
    for gcs_key in (None, signing_secret("not the key")):
        g = gcs_for(key=key, gcs_key=gcs_key)
        assert g.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1, timeout=1.0) is None
        assert g.wait("HEARTBEAT", lambda m: m.base_mode & 128, timeout=1.0) is None
    g = gcs_for(key=key, gcs_key=signing_secret(key))
    assert g.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == ACCEPTED


def test_dies_mid_flight(stub_swarm):
    swarm = stub_swarm(1, faults=Faults(die_after_s=0.3), origin_delay_s=0.0)
    g = Gcs(swarm.connection_strings[0])
    try:
        assert g.set_mode(GUIDED) == ACCEPTED
        assert g.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == ACCEPTED
        swarm.procs[0].wait(timeout=10.0)
        assert not swarm.alive(0)
    finally:
        g.close()


def test_brake_holds_and_land_disarms(gcs_for):
    g = gcs_for(speedup=10.0)  # at 20 a loaded host's long ticks once landed 0.67 m off
    airborne(g, 10.0)
    g.target(100.0, 0.0, -10.0)
    assert g.wait("LOCAL_POSITION_NED", lambda m: m.x > 5.0, timeout=5.0) is not None
    assert g.set_mode(17) == ACCEPTED  # BRAKE
    # at rest: two reports in a row still and at one place (a single |vx| ~ 0 can be the apex
    # of the brake's overshoot, a long tick on a loaded host landing on it)
    last = [None]

    def at_rest(m) -> bool:
        prev, last[0] = last[0], m
        return prev is not None and abs(m.vx) < 1e-3 and abs(m.x - prev.x) < 1e-3

    stopped = g.wait("LOCAL_POSITION_NED", at_rest, timeout=10.0)
    assert stopped is not None and stopped.x < 100.0
    assert g.command(mavlink.MAV_CMD_NAV_LAND) == ACCEPTED
    assert g.wait("HEARTBEAT", lambda m: not m.base_mode & 128, timeout=20.0) is not None
    landed = g.position()
    assert abs(landed.x - stopped.x) < 0.05 and landed.z > -0.1
