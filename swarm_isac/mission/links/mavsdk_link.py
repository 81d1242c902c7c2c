"""The ``mavsdk`` link: the native MAVSDK 4 binding's Telemetry, Action and Offboard plugins
(PX4 OFFBOARD; MAVSDK streams the position setpoint at 20 Hz itself).

Connection strings are taken in pymavlink form and translated (``udpout:H:P`` ->
``udpout://H:P``, ``udpin:H:P`` -> ``udpin://H:P``, ``tcp:H:P`` -> ``tcpout://H:P``, a serial
device ``/dev/X,BAUD`` -> ``serial:///dev/X:BAUD``); MAVSDK's own ``scheme://`` form passes
through. With a tap (a flight log or forwarding) the link carries MAVSDK's bytes over
pymavlink itself (``raw_bridge.py``); a vehicle given as a MAVSDK URL has neither.
MAVSDK reports no heartbeat times, so the link
counts the vehicle as heard whenever a position report arrives (streamed at the mission's
telemetry rate) -- a vehicle that stops talking goes silent the same way.
"""

from __future__ import annotations

import contextlib
import logging
import threading
import time

import numpy as np
from mavsdk import ComponentType, Configuration, ConnectionResult, LogLevel, Mavsdk, log_subscribe
from mavsdk.plugins.action import Action, ActionError
from mavsdk.plugins.offboard import Offboard, OffboardError, PositionNedYaw, VelocityNedYaw
from mavsdk.plugins.telemetry import Telemetry, TelemetryError, TelemetryResult

from swarm_isac.mission.frames import Geodetic
from swarm_isac.mission.links.base import (
    PX4_SPEEDS,
    FlightSpeeds,
    LinkError,
    VehicleState,
    wait_for,
)
from swarm_isac.mission.links.raw_bridge import RawBridge
from swarm_isac.mission.links.readiness import missing_items
from swarm_isac.mission.links.tap import FrameTap

LOG = logging.getLogger("mavsdk")
PY_LEVELS = {
    LogLevel.DEBUG: logging.DEBUG,
    LogLevel.INFO: logging.INFO,
    LogLevel.WARN: logging.WARNING,
    LogLevel.ERROR: logging.ERROR,
}


def _to_logging(level: LogLevel, message: str, _file: str | None, _line: int) -> bool:
    """MAVSDK's log lines go to the ``mavsdk`` Python logger instead of stdout."""
    LOG.log(PY_LEVELS.get(level, logging.INFO), message)
    return True


log_subscribe(_to_logging)

RATE_RETRY_S = 0.1  # wall s between rate requests that got no answer
RATE_RETRIED = (TelemetryResult.UNKNOWN, TelemetryResult.TIMEOUT, TelemetryResult.BUSY)
MODE_RETRY_S = 0.5  # wall s between asks for a mode the vehicle does not report yet
MODE_KEEPER_JOIN_S = 10.0  # wall s close() waits for a command under way (MAVSDK's retries)
WANTED_MODES = {"hold": ("HOLD",), "return": ("RETURN_TO_LAUNCH", "LAND")}  # FlightMode names
SCHEMES = {"udpout": "udpout://", "udpin": "udpin://", "tcp": "tcpout://", "tcpin": "tcpin://"}


def mavsdk_url(connection: str) -> str:
    """pymavlink-style connection string -> MAVSDK URL (MAVSDK URLs pass through)."""
    if "://" in connection:
        return connection
    if connection.startswith("/dev/"):
        device, _, baud = connection.partition(",")
        return f"serial://{device}:{baud or 57600}"
    scheme, sep, rest = connection.partition(":")
    if not sep or scheme not in SCHEMES:
        raise LinkError(
            f"{connection}: not a connection string mavsdk understands "
            f"(use {', '.join(s + ':HOST:PORT' for s in SCHEMES)})"
        )
    return SCHEMES[scheme] + rest


class MavsdkLink:
    """One vehicle through one Mavsdk instance (its own I/O thread)."""

    track_mode = "OFFBOARD"  # MAVSDK's FlightMode name

    def __init__(self, connection: str, tap: FrameTap | None = None) -> None:
        self.connection = connection
        self.tap = tap  # flight log and forwarding (links/tap.py), or None
        self._bridge: RawBridge | None = None  # carries the bytes when there is a tap
        self._sdk: Mavsdk | None = None
        self._action: Action | None = None  # with _telemetry and _offboard, once connected
        self._state = VehicleState()
        self._lock = threading.Lock()
        self._health = None  # Telemetry.Health, once reported
        self._rate_hz: float | None = None
        self._wanted: str | None = None  # a role of WANTED_MODES, until the vehicle flies it
        self._mode_keeper: threading.Thread | None = None  # asks for it (_keep_mode)
        self._closing = threading.Event()

    def connect(self, timeout_s: float) -> None:
        url = mavsdk_url(self.connection)
        config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
        self._sdk = Mavsdk(config)
        if self.tap is not None:  # our own transport, so that the tap sees the bytes
            self._bridge = RawBridge(self._sdk, self.connection, self.tap)
        elif (result := self._sdk.add_any_connection(url)) != ConnectionResult.SUCCESS:
            raise LinkError(f"{self.connection}: cannot open: {result.name}")
        system = self._sdk.first_autopilot(timeout_s)
        if system is None:
            raise LinkError(f"{self.connection}: no autopilot heartbeat within {timeout_s} s")
        self._telemetry = Telemetry(system)
        self._action = Action(system)
        self._offboard = Offboard(system)
        self._telemetry.subscribe_position_velocity_ned(self._on_position)
        self._telemetry.subscribe_armed(self._on_armed)
        self._telemetry.subscribe_flight_mode(self._on_mode)
        self._telemetry.subscribe_status_text(self._on_text)
        self._telemetry.subscribe_health(self._on_health)
        self._telemetry.subscribe_battery(self._on_battery)
        with self._lock:
            self._state.last_heartbeat = time.monotonic()

    def _on_position(self, pv, _user) -> None:
        p, v, now = pv.position, pv.velocity, time.monotonic()
        with self._lock:
            self._state.position_ned_m = np.array([p.north_m, p.east_m, p.down_m])
            self._state.velocity_ned_mps = np.array([v.north_m_s, v.east_m_s, v.down_m_s])
            self._state.last_heartbeat = now

    def _on_armed(self, armed, _user) -> None:
        with self._lock:
            self._state.armed = bool(armed)
            self._state.last_heartbeat = time.monotonic()  # heard before it has a position

    def _on_mode(self, mode, _user) -> None:
        with self._lock:
            self._state.mode = getattr(mode, "name", str(mode))
            self._state.last_heartbeat = time.monotonic()

    def _on_battery(self, battery, _user) -> None:
        """MAVSDK 4 reports the charge in % (0..100) and NaN for what is not known."""
        pct, volts = float(battery.remaining_percent), float(battery.voltage_v)
        with self._lock:
            self._state.battery_pct = pct if np.isfinite(pct) else None
            self._state.battery_v = volts if np.isfinite(volts) else None

    def _on_health(self, health, _user) -> None:
        with self._lock:
            self._health = health
            self._state.last_heartbeat = time.monotonic()

    def missing(self) -> list[str]:
        h = self._health
        origin = h is not None and h.is_home_position_ok  # MAVSDK's view of HOME_POSITION
        prearm = None if h is None else bool(h.is_armable)
        texts = [t for t in self._state.status_texts if "PreArm" in t or "Preflight" in t]
        position = self._state.position_ned_m is not None
        return missing_items(origin, position, prearm, texts[-1] if texts else "")

    def speeds(self, timeout_s: float) -> FlightSpeeds:
        return PX4_SPEEDS  # PX4's defaults (MPC_*, RTL_RETURN_ALT)

    def _on_text(self, status, _user) -> None:
        with self._lock:
            self._state.add_text(status.text)

    def origin(self, timeout_s: float) -> Geodetic:
        try:
            o = self._telemetry.get_gps_global_origin()
        except TelemetryError as err:
            raise LinkError(f"{self.connection}: no GPS_GLOBAL_ORIGIN: {err}") from None
        return float(o.latitude_deg), float(o.longitude_deg), float(o.altitude_m)

    def request_telemetry(self, rate_hz: float, timeout_s: float) -> None:
        """Ask for position reports at ``rate_hz``; a result that is no answer (MAVSDK's
        UNKNOWN, TIMEOUT or BUSY, seen from a starved host) is asked again until
        ``timeout_s`` (wall) has passed, a refusal is final."""
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                self._telemetry.set_rate_position_velocity_ned(rate_hz)
                break
            except TelemetryError as err:
                if err.result not in RATE_RETRIED or time.monotonic() >= deadline:
                    raise LinkError(f"{self.connection}: telemetry rate refused: {err}") from None
            time.sleep(RATE_RETRY_S)
        self._rate_hz = rate_hz

    def preflight(self, rate_hz: float, timeout_s: float) -> None:
        if self._rate_hz != rate_hz:
            self.request_telemetry(rate_hz, timeout_s)
        if not wait_for(lambda: self._state.position_ned_m is not None, timeout_s):
            raise LinkError(f"{self.connection}: no position report within {timeout_s} s")

    def arm(self, timeout_s: float) -> None:
        before = self._state.texts_heard
        try:
            self._action.arm()
        except ActionError as err:
            wait_for(lambda: self._state.texts_heard > before, 0.2)
            texts = self.state().texts_since(before)
            why = f": {'; '.join(texts)}" if texts else ""
            raise LinkError(f"{self.connection}: arming refused ({err}){why}") from None

    def take_off(self, altitude_m: float, timeout_s: float) -> None:
        here = self.state().position_ned_m
        self.send_position(np.array([here[0], here[1], -altitude_m]))
        try:
            self._offboard.start()
        except OffboardError as err:
            raise LinkError(f"{self.connection}: offboard start refused: {err}") from None

    def send_position(self, ned_m: np.ndarray, velocity_ned_mps: np.ndarray | None = None) -> None:
        n, e, d = (float(v) for v in ned_m)
        with contextlib.suppress(OffboardError):  # a lost setpoint: the next slot sends anew
            if velocity_ned_mps is None:
                self._offboard.set_position_ned(PositionNedYaw(n, e, d, 0.0))
            else:
                vn, ve, vd = (float(v) for v in velocity_ned_mps)
                self._offboard.set_position_velocity_ned(
                    PositionNedYaw(n, e, d, 0.0), VelocityNedYaw(vn, ve, vd, 0.0)
                )

    def state(self) -> VehicleState:
        with self._lock:
            return self._state.snapshot()

    def hold(self) -> None:
        self._want("hold")

    def return_home(self) -> None:
        self._want("return")

    def _want(self, role: str) -> None:
        """Have the vehicle fly ``role``'s mode (``WANTED_MODES``): asked at once and again
        every ``MODE_RETRY_S`` until it reports one of them or disarms, from one thread, so
        that the last mode wanted is the one flown. Fired at once, a HOLD could overtake the
        RTL asked just after it, and a lost command was never asked again: the vehicle
        hovered where it was until the return timed out."""
        with self._lock:
            self._wanted = role
        if self._mode_keeper is None and self._action is not None:
            self._mode_keeper = threading.Thread(target=self._keep_mode, daemon=True)
            self._mode_keeper.start()

    def _keep_mode(self) -> None:
        while not self._closing.is_set():
            with self._lock:
                role, st = self._wanted, self._state
                due = role is not None and st.armed and st.mode not in WANTED_MODES[role]
                if role is not None and not due:
                    self._wanted = None  # there (or landed): an operator may change it now
            action = self._action
            if due and action is not None:  # None: closed while a command hung past the join
                ask = action.hold if role == "hold" else action.return_to_launch
                with contextlib.suppress(ActionError):
                    ask()
            self._closing.wait(MODE_RETRY_S)

    def close(self) -> None:
        self._closing.set()
        if self._mode_keeper is not None:  # no call into MAVSDK may outlive it
            self._mode_keeper.join(MODE_KEEPER_JOIN_S)
        if self._bridge is not None:  # no bytes may reach the Mavsdk instance once it is gone
            self._bridge.close()
            self._bridge = None
        if self.tap is not None:
            self.tap.close()
        if self._sdk is not None:
            self._sdk.destroy()
            self._sdk, self._action = None, None
