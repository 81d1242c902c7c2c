"""The messages a stub vehicle streams, encoded from its state (``sim.vehicle``).

Before its EKF origin is set (``origin_ready``) a vehicle sends no position, no origin and no
home, as ArduPilot does: REQUEST_MESSAGE for them is accepted and answered by nothing.
SYS_STATUS says which sensors are present, enabled and healthy: GPS and AHRS turn healthy
with the origin, the pre-arm bit (MAV_SYS_STATUS_PREARM_CHECK) when arming would pass; the
geofence is present, disabled (FENCE_ENABLE 0) and healthy, so no ground station reads a
breach.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import pymap3d
from pymavlink.dialects.v20 import ardupilotmega as mavlink

if TYPE_CHECKING:
    from sim.vehicle import StubVehicle

MESSAGE_IDS = {
    "HEARTBEAT": 0,
    "SYS_STATUS": 1,
    "ATTITUDE": 30,
    "LOCAL_POSITION_NED": 32,
    "GLOBAL_POSITION_INT": 33,
    "GPS_GLOBAL_ORIGIN": 49,
    "AUTOPILOT_VERSION": 148,
    "HOME_POSITION": 242,
}
DEFAULT_INTERVALS_S = {
    "HEARTBEAT": 1.0,
    "SYS_STATUS": 1.0,
    "ATTITUDE": 0.25,
    "LOCAL_POSITION_NED": 0.25,
    "GLOBAL_POSITION_INT": 0.25,
    "GPS_GLOBAL_ORIGIN": 5.0,
    "HOME_POSITION": 5.0,
}
NEED_ORIGIN = {"LOCAL_POSITION_NED", "GLOBAL_POSITION_INT", "GPS_GLOBAL_ORIGIN", "HOME_POSITION"}
SENSORS = (
    mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO
    | mavlink.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | mavlink.MAV_SYS_STATUS_SENSOR_3D_MAG
    | mavlink.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    | mavlink.MAV_SYS_STATUS_SENSOR_GPS
    | mavlink.MAV_SYS_STATUS_AHRS
    | mavlink.MAV_SYS_STATUS_SENSOR_BATTERY
    | mavlink.MAV_SYS_STATUS_GEOFENCE
    | mavlink.MAV_SYS_STATUS_PREARM_CHECK
)
NEEDS_POSITION = mavlink.MAV_SYS_STATUS_SENSOR_GPS | mavlink.MAV_SYS_STATUS_AHRS


def sys_status_bits(v: StubVehicle) -> tuple[int, int, int]:
    """(present, enabled, healthy) sensor bits of SYS_STATUS."""
    enabled = SENSORS
    if not (v.flavour == "ardupilot" and v.params["FENCE_ENABLE"] >= 1):
        enabled &= ~mavlink.MAV_SYS_STATUS_GEOFENCE
    healthy = present = SENSORS
    if v.flavour == "px4":  # PX4 sets the pre-arm health bit only, never the present bit
        present &= ~mavlink.MAV_SYS_STATUS_PREARM_CHECK
    if not v.origin_ready:
        healthy &= ~NEEDS_POSITION
    if v.flavour == "ardupilot" and v.params["SIM_GPS1_ENABLE"] < 1:
        healthy &= ~mavlink.MAV_SYS_STATUS_SENSOR_GPS
    if v.prearm_failure() is not None:
        healthy &= ~mavlink.MAV_SYS_STATUS_PREARM_CHECK
    return present, enabled, healthy


def send(v: StubVehicle, name: str) -> None:
    """Send message ``name`` now (nothing for a position message before the origin)."""
    if name in NEED_ORIGIN and not v.origin_ready:
        return
    mav, b, ms = v.mav, v.body, int(v.sim_s * 1e3)
    lat, lon, alt = v.home
    if name == "HEARTBEAT":
        armed = v.armed
        base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (
            mavlink.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0
        )
        state = mavlink.MAV_STATE_ACTIVE if armed else mavlink.MAV_STATE_STANDBY
        px4 = v.flavour == "px4"
        autopilot = mavlink.MAV_AUTOPILOT_PX4 if px4 else mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
        mav.heartbeat_send(mavlink.MAV_TYPE_QUADROTOR, autopilot, base, v.custom_mode(), state)
    elif name == "SYS_STATUS":
        volts = v.params["SIM_BATT_VOLTAGE"] if v.flavour == "ardupilot" else 12.6
        mav.sys_status_send(*sys_status_bits(v), 500, round(volts * 1e3), -1, 90, 0, 0, 0, 0, 0, 0)
    elif name == "ATTITUDE":
        mav.attitude_send(ms, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    elif name == "LOCAL_POSITION_NED":  # about the EKF origin, which lies above home
        n, e, d = b.reported_position_ned_m + v.wind.offset_ned_m
        mav.local_position_ned_send(ms, n, e, d + v.origin_offset_m, *b.velocity_ned_mps)
    elif name == "GLOBAL_POSITION_INT":
        n, e, d = (float(x) for x in b.reported_position_ned_m + v.wind.offset_ned_m)
        glat, glon, galt = pymap3d.ned2geodetic(n, e, d, lat, lon, alt)
        vn, ve, vd = (int(x) for x in b.velocity_ned_mps * 100)
        mav.global_position_int_send(ms, int(glat * 1e7), int(glon * 1e7), int(galt * 1e3),
                                     int(-d * 1e3), vn, ve, vd, 0)  # fmt: skip
    elif name == "GPS_GLOBAL_ORIGIN":
        mav.gps_global_origin_send(int(lat * 1e7), int(lon * 1e7),
                                   round((alt + v.origin_offset_m) * 1e3), 0)  # fmt: skip
    elif name == "HOME_POSITION":  # x, y, z: home in LOCAL_NED about the origin
        mav.home_position_send(int(lat * 1e7), int(lon * 1e7), round(alt * 1e3), 0.0, 0.0,
                               v.origin_offset_m, [1, 0, 0, 0], 0.0, 0.0, 0.0)  # fmt: skip
    elif name == "AUTOPILOT_VERSION":
        caps = (
            mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
            | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
            | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
            | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
        )  # no CAPABILITY_FTP: MAVFTP requests get a NAK (sim.params)
        if v.flavour == "ardupilot":
            caps |= mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST
        mav.autopilot_version_send(caps, 0, 0, 0, 0, bytes(8), bytes(8), bytes(8), 0, 0,
                                   mav.srcSystem)  # fmt: skip
