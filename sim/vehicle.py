"""A SITL-like multicopter that speaks MAVLink 2 the way ArduCopter (or PX4) SITL does.

It streams HEARTBEAT, SYS_STATUS, GPS_GLOBAL_ORIGIN, HOME_POSITION, GLOBAL_POSITION_INT,
LOCAL_POSITION_NED and ATTITUDE (``sim.telemetry``) at rates set by REQUEST_DATA_STREAM or
MAV_CMD_SET_MESSAGE_INTERVAL (in simulated time, as SITL's), answers
MAV_CMD_REQUEST_MESSAGE, the parameter and mission protocols and MAVFTP (``sim.params``),
sends STATUSTEXT, and flies (``sim.motion``) on simulated time that runs ``speedup`` times
the wall clock (slower when a loaded host cannot tick every 40 ms: the sim never jumps, as
lockstep SITL); its time_boot_ms counts that simulated time, as SITL's does under
SIM_SPEEDUP.

Boot: the EKF origin (and home) is set ``origin_delay_s`` (wall) after start; before that
there is no position, arming fails its pre-arm check and the modes that need a position are
refused. The origin lies ``origin_offset_m`` above home, as a real EKF's does (584.09 m for
a home at 584 m); LOCAL_POSITION_NED is about the origin.

ArduPilot flavour, answering as ArduCopter 4.x does: modes STABILIZE, GUIDED, LOITER, RTL,
LAND, BRAKE by SET_MODE or MAV_CMD_DO_SET_MODE (an unknown one: FAILED, "No such mode");
arm in STABILIZE/GUIDED/LOITER; MAV_CMD_NAV_TAKEOFF in GUIDED while armed on the ground and
not within ``takeoff_refusal_s`` (wall) of arming -- every refusal FAILED, no STATUSTEXT;
disarm in flight FAILED. A resent command (confirmation > 0) is judged again in the state
now. SET_POSITION_TARGET_LOCAL_NED (type_mask honoured; LOCAL_NED and offset frames) is
acted on in GUIDED once airborne. Speeds, landing, RTL and the auto-disarm: ``sim.flight``.

PX4 flavour, answering as PX4 SIH SITL did (docs/sitl.md): PX4 custom-mode encoding; the
health checks pass ``health_delay_s`` (wall) after the origin -- before, an ARM gets
TEMPORARILY_REJECTED "Arming denied: Resolve system health failures first", a GCS hears
"Preflight Fail: ...", and SYS_STATUS has the pre-arm health bit clear (its present bit is
never set); it arms in AUTO.LOITER, AUTO.TAKEOFF, OFFBOARD, AUTO.READY (no RC: no manual
modes). Every DO_SET_MODE is answered twice, ACCEPTED by the MAVLink receiver, then
commander's ACCEPTED, or TEMPORARILY_REJECTED with "Unsupported main mode" / "Unsupported
auto mode"; mode switches are not checked while disarmed, and armed OFFBOARD is entered only
under a setpoint stream. Setpoints that stop for COM_OF_LOSS_T in flight: "Failsafe
activated" and AUTO.RTL. NAV_TAKEOFF is ACCEPTED even disarmed (the mode becomes
AUTO.TAKEOFF; no altitude: MIS_TAKEOFF_ALT), Hold at the altitude; a disarm in flight gets
TEMPORARILY_REJECTED "Disarming denied: not landed"; a resent command gets its first answer.

ArduPilot: after a GCS heartbeat has been seen, the GCS failsafe timeout (5 s, wall) without
one while airborne triggers RTL ("GCS Failsafe: RTL"); PX4 only says "Connection to ground
station lost".
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from sim import telemetry
from sim.flight import FlightModes
from sim.motion import MotionLimits, PointMass
from sim.params import ParamStore, answer_housekeeping
from sim.telemetry import DEFAULT_INTERVALS_S, MESSAGE_IDS
from sim.transport import StubTransport
from sim.wind import Wind
from swarm_isac.mission.modes import (
    PX4_MODES,
    ROLES,
    Flavour,
    decode_mode,
    encode_mode,
    mode_from_set_mode,
)
from swarm_isac.vehicles import response_params

ACCEPTED = mavlink.MAV_RESULT_ACCEPTED
FAILED, UNSUPPORTED = mavlink.MAV_RESULT_FAILED, mavlink.MAV_RESULT_UNSUPPORTED
BUSY = mavlink.MAV_RESULT_TEMPORARILY_REJECTED
IGNORE_POSITION, IGNORE_VELOCITY = 0b000000111, 0b000111000
STREAM_GROUPS = {  # REQUEST_DATA_STREAM id -> message ids
    mavlink.MAV_DATA_STREAM_EXTENDED_STATUS: ["SYS_STATUS"],
    mavlink.MAV_DATA_STREAM_POSITION: ["GLOBAL_POSITION_INT", "LOCAL_POSITION_NED"],
    mavlink.MAV_DATA_STREAM_EXTRA1: ["ATTITUDE"],
}
TICK_S, PREARM_REPORT_S = 0.01, 30.0
FLAVOUR_RESPONSES = {"ardupilot": "arducopter", "px4": "px4"}  # the response model it flies
MAX_TICK_S = 0.04  # wall time one tick may simulate: a slower host slows the sim, as lockstep SITL
ARMABLE = {
    "ardupilot": {"STABILIZE", "GUIDED", "LOITER"},
    "px4": {"AUTO.LOITER", "AUTO.TAKEOFF", "OFFBOARD", "AUTO.READY"},  # no RC: no manual modes
}
NEEDS_POSITION = {"GUIDED", "LOITER", "RTL", "BRAKE"}  # ArduCopter modes refused without one
DEFAULT_ORIGIN_DELAY_S, DEFAULT_ORIGIN_OFFSET_M = 2.0, 0.09
DEFAULT_TAKEOFF_REFUSAL_S = {"ardupilot": 2.0, "px4": 0.0}
# wall s from the origin until the health checks pass: PX4 SIH has its origin at 1.7-1.8 s
# and first accepts an arm at 4.3-4.8 s (the heading estimate settles); ArduPilot at once
DEFAULT_HEALTH_DELAY_S = {"ardupilot": 0.0, "px4": 2.6}


class StubVehicle(FlightModes):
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
        origin_delay_s: float = DEFAULT_ORIGIN_DELAY_S,
        origin_offset_m: float = DEFAULT_ORIGIN_OFFSET_M,
        takeoff_refusal_s: float | None = None,
        params: dict[str, float] | None = None,
        health_delay_s: float | None = None,
    ) -> None:
        self.io, self.flavour, self.speedup, self.home = transport, flavour, speedup, origin
        self.health_delay_s = (
            DEFAULT_HEALTH_DELAY_S[flavour] if health_delay_s is None else health_delay_s
        )
        self.origin_delay_s, self.origin_offset_m = origin_delay_s, origin_offset_m
        self.takeoff_refusal_s = (
            DEFAULT_TAKEOFF_REFUSAL_S[flavour] if takeoff_refusal_s is None else takeoff_refusal_s
        )
        self.mav = mavlink.MAVLink(transport, srcSystem=system_id, srcComponent=1)
        self.mav.robust_parsing = True
        if signing_key is not None:  # sign everything, accept only correctly signed input
            self.mav.signing.secret_key = signing_key
            self.mav.signing.sign_outgoing = True
            self.mav.signing.allow_unsigned_callback = lambda _mav, _msg_id: False
            self.mav.signing.link_id = 0
            self.mav.signing.timestamp = int((time.time() - 1420070400) * 1e5)
        if flavour == "ardupilot":
            params = {"FS_GCS_TIMEOUT": gcs_failsafe_s, **(params or {})}
        self.gcs_failsafe_s = gcs_failsafe_s
        self.params = ParamStore(self.mav, flavour, params, self._param_changed)
        self.limits = limits or MotionLimits()
        self.body = PointMass(self.limits, response_params(FLAVOUR_RESPONSES[flavour]))
        self.wind = Wind(seed=system_id)
        self._param_changed("", 0.0)
        self.mode = "STABILIZE" if flavour == "ardupilot" else "AUTO.LOITER"
        self.armed, self.airborne, self.flown = False, False, False
        self.target: np.ndarray | None = None
        self.target_velocity: np.ndarray | None = None
        self.rtl_phase, self.rtl_loiter_s, self.landed_s = "", 0.0, 0.0
        self.intervals = dict(DEFAULT_INTERVALS_S)
        self.next_send = dict.fromkeys(self.intervals, 0.0)
        self.boot = time.monotonic()
        self.sim_s = 0.0  # simulated seconds since boot: time_boot_ms, as SITL reports it
        self.origin_ready = origin_delay_s <= 0
        self.last_gcs: float | None = None
        self.last_setpoint = -math.inf
        self.last_setpoint_msg = None
        self.armed_at: float | None = None
        self.ground_since: float | None = None  # wall time armed on the ground began
        self.gps_lost_at: float | None = None  # wall time SIM_GPS1_ENABLE went 0 in flight
        self.battery_low_since: float | None = None  # wall time under BATT_LOW_VOLT began
        self.ekf_failsafe = self.battery_failsafe = self.gcs_lost = False
        self.next_prearm_text = 0.0
        self.last_command: tuple[tuple, int] = ((), 0)  # PX4: a resend is answered, not redone
        self.ack_lost = False
        self.running = True

    def _param_changed(self, _name: str, _value: float) -> None:
        p = self.params
        if self.flavour == "ardupilot":
            self.limits = dataclasses.replace(
                self.limits,
                max_speed_h_mps=p["WPNAV_SPEED"] / 100,
                max_climb_mps=p["WPNAV_SPEED_UP"] / 100,
                max_descent_mps=p["WPNAV_SPEED_DN"] / 100,
            )
            self.gcs_failsafe_s = p["FS_GCS_TIMEOUT"] if p["FS_GCS_ENABLE"] >= 1 else math.inf
        self.body.limits = self.limits

    # main loop
    def run(self) -> None:
        last = time.monotonic()
        while self.running:
            self.io.wait(TICK_S)  # wakes as input arrives: "now" is its arrival
            now = time.monotonic()
            dt_s = min(now - last, MAX_TICK_S) * self.speedup
            self.sim_s += dt_s
            self.fly(dt_s, now)  # up to the input's arrival on the commands before it
            last = now
            for chunk in self.io.receive():
                for msg in self.mav.parse_buffer(chunk) or []:
                    self.handle(msg)
            if self.io.new_peer:  # greet a new ground station at once, not at the next second
                self.io.new_peer = False
                self.next_send["HEARTBEAT"] = self.sim_s
            self._boot(now)
            self.stream(self.sim_s)
            self.io.flush()
            die = self.io.faults.die_after_s
            if die is not None and self.armed_at is not None and now - self.armed_at > die:
                return

    def stop(self) -> None:
        self.running = False

    def text(self, line: str, severity: int = mavlink.MAV_SEVERITY_INFO) -> None:
        self.mav.statustext_send(severity, line.encode()[:50])

    def _boot(self, now: float) -> None:
        """The EKF origin once its delay has passed; pre-arm failures every 30 s to a GCS."""
        if not self.origin_ready and now - self.boot >= self.origin_delay_s:
            self.origin_ready = True
            self.next_send["GPS_GLOBAL_ORIGIN"] = self.next_send["HOME_POSITION"] = self.sim_s
            if self.flavour == "ardupilot":
                self.text("EKF3 IMU0 origin set")
        failure = self.prearm_failure()
        heard = self.last_gcs is not None and not self.armed
        if failure and heard and now >= self.next_prearm_text:
            prefix = "PreArm" if self.flavour == "ardupilot" else "Preflight Fail"
            self.text(f"{prefix}: {failure}", mavlink.MAV_SEVERITY_CRITICAL)
            self.next_prearm_text = now + PREARM_REPORT_S

    def prearm_failure(self) -> str | None:
        """Why arming would fail now (the pre-arm checks), or None."""
        if self.io.faults.refuse_arm is not None:
            return self.io.faults.refuse_arm
        if not self.origin_ready:
            return "Need Position Estimate"
        if time.monotonic() - self.boot < self.origin_delay_s + self.health_delay_s:
            return "heading estimate not stable"
        return None

    def custom_mode(self) -> int:
        return encode_mode(self.flavour, self.mode)

    def stream(self, sim_s: float) -> None:
        """Each stream at its rate in simulated time, as SITL's scheduler runs them (at a
        speed-up, the ground station hears them that much faster; at most once a tick)."""
        for name, interval in self.intervals.items():
            if interval > 0 and sim_s >= self.next_send[name]:
                self.send(name)
                self.next_send[name] = sim_s + interval

    def send(self, name: str) -> None:
        telemetry.send(self, name)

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
            if resend and self.flavour == "px4":
                result = self.last_command[1]
            else:  # ArduPilot judges every copy of a command afresh
                result = self.command(msg.command, list(key[1:]))
            self.last_command = (key, result)
            if self.io.faults.lose_first_ack == msg.command and not self.ack_lost:
                self.ack_lost = True  # a fault: this answer never arrives
                return
            if self.flavour == "px4" and msg.command == mavlink.MAV_CMD_DO_SET_MODE:
                self.mav.command_ack_send(msg.command, ACCEPTED)  # PX4's mavlink receiver
            self.mav.command_ack_send(msg.command, result)
        elif kind == "SET_MODE":
            name = decode_mode(self.flavour, msg.custom_mode)
            if not name.startswith("MODE(") and self._mode_refusal(name) is None:
                self.set_mode(name)
        elif kind == "SET_POSITION_TARGET_LOCAL_NED":
            self._setpoint(msg)
        elif kind == "REQUEST_DATA_STREAM":
            for stream_id, names in STREAM_GROUPS.items():
                if msg.req_stream_id in (mavlink.MAV_DATA_STREAM_ALL, stream_id):
                    for name in names:
                        rate = msg.req_message_rate if msg.start_stop else 0
                        self.intervals[name] = 1.0 / rate if rate > 0 else 0.0
        elif not self.params.handle(msg):
            answer_housekeeping(self.mav, msg)

    def _mode_refusal(self, name: str) -> str | None:
        """Why mode ``name`` cannot be entered now (a STATUSTEXT line), or None."""
        if name == "OFFBOARD" and time.monotonic() - self.last_setpoint >= 0.5:
            return f"Mode {name}: no setpoint stream"
        if self.flavour == "ardupilot" and name in NEEDS_POSITION and not self.origin_ready:
            return f"Mode change failed: {name} requires position"
        return None

    def command(self, cmd: int, p: list[float]) -> int:
        names = {v: k for k, v in MESSAGE_IDS.items()}
        ardupilot, roles = self.flavour == "ardupilot", ROLES[self.flavour]
        if cmd == mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
            return self._arm() if p[0] > 0.5 else self._disarm()
        if cmd == mavlink.MAV_CMD_DO_SET_MODE:
            name = mode_from_set_mode(self.flavour, p[1], p[2])
            if name is None:
                if not ardupilot:  # then commander's answer (the receiver's came first)
                    which = "auto" if int(p[1]) == PX4_MODES["AUTO.LOITER"][0] else "main"
                    self.text(f"Unsupported {which} mode", mavlink.MAV_SEVERITY_CRITICAL)
                    return BUSY
                self.text(f"No such mode {int(p[1])}", mavlink.MAV_SEVERITY_WARNING)
                return FAILED
            refusal = self._mode_refusal(name)
            if refusal is not None and (ardupilot or self.armed):  # PX4: unchecked disarmed
                self.text(refusal, mavlink.MAV_SEVERITY_WARNING)
                return FAILED if ardupilot else BUSY
            self.set_mode(name)
            return ACCEPTED
        if cmd == mavlink.MAV_CMD_NAV_TAKEOFF:
            return self._take_off(p[6])
        if cmd in (mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH, mavlink.MAV_CMD_NAV_LAND):
            name = roles["return" if cmd == mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH else "land"]
            if self._mode_refusal(name) is not None:
                return FAILED
            self.set_mode(name)
            return ACCEPTED
        if cmd == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
            name = names.get(int(p[0]))
            if name is None or name == "AUTOPILOT_VERSION":
                return FAILED
            us = p[1]
            interval = DEFAULT_INTERVALS_S[name] if us == 0 else max(us, 0) * 1e-6
            self.intervals[name] = interval
            self.next_send[name] = min(self.next_send[name], self.sim_s + interval)
            return ACCEPTED
        if cmd == mavlink.MAV_CMD_REQUEST_MESSAGE:
            if int(p[0]) not in names:
                return UNSUPPORTED
            self.send(names[int(p[0])])  # nothing for an origin or home not yet set
            return ACCEPTED
        if cmd == mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            self.send("AUTOPILOT_VERSION")
            return ACCEPTED
        return UNSUPPORTED

    def _take_off(self, altitude: float) -> int:
        if self.flavour == "px4":  # accepted even disarmed: the mode becomes AUTO.TAKEOFF
            self.set_mode("AUTO.TAKEOFF")
            if not self.armed:
                return ACCEPTED
            if math.isnan(altitude):  # no altitude given: MIS_TAKEOFF_ALT above home
                altitude = self.home[2] + self.params["MIS_TAKEOFF_ALT"]
                self.text(f"Using default takeoff altitude: {self.params['MIS_TAKEOFF_ALT']:.1f} m")
            altitude -= self.home[2]  # PX4's param7 is AMSL
        elif not self.armed or self.airborne or self.mode != "GUIDED":
            return FAILED  # ArduCopter: do_user_takeoff() false, no STATUSTEXT
        elif time.monotonic() - self.armed_at < self.takeoff_refusal_s:
            return FAILED  # motors still spooling up: ArduCopter refuses the first try
        self.target = np.array([*self.body.position_ned_m[:2], -max(altitude, 1.0)])
        self.airborne, self.ground_since = True, None
        return ACCEPTED

    def _arm(self) -> int:
        if self.armed:
            return ACCEPTED
        reason = self.prearm_failure()
        if reason is None and self.mode not in ARMABLE[self.flavour]:
            reason = f"Mode {self.mode} not armable"
        if reason is not None and self.flavour == "px4":
            denied = "Arming denied: Resolve system health failures first"
            self.text(denied, mavlink.MAV_SEVERITY_CRITICAL)
            return BUSY
        if reason is not None:
            self.text(f"PreArm: {reason}", mavlink.MAV_SEVERITY_CRITICAL)
            return FAILED
        self.armed, self.armed_at = True, time.monotonic()
        self.ground_since = self.armed_at
        self.text("Arming motors")
        return ACCEPTED

    def _disarm(self) -> int:
        if self.airborne:
            if self.flavour == "ardupilot":
                return FAILED  # ArduCopter: no force, no disarm in flight, no STATUSTEXT
            self.text("Disarming denied: not landed", mavlink.MAV_SEVERITY_CRITICAL)
            return BUSY
        self.armed, self.armed_at, self.target, self.ground_since = False, None, None, None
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
        if frame == mavlink.MAV_FRAME_LOCAL_NED:  # about the EKF origin -> about home
            wanted = np.array([msg.x, msg.y, msg.z - self.origin_offset_m], dtype=float)
        elif frame in (mavlink.MAV_FRAME_LOCAL_OFFSET_NED, mavlink.MAV_FRAME_BODY_OFFSET_NED):
            wanted = base + [msg.x, msg.y, msg.z]
        else:
            return
        v = [0.0 if mask & (8 << i) else float(x) for i, x in enumerate((msg.vx, msg.vy, msg.vz))]
        velocity = None if mask & IGNORE_VELOCITY == IGNORE_VELOCITY else np.array(v)
        if mask & IGNORE_POSITION != IGNORE_POSITION:  # a position, with any velocity as its
            keep = self.target if self.target is not None else base  # feed-forward
            self.target = np.array([keep[i] if mask & (1 << i) else wanted[i] for i in range(3)])
            self.target_velocity = velocity
        elif velocity is not None:
            self.target, self.target_velocity = None, velocity
        if self.flavour == "px4" and self.target is not None and self.target[2] < -0.05:
            self.airborne, self.ground_since = True, None


def _params(msg) -> list[float]:
    """COMMAND_LONG / COMMAND_INT -> [param1..param7] (COMMAND_INT x, y are 1e7-scaled)."""
    if msg.get_type() == "COMMAND_LONG":
        return [msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7]
    return [msg.param1, msg.param2, msg.param3, msg.param4, msg.x * 1e-7, msg.y * 1e-7, msg.z]
