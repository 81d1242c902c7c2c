"""The in-process ``kinematic`` link: an ideal vehicle, no MAVLink, for fast runs.

It is at each position target the moment it receives it (the safety filter has already
limited the step to what one slot allows), takes off and lands instantly, and never drops
out. Its EKF origin is given (the runtime places the vehicles as ``home_layout_enu_m``).
"""

from __future__ import annotations

import time

import numpy as np

from swarm_isac.mission.frames import Geodetic
from swarm_isac.mission.links.base import FlightSpeeds, LinkError, VehicleState


class KinematicLink:
    """One ideal vehicle standing at its origin, disarmed, in mode GUIDED."""

    track_mode = "GUIDED"

    def __init__(self, connection: str, origin: Geodetic) -> None:
        self.connection = connection
        self._origin = origin
        self._state = VehicleState(mode="GUIDED", position_ned_m=np.zeros(3))

    def connect(self, timeout_s: float) -> None:
        self._state.last_heartbeat = time.monotonic()

    def origin(self, timeout_s: float) -> Geodetic:
        return self._origin

    def request_telemetry(self, rate_hz: float, timeout_s: float) -> None:
        """Nothing to ask: its state is always current."""

    def missing(self) -> list[str]:
        return []  # ready from the start

    def speeds(self, timeout_s: float) -> FlightSpeeds:
        return FlightSpeeds()  # it moves instantly; the defaults only bound the waits

    def preflight(self, rate_hz: float, timeout_s: float) -> None:
        self._state.mode = "GUIDED"

    def arm(self, timeout_s: float) -> None:
        self._state.armed = True

    def take_off(self, altitude_m: float, timeout_s: float) -> None:
        if not self._state.armed:
            raise LinkError(f"{self.connection}: take-off refused: not armed")
        position = self._state.position_ned_m.copy()
        position[2] = -altitude_m
        self._state.position_ned_m = position

    def send_position(self, ned_m: np.ndarray) -> None:
        if self._state.armed and self._state.mode == "GUIDED":
            self._state.position_ned_m = np.asarray(ned_m, dtype=float).copy()

    def state(self) -> VehicleState:
        self._state.last_heartbeat = time.monotonic()
        s = self._state
        return VehicleState(s.armed, s.mode, s.position_ned_m.copy(), s.last_heartbeat)

    def hold(self) -> None:
        self._state.mode = "BRAKE"

    def return_home(self) -> None:
        self._state.mode = "RTL"
        self._state.position_ned_m = np.zeros(3)
        self._state.armed = False

    def close(self) -> None:
        """Nothing to release."""
