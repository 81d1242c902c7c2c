"""The in-process ``kinematic`` link: a modelled vehicle, no MAVLink, for fast runs.

Each position target flies it one slot (``slot_duration_s``) of the vehicle response model
(``swarm_isac.vehicles``): ``ideal`` is at the target the moment it receives it (the paper's
vehicle; the safety filter has already limited the step to what one slot allows), the fitted
``arducopter`` and ``px4`` lag and accelerate as those autopilots do, so that an in-process
mission predicts the same mission flown on the stub or on SITL. It takes off and lands
instantly and never drops out. Its EKF origin is given (the runtime places the vehicles as
``home_layout_enu_m``).
"""

from __future__ import annotations

import time

import numpy as np

from swarm_isac.mission.frames import Geodetic
from swarm_isac.mission.links.base import FlightSpeeds, LinkError, VehicleState
from swarm_isac.vehicles import NED_TO_UP, Motion, ResponseParams, advance, response_params


class KinematicLink:
    """One modelled vehicle standing at its origin, disarmed, in mode GUIDED."""

    track_mode = "GUIDED"

    def __init__(
        self,
        connection: str,
        origin: Geodetic,
        response: ResponseParams | None = None,
        slot_duration_s: float = 1.0,
    ) -> None:
        self.connection = connection
        self._origin = origin
        self.response = response or response_params("ideal")
        self.slot_duration_s = slot_duration_s
        self._state = VehicleState(
            mode="GUIDED", position_ned_m=np.zeros(3), velocity_ned_mps=np.zeros(3)
        )
        self._motion = Motion.at_rest(np.zeros(3))  # z up

    def connect(self, timeout_s: float) -> None:
        self._state.last_heartbeat = time.monotonic()

    def origin(self, timeout_s: float) -> Geodetic:
        return self._origin

    def request_telemetry(self, rate_hz: float, timeout_s: float) -> None:
        """Nothing to ask: its state is always current."""

    def missing(self) -> list[str]:
        return []  # ready from the start

    def speeds(self, timeout_s: float) -> FlightSpeeds:
        return FlightSpeeds()  # its climbs and landings are instant; the defaults bound waits

    def preflight(self, rate_hz: float, timeout_s: float) -> None:
        self._state.mode = "GUIDED"

    def arm(self, timeout_s: float) -> None:
        self._state.armed = True

    def _place(self, motion: Motion) -> None:
        self._motion = motion
        self._state.position_ned_m = motion.position_m * NED_TO_UP
        self._state.velocity_ned_mps = motion.velocity_mps * NED_TO_UP
        self._state.acceleration_ned_mps2 = motion.acceleration_mps2 * NED_TO_UP

    def take_off(self, altitude_m: float, timeout_s: float) -> None:
        if not self._state.armed:
            raise LinkError(f"{self.connection}: take-off refused: not armed")
        position = self._motion.position_m.copy()
        position[2] = altitude_m
        self._place(Motion.at_rest(position))

    def send_position(self, ned_m: np.ndarray, velocity_ned_mps: np.ndarray | None = None) -> None:
        """Fly one slot toward the target (an ideal vehicle: be there)."""
        if self._state.armed and self._state.mode == "GUIDED":
            target = np.asarray(ned_m, dtype=float) * NED_TO_UP
            if self.response.ideal:
                self._place(Motion.at_rest(target))
                return
            velocity = None if velocity_ned_mps is None else (
                np.asarray(velocity_ned_mps, dtype=float) * NED_TO_UP)  # fmt: skip
            flown = advance(self.response, self._motion, target, self.slot_duration_s, velocity)
            self._place(flown)

    def state(self) -> VehicleState:
        self._state.last_heartbeat = time.monotonic()
        return self._state.snapshot()

    def hold(self) -> None:
        self._state.mode = "BRAKE"

    def return_home(self) -> None:
        self._state.mode = "RTL"
        self._place(Motion.at_rest(np.zeros(3)))
        self._state.armed = False

    def close(self) -> None:
        """Nothing to release."""
