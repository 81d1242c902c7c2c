"""The ``mavlink`` link (pymavlink): ArduPilot GUIDED or PX4 OFFBOARD, told apart by the
vehicle's HEARTBEAT.autopilot.

Connection strings are pymavlink's: ``udpout:HOST:PORT`` (we send first; what the built-in
stubs and SITL's ``--out`` ports expect), ``udpin:HOST:PORT``, ``tcp:HOST:PORT``, or a
serial device ``/dev/ttyUSB0,57600``. MAVLink 2 throughout; with a signing key every
message sent is signed. Two threads per link: a receiver that keeps ``VehicleState``
current (it survives any bytes the radio delivers), and a keep-alive that sends the GCS
heartbeat at 1 Hz, asks for the EKF origin each second until a booting autopilot has one,
re-asserts a requested hold/return mode until the vehicle reports it,
and re-sends the last position target at 10 Hz in OFFBOARD (PX4 leaves OFFBOARD when the
stream stops).
"""

from __future__ import annotations

import os
import threading
import time

import numpy as np

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402 -- MAVLINK20 must be set before the import

from swarm_isac.mission.frames import Geodetic  # noqa: E402
from swarm_isac.mission.links.base import (  # noqa: E402
    FlightSpeeds,
    LinkError,
    VehicleState,
    wait_for,
)
from swarm_isac.mission.links.readiness import (  # noqa: E402
    SPEED_PARAMS,
    missing_items,
    prearm_passing,
    speeds_from_params,
    speeds_known,
)
from swarm_isac.mission.links.tap import FrameTap  # noqa: E402
from swarm_isac.mission.modes import (  # noqa: E402
    ROLES,
    Flavour,
    decode_mode,
    set_mode_params,
)

mavlink = mavutil.mavlink
POSITION_ONLY_MASK = 0x0DF8  # ignore velocity, acceleration, yaw and yaw rate
POSITION_VELOCITY_MASK = 0x0DC0  # position and velocity; ignore acceleration, yaw, yaw rate
TELEMETRY = (  # message ids streamed at the mission's telemetry rate
    mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
    mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
    mavlink.MAVLINK_MSG_ID_ATTITUDE,
    mavlink.MAVLINK_MSG_ID_SYS_STATUS,
)


PREARM_PREFIXES = ("PreArm:", "Preflight Fail:")  # ArduPilot's, PX4's pre-arm failures
RETRY_S = 0.5  # pause before a TEMPORARILY_REJECTED arm is tried again
ORIGIN_MESSAGES = (mavlink.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN, mavlink.MAVLINK_MSG_ID_HOME_POSITION)
FRAME_MARKERS = (bytes([mavlink.PROTOCOL_MARKER_V2]), bytes([mavlink.PROTOCOL_MARKER_V1]))


def _name(enum: str, value: int) -> str:
    entry = mavlink.enums[enum].get(value)
    return entry.name.removeprefix(f"{enum}_") if entry else str(value)


def resync_at_datagrams(conn: mavutil.mavudp) -> None:
    """Make ``conn`` drop a frame cut short by the end of its datagram.

    pymavlink parses UDP as one byte stream, so a truncated frame swallows the start of the
    next datagram (often the COMMAND_ACK being waited for) and both are lost. A sender puts
    whole frames in each datagram (ArduPilot, PX4, mavlink-router, these stubs), so when a
    datagram starts with a frame marker while the parser holds an incomplete frame, that
    frame is dropped and parsing starts afresh. A bridge that split frames across datagrams
    would lose a frame only when a continuation happened to start with a marker byte.
    """
    read, mav = conn.recv, conn.mav

    def recv(n=None):
        data = read(n)
        if data[:1] in FRAME_MARKERS and 0 < mav.buf_len() < mav.expected_length:
            mav.buf, mav.buf_index = bytearray(), 0
        return data

    conn.recv = recv


class MavlinkLink:
    """One vehicle over one pymavlink connection."""

    def __init__(
        self, connection: str, secret: bytes | None = None, tap: FrameTap | None = None
    ) -> None:
        self.connection = connection
        self._secret = secret
        self.tap = tap  # flight log and forwarding (links/tap.py), or None
        self._conn = None
        self._state = VehicleState()
        self._lock = threading.Lock()
        self._send_lock = threading.Lock()
        self._acks: dict[int, list[int]] = {}  # every COMMAND_ACK result since it was sent
        self._params: dict[str, float] = {}  # PARAM_VALUEs heard
        self._prearm: bool | None = False  # SYS_STATUS pre-arm bit (None: not reported)
        self._prearm_text = ""  # the latest "PreArm: ..." STATUSTEXT
        self._rate_hz: float | None = None  # telemetry rate asked for
        self._origin: Geodetic | None = None
        self._home: Geodetic | None = None
        self.flavour: Flavour = "ardupilot"
        self._system = 0
        self._setpoint: tuple[np.ndarray, np.ndarray | None] | None = None  # NED m, m/s
        self._wanted_mode: str | None = None
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []

    @property
    def track_mode(self) -> str:
        return ROLES[self.flavour]["track"]

    # connection and threads
    def connect(self, timeout_s: float) -> None:
        try:
            self._conn = mavutil.mavlink_connection(
                self.connection,
                source_system=255,
                source_component=mavlink.MAV_COMP_ID_MISSIONPLANNER,
                dialect="ardupilotmega",
            )
        except Exception as err:  # pymavlink raises OSError, ValueError, SerialException...
            raise LinkError(f"{self.connection}: cannot open: {err}") from None
        if isinstance(self._conn, mavutil.mavudp):
            resync_at_datagrams(self._conn)
        if self._secret is not None:
            self._conn.setup_signing(self._secret, sign_outgoing=True)
        if self.tap is not None:
            self.tap.attach(self._conn.mav)
        self._heartbeat()
        for target in (self._receive, self._keep_alive):
            thread = threading.Thread(target=target, name=f"mavlink {self.connection}", daemon=True)
            thread.start()
            self._threads.append(thread)
        if not wait_for(lambda: self._state.last_heartbeat is not None, timeout_s):
            raise LinkError(f"{self.connection}: no heartbeat from a vehicle within {timeout_s} s")

    def close(self) -> None:
        self._stop.set()
        for thread in self._threads:
            thread.join(timeout=1.0)
        self._threads.clear()
        if self._conn is not None:
            self._conn.close()
            self._conn = None
        if self.tap is not None:
            self.tap.close()

    def _send(self, method: str, *args) -> None:
        with self._send_lock:
            if self._conn is not None:
                getattr(self._conn.mav, method)(*args)

    def _heartbeat(self) -> None:
        self._send("heartbeat_send", mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)

    def _keep_alive(self) -> None:
        tick, next_heartbeat, next_mode, next_origin = 0.1, 0.0, 0.0, 0.0
        while not self._stop.wait(tick):
            now = time.monotonic()
            if now >= next_heartbeat:
                self._heartbeat()
                next_heartbeat = now + 1.0
            if self._system and self._origin is None and self._home is None and now >= next_origin:
                self._request_origin()  # a booting autopilot sets it only after a while
                next_origin = now + 1.0
            wanted = self._wanted_mode
            if wanted and now >= next_mode and self._state.armed and self._state.mode != wanted:
                self._command(mavlink.MAV_CMD_DO_SET_MODE, *set_mode_params(self.flavour, wanted))
                next_mode = now + 0.5
            if self.flavour == "px4" and self._setpoint is not None:
                self._send_target(self._setpoint)

    def _receive(self) -> None:
        while not self._stop.is_set():
            try:
                msg = self._conn.recv_match(blocking=True, timeout=0.1)
                if msg is not None:
                    self._handle(msg)
            except Exception:  # noqa: BLE001 -- garbage on the wire never stops the receiver
                time.sleep(0.001)

    def _handle(self, msg) -> None:
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            if msg.autopilot == mavlink.MAV_AUTOPILOT_INVALID or msg.type == mavlink.MAV_TYPE_GCS:
                return
            if self._system == 0:
                self._system = msg.get_srcSystem()
                px4 = msg.autopilot == mavlink.MAV_AUTOPILOT_PX4
                self.flavour = "px4" if px4 else "ardupilot"
            if msg.get_srcSystem() != self._system:
                return
            with self._lock:
                self._state.last_heartbeat = time.monotonic()
                self._state.armed = bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
                self._state.mode = decode_mode(self.flavour, msg.custom_mode)
            return
        if self._system and msg.get_srcSystem() != self._system:
            return
        if self._system and not kind.startswith(("BAD_DATA", "UNKNOWN_")):
            # any message from the vehicle shows it is alive, as in the mavsdk link: on a lossy
            # radio three 1 Hz heartbeats lost in a row would otherwise count as a lost vehicle
            with self._lock:
                self._state.last_heartbeat = time.monotonic()
        if kind == "LOCAL_POSITION_NED":
            with self._lock:
                self._state.position_ned_m = np.array([msg.x, msg.y, msg.z], dtype=float)
        elif kind == "GLOBAL_POSITION_INT":
            with self._lock:
                self._state.geodetic = (msg.lat * 1e-7, msg.lon * 1e-7, msg.alt * 1e-3)
                self._state.velocity_ned_mps = np.array([msg.vx, msg.vy, msg.vz]) * 1e-2
        elif kind == "GPS_GLOBAL_ORIGIN":
            self._origin = (msg.latitude * 1e-7, msg.longitude * 1e-7, msg.altitude * 1e-3)
        elif kind == "HOME_POSITION":
            self._home = (msg.latitude * 1e-7, msg.longitude * 1e-7, msg.altitude * 1e-3)
        elif kind == "COMMAND_ACK":
            with self._lock:
                self._acks.setdefault(msg.command, []).append(msg.result)
        elif kind == "STATUSTEXT":
            with self._lock:
                self._state.add_text(msg.text)
            if msg.text.startswith(PREARM_PREFIXES):
                self._prearm_text = msg.text
        elif kind == "SYS_STATUS":  # until the first, pre-arm checks count as failing
            self._prearm = prearm_passing(msg, self.flavour)
            with self._lock:  # UINT16_MAX mV and -1 % say "not known"
                known_v = msg.voltage_battery != 0xFFFF
                self._state.battery_v = msg.voltage_battery * 1e-3 if known_v else None
                known_pct = msg.battery_remaining >= 0
                self._state.battery_pct = float(msg.battery_remaining) if known_pct else None
        elif kind == "PARAM_VALUE":
            self._params[msg.param_id] = float(msg.param_value)

    # commands
    def _command(self, command: int, *params: float, confirmation: int = 0) -> None:
        p = [*params, *[0.0] * (7 - len(params))]
        self._send("command_long_send", self._system, 1, command, confirmation, *p)

    def command(self, command: int, *params: float, timeout_s: float) -> None:
        """COMMAND_LONG, re-sent every 0.5 s until its COMMAND_ACK; LinkError unless ACCEPTED
        (with the STATUSTEXT lines that arrived meanwhile)."""
        texts_before = self._state.texts_heard
        result, _sends = self._command_result(command, *params, timeout_s=timeout_s)
        if result != mavlink.MAV_RESULT_ACCEPTED:
            self._refused(command, result, texts_before)

    def _command_result(self, command: int, *params: float, timeout_s: float) -> tuple[int, int]:
        """Send until the first COMMAND_ACK: (ACCEPTED if any answer so far accepted it, else
        the first answer's result; copies sent). The vehicle judges each resent copy again
        (ArduPilot), so a copy of an accepted command may come back refused."""
        name = _name("MAV_CMD", command)
        with self._lock:
            self._acks.pop(command, None)
        deadline = time.monotonic() + timeout_s
        sends = 0
        for confirmation in range(256):  # a resend counts up (MAVLink command protocol)
            if command in self._acks:
                break
            if time.monotonic() >= deadline:
                raise LinkError(
                    f"{self.connection}: no COMMAND_ACK for {name} within {timeout_s} s"
                )
            self._command(command, *params, confirmation=confirmation)
            sends += 1
            wait_for(lambda: command in self._acks, min(0.5, deadline - time.monotonic()))
        if self.flavour == "px4" and command == mavlink.MAV_CMD_DO_SET_MODE:
            # PX4 answers twice: its MAVLink receiver ACCEPTED, then commander's verdict
            wait_for(lambda: len(self._acks.get(command, ())) >= 2, 0.3)
            with self._lock:
                return self._acks[command][-1], sends
        with self._lock:
            results = list(self._acks[command])
        accepted = mavlink.MAV_RESULT_ACCEPTED in results
        return (mavlink.MAV_RESULT_ACCEPTED if accepted else results[0]), sends

    def _refused(self, command: int, result: int, texts_before: int) -> None:
        """Raise LinkError for a refused command, with the STATUSTEXT lines since it went out."""
        wait_for(lambda: self._state.texts_heard > texts_before, 0.1)
        with self._lock:
            texts = self._state.texts_since(texts_before)
        why = f": {'; '.join(texts)}" if texts else ""
        name = _name("MAV_CMD", command)
        raise LinkError(f"{self.connection}: {name} {_name('MAV_RESULT', result)}{why}")

    def _request_origin(self) -> None:
        for msg_id in ORIGIN_MESSAGES:
            self._command(mavlink.MAV_CMD_REQUEST_MESSAGE, msg_id)

    def missing(self) -> list[str]:
        origin = self._origin is not None or self._home is not None
        position = self._state.position_ned_m is not None
        return missing_items(origin, position, self._prearm, self._prearm_text)

    def speeds(self, timeout_s: float) -> FlightSpeeds:
        """Read the speed parameters by name (PARAM_REQUEST_READ); defaults for the unknown."""
        for name in SPEED_PARAMS[self.flavour]:
            self._send("param_request_read_send", self._system, 1, name.encode(), -1)
        wait_for(lambda: speeds_known(self.flavour, self._params), timeout_s)
        return speeds_from_params(self.flavour, dict(self._params))

    def origin(self, timeout_s: float) -> Geodetic:
        deadline = time.monotonic() + timeout_s
        while self._origin is None and time.monotonic() < deadline:  # ask again every 0.5 s
            self._request_origin()
            wait_for(lambda: self._origin is not None, min(0.5, deadline - time.monotonic()))
        origin = self._origin or self._home
        if origin is None:
            raise LinkError(
                f"{self.connection}: no GPS_GLOBAL_ORIGIN or HOME_POSITION within {timeout_s} s"
            )
        return origin

    def request_telemetry(self, rate_hz: float, timeout_s: float) -> None:
        for msg_id in TELEMETRY:
            self.command(
                mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 1e6 / rate_hz, timeout_s=timeout_s
            )
        self._rate_hz = rate_hz

    def preflight(self, rate_hz: float, timeout_s: float) -> None:
        if self._rate_hz != rate_hz:
            self.request_telemetry(rate_hz, timeout_s)
        if self.flavour == "ardupilot":
            self.set_mode(ROLES["ardupilot"]["track"], timeout_s)
        if not wait_for(lambda: self._state.position_ned_m is not None, timeout_s):
            raise LinkError(f"{self.connection}: no LOCAL_POSITION_NED within {timeout_s} s")

    def set_mode(self, name: str, timeout_s: float) -> None:
        self.command(
            mavlink.MAV_CMD_DO_SET_MODE, *set_mode_params(self.flavour, name), timeout_s=timeout_s
        )

    def arm(self, timeout_s: float) -> None:
        """Arm; a TEMPORARILY_REJECTED (PX4 while its health checks settle) is tried again
        every RETRY_S within ``timeout_s``."""
        arm, deadline = mavlink.MAV_CMD_COMPONENT_ARM_DISARM, time.monotonic() + timeout_s
        while True:
            texts_before = self._state.texts_heard
            left = max(deadline - time.monotonic(), 0.1)
            result, _sends = self._command_result(arm, 1.0, timeout_s=left)
            if result == mavlink.MAV_RESULT_ACCEPTED:
                return
            busy = result == mavlink.MAV_RESULT_TEMPORARILY_REJECTED
            if not busy or time.monotonic() + RETRY_S >= deadline:
                self._refused(arm, result, texts_before)
            time.sleep(RETRY_S)

    def take_off(self, altitude_m: float, timeout_s: float) -> None:
        if self.flavour == "ardupilot":
            self._take_off_guided(altitude_m, timeout_s)
            return
        here = self.state().position_ned_m
        self._setpoint = (np.array([here[0], here[1], -altitude_m]), None)
        time.sleep(0.3)  # OFFBOARD is entered only under a setpoint stream
        self.set_mode(ROLES["px4"]["track"], timeout_s)

    def _take_off_guided(self, altitude_m: float, timeout_s: float) -> None:
        """NAV_TAKEOFF (param7: m above home; ``altitude_m`` is above the EKF origin). When
        only a resent copy was answered, refused, the first copy may have been accepted (its
        answer lost): a vehicle seen climbing has taken off."""
        origin, home = self._origin, self._home
        above_home = altitude_m + (origin[2] - home[2] if origin and home else 0.0)
        start = self.state().position_ned_m
        texts_before = self._state.texts_heard
        take_off = mavlink.MAV_CMD_NAV_TAKEOFF
        result, sends = self._command_result(take_off, 0, 0, 0, 0, 0, 0, above_home,
                                             timeout_s=timeout_s)  # fmt: skip
        if result == mavlink.MAV_RESULT_ACCEPTED:
            return
        if sends > 1 and start is not None and wait_for(lambda: self._climbed(start), 1.5):
            return
        self._refused(take_off, result, texts_before)

    def _climbed(self, start: np.ndarray, by_m: float = 0.1) -> bool:
        now = self._state.position_ned_m
        return now is not None and start[2] - now[2] > by_m

    def _send_target(self, setpoint: tuple[np.ndarray, np.ndarray | None]) -> None:
        (n, e, d), velocity = (float(v) for v in setpoint[0]), setpoint[1]
        vn, ve, vd = (0.0, 0.0, 0.0) if velocity is None else (float(v) for v in velocity)
        self._send(
            "set_position_target_local_ned_send",
            0,
            self._system,
            1,
            mavlink.MAV_FRAME_LOCAL_NED,
            POSITION_ONLY_MASK if velocity is None else POSITION_VELOCITY_MASK,
            n,
            e,
            d,
            vn,
            ve,
            vd,
            0,
            0,
            0,
            0,
            0,
        )

    def send_position(self, ned_m: np.ndarray, velocity_ned_mps: np.ndarray | None = None) -> None:
        velocity = None if velocity_ned_mps is None else np.asarray(velocity_ned_mps, float).copy()
        self._setpoint = (np.asarray(ned_m, dtype=float).copy(), velocity)
        self._send_target(self._setpoint)

    def state(self) -> VehicleState:
        with self._lock:
            return self._state.snapshot()

    def hold(self) -> None:
        self._want_mode(ROLES[self.flavour]["hold"])

    def return_home(self) -> None:
        self._want_mode(ROLES[self.flavour]["return"])

    def _want_mode(self, name: str) -> None:
        """Ask for mode ``name`` now; the keep-alive repeats it until the vehicle reports it."""
        self._setpoint = None
        self._wanted_mode = name
        self._command(mavlink.MAV_CMD_DO_SET_MODE, *set_mode_params(self.flavour, name))
