"""A SITL-like multicopter that speaks MAVLink 2 the way ArduCopter (or PX4) SITL does.

It streams HEARTBEAT (quadrotor, ArduPilot or PX4, custom mode), SYS_STATUS,
GPS_GLOBAL_ORIGIN, HOME_POSITION, GLOBAL_POSITION_INT, LOCAL_POSITION_NED and ATTITUDE at
rates set by REQUEST_DATA_STREAM or MAV_CMD_SET_MESSAGE_INTERVAL (wall-clock), answers
MAV_CMD_REQUEST_MESSAGE, sends STATUSTEXT, and flies (``sim.motion``) on simulated time
that runs ``speedup`` times the wall clock. Commands (COMMAND_LONG or COMMAND_INT) get a
COMMAND_ACK with ACCEPTED, DENIED (not now), FAILED (pre-arm checks) or UNSUPPORTED.

ArduPilot flavour: modes STABILIZE, GUIDED, LOITER, RTL, LAND, BRAKE by SET_MODE or
MAV_CMD_DO_SET_MODE; arm in STABILIZE/GUIDED/LOITER; MAV_CMD_NAV_TAKEOFF in GUIDED;
SET_POSITION_TARGET_LOCAL_NED (type_mask honoured; LOCAL_NED and offset frames) acted on in
GUIDED once airborne, ignored otherwise. PX4 flavour: PX4 custom-mode encoding, OFFBOARD
entered only while setpoints stream (and left for AUTO.LOITER when they stop for 1 s), no
take-off command needed. Both: after a GCS heartbeat has been seen, ``gcs_failsafe_s`` (5 s,
wall) without one while airborne triggers RTL ("GCS failsafe"); landing disarms. The EKF
origin is also home. A resent command (confirmation > 0, same parameters) is answered with
the first result, not executed twice.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pymap3d
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from sim.motion import MotionLimits, PointMass
from sim.transport import StubTransport
from swarm_isac.mission.modes import ROLES, Flavour, decode_mode, encode_mode, mode_from_set_mode

ACCEPTED, DENIED, FAILED = (
    mavlink.MAV_RESULT_ACCEPTED,
    mavlink.MAV_RESULT_DENIED,
    mavlink.MAV_RESULT_FAILED,
)
UNSUPPORTED = mavlink.MAV_RESULT_UNSUPPORTED
IGNORE_POSITION, IGNORE_VELOCITY = 0b000000111, 0b000111000
STREAM_GROUPS = {  # REQUEST_DATA_STREAM id -> message ids
    mavlink.MAV_DATA_STREAM_EXTENDED_STATUS: ["SYS_STATUS"],
    mavlink.MAV_DATA_STREAM_POSITION: ["GLOBAL_POSITION_INT", "LOCAL_POSITION_NED"],
    mavlink.MAV_DATA_STREAM_EXTRA1: ["ATTITUDE"],
}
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
OFFBOARD_LOSS_S, RTL_ALTITUDE_M, TICK_S = 1.0, 15.0, 0.01
ARMABLE = {
    "ardupilot": {"STABILIZE", "GUIDED", "LOITER"},
    "px4": {"MANUAL", "POSCTL", "ALTCTL", "AUTO.LOITER", "OFFBOARD", "AUTO.READY"},
}


class StubVehicle:
    """One vehicle; ``run()`` serves it until ``stop()`` (or a ``die_after_s`` fault)."""

    def __init__(
        self,
        transport: StubTransport,
        system_id: int,
        origin: tuple[float, float, float],
        flavour: Flavour = "ardupilot",
        speedup: float = 1.0,
        signing_key: bytes | None = None,
        limits: MotionLimits | None = None,
        gcs_failsafe_s: float = 5.0,
    ) -> None:
        self.io, self.flavour, self.speedup, self.origin = transport, flavour, speedup, origin
        self.gcs_failsafe_s = gcs_failsafe_s
        self.mav = mavlink.MAVLink(transport, srcSystem=system_id, srcComponent=1)
        self.mav.robust_parsing = True
        if signing_key is not None:  # sign everything, accept only correctly signed input
            self.mav.signing.secret_key = signing_key
            self.mav.signing.sign_outgoing = True
            self.mav.signing.allow_unsigned_callback = lambda _mav, _msg_id: False
            self.mav.signing.link_id = 0
            self.mav.signing.timestamp = int((time.time() - 1420070400) * 1e5)
        self.body = PointMass(limits or MotionLimits())
        self.mode = "STABILIZE" if flavour == "ardupilot" else "AUTO.LOITER"
        self.armed, self.airborne = False, False
        self.target: np.ndarray | None = None
        self.target_velocity: np.ndarray | None = None
        self.rtl_phase = ""
        self.intervals = dict(DEFAULT_INTERVALS_S)
        self.next_send = dict.fromkeys(self.intervals, 0.0)
        self.boot = time.monotonic()
        self.last_gcs: float | None = None
        self.last_setpoint = -math.inf
        self.last_setpoint_msg = None
        self.armed_at: float | None = None
        self.last_command: tuple[tuple, int] = ((), 0)  # a resend is answered, not redone
        self.running = True

    # main loop
    def run(self) -> None:
        last = time.monotonic()
        while self.running:
            self.io.wait(TICK_S)
            for chunk in self.io.receive():
                for msg in self.mav.parse_buffer(chunk) or []:
                    self.handle(msg)
            now = time.monotonic()
            if self.io.new_peer:  # greet a new ground station at once, not at the next second
                self.io.new_peer = False
                self.next_send["HEARTBEAT"] = now
            self.fly(min(now - last, 0.2) * self.speedup, now)
            last = now
            self.stream(now)
            self.io.flush()
            die = self.io.faults.die_after_s
            if die is not None and self.armed_at is not None and now - self.armed_at > die:
                return

    def stop(self) -> None:
        self.running = False

    def text(self, line: str, severity: int = mavlink.MAV_SEVERITY_INFO) -> None:
        self.mav.statustext_send(severity, line.encode()[:50])

    # flight
    def set_mode(self, name: str) -> None:
        if name == self.mode:
            return  # asking again for the current mode changes nothing
        self.mode, self.rtl_phase = name, ""
        self.target_velocity = None
        role = {v: k for k, v in ROLES[self.flavour].items()}.get(name)
        if role in ("return", "land") and self.armed and not self.airborne:
            self._disarm()  # landed already: the land detector disarms
            self.text("Disarming: landed")
        elif role == "return":
            self.rtl_phase = "climb"
        elif role != "land":
            self.target = self.body.position_ned_m.copy() if self.airborne else None
        if name == "OFFBOARD" and self.last_setpoint_msg is not None:  # fly the streamed one
            self._setpoint(self.last_setpoint_msg)

    def fly(self, dt_s: float, now: float) -> None:
        b, roles = self.body, ROLES[self.flavour]
        gcs_silent = self.last_gcs is not None and now - self.last_gcs > self.gcs_failsafe_s
        if gcs_silent and self.airborne and self.mode not in (roles["return"], roles["land"]):
            self.text("GCS Failsafe: RTL", mavlink.MAV_SEVERITY_CRITICAL)
            self.set_mode(roles["return"])
        if self.mode == "OFFBOARD" and now - self.last_setpoint > OFFBOARD_LOSS_S:
            self.text("Offboard lost: Hold", mavlink.MAV_SEVERITY_WARNING)
            self.set_mode("AUTO.LOITER")
        if self.mode == roles["return"]:
            self._rtl_target()
        elif self.mode == roles["land"]:
            self.target = np.array([*b.position_ned_m[:2], 0.0])
        if not self.armed or (not self.airborne and self.target is None):
            return
        sub = max(1, math.ceil(dt_s / 0.05))
        for _ in range(sub):
            b.step(dt_s / sub, self.target, self.target_velocity)
        self.airborne = not b.on_ground or (self.target is not None and self.target[2] < -0.05)
        if not self.airborne and self.mode in (roles["return"], roles["land"]):
            self.armed, self.armed_at, self.target = False, None, None
            self.text("Disarming: landed")

    def _rtl_target(self) -> None:
        p = self.body.position_ned_m
        if self.rtl_phase == "climb":
            self.target = np.array([p[0], p[1], min(p[2], -RTL_ALTITUDE_M)])
            if abs(p[2] - self.target[2]) < 0.1:
                self.rtl_phase = "return"
        if self.rtl_phase == "return":
            self.target = np.array([0.0, 0.0, p[2] if self.target is None else self.target[2]])
            if math.hypot(p[0], p[1]) < 0.1:
                self.rtl_phase = "land"
        if self.rtl_phase == "land":
            self.target = np.array([0.0, 0.0, 0.0])

    # telemetry
    def stream(self, now: float) -> None:
        for name, interval in self.intervals.items():
            if interval > 0 and now >= self.next_send[name]:
                self.send(name)
                self.next_send[name] = now + interval

    def send(self, name: str) -> None:
        b, ms = self.body, int((time.monotonic() - self.boot) * 1e3)
        lat, lon, alt = self.origin
        if name == "HEARTBEAT":
            base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (
                mavlink.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0
            )
            state = mavlink.MAV_STATE_ACTIVE if self.armed else mavlink.MAV_STATE_STANDBY
            autopilot = (
                mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
                if self.flavour == "ardupilot"
                else mavlink.MAV_AUTOPILOT_PX4
            )
            self.mav.heartbeat_send(
                mavlink.MAV_TYPE_QUADROTOR,
                autopilot,
                base,
                encode_mode(self.flavour, self.mode),
                state,
            )
        elif name == "SYS_STATUS":
            self.mav.sys_status_send(0, 0, 0, 500, 12600, -1, 90, 0, 0, 0, 0, 0, 0)
        elif name == "ATTITUDE":
            self.mav.attitude_send(ms, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        elif name == "LOCAL_POSITION_NED":
            self.mav.local_position_ned_send(ms, *b.position_ned_m, *b.velocity_ned_mps)
        elif name == "GLOBAL_POSITION_INT":
            glat, glon, galt = _ned_to_geodetic(b.position_ned_m, self.origin)
            v = (b.velocity_ned_mps * 100).astype(int)
            self.mav.global_position_int_send(
                ms,
                int(glat * 1e7),
                int(glon * 1e7),
                int(galt * 1e3),
                int(-b.position_ned_m[2] * 1e3),
                int(v[0]),
                int(v[1]),
                int(v[2]),
                0,
            )
        elif name == "GPS_GLOBAL_ORIGIN":
            self.mav.gps_global_origin_send(int(lat * 1e7), int(lon * 1e7), int(alt * 1e3), 0)
        elif name == "HOME_POSITION":
            self.mav.home_position_send(
                int(lat * 1e7),
                int(lon * 1e7),
                int(alt * 1e3),
                0.0,
                0.0,
                0.0,
                [1, 0, 0, 0],
                0.0,
                0.0,
                0.0,
            )
        elif name == "AUTOPILOT_VERSION":
            caps = (
                mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
                | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
            )
            self.mav.autopilot_version_send(
                caps, 0, 0, 0, 0, bytes(8), bytes(8), bytes(8), 0, 0, self.mav.srcSystem
            )

    # input
    def handle(self, msg) -> None:
        kind = msg.get_type()
        if kind == "BAD_DATA":  # garbage, or a message without our signature: ignored
            return
        target = getattr(msg, "target_system", None)
        if target not in (None, 0, self.mav.srcSystem):
            return
        if kind == "HEARTBEAT" and msg.type == mavlink.MAV_TYPE_GCS:
            self.last_gcs = time.monotonic()
        elif kind in ("COMMAND_LONG", "COMMAND_INT"):
            key = (msg.command, *_params(msg))
            resend = getattr(msg, "confirmation", 0) > 0 and key == self.last_command[0]
            result = self.last_command[1] if resend else self.command(msg.command, list(key[1:]))
            self.last_command = (key, result)
            self.mav.command_ack_send(msg.command, result)
        elif kind == "SET_MODE":
            name = decode_mode(self.flavour, msg.custom_mode)
            if not name.startswith("MODE(") and self._mode_allowed(name):
                self.set_mode(name)
        elif kind == "SET_POSITION_TARGET_LOCAL_NED":
            self._setpoint(msg)
        elif kind == "REQUEST_DATA_STREAM":
            for stream_id, names in STREAM_GROUPS.items():
                if msg.req_stream_id in (mavlink.MAV_DATA_STREAM_ALL, stream_id):
                    for name in names:
                        rate = msg.req_message_rate if msg.start_stop else 0
                        self.intervals[name] = 1.0 / rate if rate > 0 else 0.0

    def _mode_allowed(self, name: str) -> bool:
        if name == "OFFBOARD":
            return time.monotonic() - self.last_setpoint < 0.5
        return True

    def command(self, cmd: int, p: list[float]) -> int:
        names = {v: k for k, v in MESSAGE_IDS.items()}
        roles = ROLES[self.flavour]
        if cmd == mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
            return self._arm() if p[0] > 0.5 else self._disarm()
        if cmd == mavlink.MAV_CMD_DO_SET_MODE:
            name = mode_from_set_mode(self.flavour, p[1], p[2])
            if name is None:
                return UNSUPPORTED
            if not self._mode_allowed(name):
                self.text(f"Mode {name}: no setpoint stream", mavlink.MAV_SEVERITY_WARNING)
                return DENIED
            self.set_mode(name)
            return ACCEPTED
        if cmd == mavlink.MAV_CMD_NAV_TAKEOFF:
            if not self.armed or self.airborne or self.mode not in ("GUIDED", "AUTO.LOITER"):
                return DENIED
            alt = p[6] if self.flavour == "ardupilot" else p[6] - self.origin[2]
            self.target = np.array([*self.body.position_ned_m[:2], -max(alt, 1.0)])
            self.airborne = True
            return ACCEPTED
        if cmd == mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            self.set_mode(roles["return"])
            return ACCEPTED
        if cmd == mavlink.MAV_CMD_NAV_LAND:
            self.set_mode(roles["land"])
            return ACCEPTED
        if cmd == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
            name = names.get(int(p[0]))
            if name is None or name == "AUTOPILOT_VERSION":
                return FAILED
            us = p[1]
            self.intervals[name] = DEFAULT_INTERVALS_S[name] if us == 0 else max(us, 0) * 1e-6
            return ACCEPTED
        if cmd == mavlink.MAV_CMD_REQUEST_MESSAGE:
            if int(p[0]) not in names:
                return UNSUPPORTED
            self.send(names[int(p[0])])
            return ACCEPTED
        if cmd == mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            self.send("AUTOPILOT_VERSION")
            return ACCEPTED
        return UNSUPPORTED

    def _arm(self) -> int:
        if self.armed:
            return ACCEPTED
        reason = self.io.faults.refuse_arm
        if reason is None and self.mode not in ARMABLE[self.flavour]:
            reason = f"Mode {self.mode} not armable"
        if reason is not None:
            self.text(f"PreArm: {reason}", mavlink.MAV_SEVERITY_CRITICAL)
            return FAILED
        self.armed, self.armed_at = True, time.monotonic()
        self.text("Arming motors")
        return ACCEPTED

    def _disarm(self) -> int:
        if self.airborne:
            self.text("Disarm: vehicle is flying", mavlink.MAV_SEVERITY_WARNING)
            return DENIED
        self.armed, self.armed_at, self.target = False, None, None
        return ACCEPTED

    def _setpoint(self, msg) -> None:
        self.last_setpoint, self.last_setpoint_msg = time.monotonic(), msg
        active = self.mode == "OFFBOARD" if self.flavour == "px4" else self.mode == "GUIDED"
        if not (active and self.armed):
            return
        if self.flavour == "ardupilot" and not self.airborne:
            return
        mask, frame = msg.type_mask, msg.coordinate_frame
        base = self.body.position_ned_m
        if frame == mavlink.MAV_FRAME_LOCAL_NED:
            wanted = np.array([msg.x, msg.y, msg.z], dtype=float)
        elif frame in (mavlink.MAV_FRAME_LOCAL_OFFSET_NED, mavlink.MAV_FRAME_BODY_OFFSET_NED):
            wanted = base + [msg.x, msg.y, msg.z]
        else:
            return
        if mask & IGNORE_POSITION != IGNORE_POSITION:
            keep = self.target if self.target is not None else base
            self.target = np.array([keep[i] if mask & (1 << i) else wanted[i] for i in range(3)])
            self.target_velocity = None
        elif mask & IGNORE_VELOCITY != IGNORE_VELOCITY:
            v = [
                0.0 if mask & (8 << i) else float(x) for i, x in enumerate((msg.vx, msg.vy, msg.vz))
            ]
            self.target, self.target_velocity = None, np.array(v)
        if self.flavour == "px4" and self.target is not None and self.target[2] < -0.05:
            self.airborne = True


def _params(msg) -> list[float]:
    """COMMAND_LONG / COMMAND_INT -> [param1..param7] (COMMAND_INT x, y are 1e7-scaled)."""
    if msg.get_type() == "COMMAND_LONG":
        return [msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7]
    return [msg.param1, msg.param2, msg.param3, msg.param4, msg.x * 1e-7, msg.y * 1e-7, msg.z]


def _ned_to_geodetic(ned_m: np.ndarray, origin: tuple[float, float, float]) -> tuple:
    n, e, d = (float(v) for v in ned_m)
    return pymap3d.ned2geodetic(n, e, d, *origin)
