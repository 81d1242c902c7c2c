"""The one interface every vehicle link offers the mission runtime.

A link speaks its vehicle's own frame, LOCAL_NED in m about the vehicle's EKF origin; the
runtime converts to and from the mission frame (``mission.frames``). Blocking calls wait
at most the wall-clock timeout they are given and raise ``LinkError`` with the vehicle's
reason (a COMMAND_ACK result, a STATUSTEXT) when they fail.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from swarm_isac.mission.frames import Geodetic

TEXTS_KEPT = 20  # STATUSTEXT lines a VehicleState keeps


class LinkError(RuntimeError):
    """A vehicle refused or did not answer; the message says which and why."""


@dataclass
class VehicleState:
    """The latest telemetry of one vehicle.

    position_ned_m: (3,) LOCAL_NED m, None before the first position report;
    last_heartbeat: time.monotonic() when the vehicle was last heard (None: never): its
    HEARTBEAT or any other message it sent; status_texts: the most recent STATUSTEXT lines
    (at most ``TEXTS_KEPT``), oldest first; texts_heard: how many arrived in all;
    geodetic: (lat deg, lon deg, altitude
    m AMSL) from the last GLOBAL_POSITION_INT (None before one; the mavlink link only);
    velocity_ned_mps: (3,) m/s, from the last GLOBAL_POSITION_INT (mavlink) or with the
    position (mavsdk, kinematic), None before one; battery_pct: the
    remaining charge, % (None: not reported), battery_v: the battery voltage, V (None: not
    reported), from SYS_STATUS (mavlink) or the Telemetry battery stream (mavsdk);
    acceleration_ned_mps2: (3,) m/s^2, where the link knows it (kinematic: its model's own;
    None over MAVLink and MAVSDK, whose telemetry does not report it).
    """

    armed: bool = False
    mode: str = "UNKNOWN"
    position_ned_m: np.ndarray | None = None
    last_heartbeat: float | None = None
    status_texts: list[str] = field(default_factory=list)
    texts_heard: int = 0
    geodetic: tuple[float, float, float] | None = None
    velocity_ned_mps: np.ndarray | None = None
    battery_pct: float | None = None
    battery_v: float | None = None
    acceleration_ned_mps2: np.ndarray | None = None

    def snapshot(self) -> VehicleState:
        """An independent copy (the links hand these out while their reader threads write)."""
        pos = None if self.position_ned_m is None else self.position_ned_m.copy()
        vel = None if self.velocity_ned_mps is None else self.velocity_ned_mps.copy()
        acc = None if self.acceleration_ned_mps2 is None else self.acceleration_ned_mps2.copy()
        texts = list(self.status_texts)
        return dataclasses.replace(self, position_ned_m=pos, velocity_ned_mps=vel,
                                   acceleration_ned_mps2=acc, status_texts=texts)  # fmt: skip

    def add_text(self, text: str) -> None:
        """Keep one STATUSTEXT line (the oldest beyond ``TEXTS_KEPT`` goes)."""
        self.status_texts = [*self.status_texts[1 - TEXTS_KEPT :], text]
        self.texts_heard += 1

    def texts_since(self, heard: int) -> list[str]:
        """The lines that arrived after the first ``heard`` (as many as are still kept)."""
        new = min(self.texts_heard - heard, len(self.status_texts))
        return self.status_texts[len(self.status_texts) - new :] if new > 0 else []

    def heartbeat_age_s(self, now: float | None = None) -> float:
        """Wall-clock seconds since the last heartbeat (inf if none yet)."""
        if self.last_heartbeat is None:
            return float("inf")
        return (time.monotonic() if now is None else now) - self.last_heartbeat


@dataclass(frozen=True)
class FlightSpeeds:
    """How fast a vehicle climbs, lands and returns (m/s, m, s): what the mission's timeouts
    for the climb, the return and the landing follow. The defaults are ArduCopter's
    (WPNAV_SPEED_UP, WPNAV_SPEED_DN = LAND_SPEED_HIGH 0, LAND_SPEED, LAND_ALT_LOW,
    WPNAV_SPEED, RTL_ALT, RTL_LOIT_TIME); ``PX4_SPEEDS`` are PX4's (MPC_Z_VEL_MAX_UP,
    MPC_Z_VEL_MAX_DN, MPC_LAND_SPEED, MPC_XY_CRUISE, RTL_RETURN_ALT). Each estimate counts
    every leg at full speed plus ``settle_s`` to speed up, slow down and detect the landing.
    """

    climb_mps: float = 2.5
    descent_mps: float = 1.5  # landing, above land_alt_low_m
    land_mps: float = 0.5  # landing, below land_alt_low_m
    land_alt_low_m: float = 10.0
    horizontal_mps: float = 10.0
    return_altitude_m: float = 15.0
    return_hover_s: float = 5.0
    settle_s: float = 2.0

    def climb_s(self, height_m: float) -> float:
        return max(height_m, 0.0) / self.climb_mps + self.settle_s

    def land_s(self, height_m: float) -> float:
        h = max(height_m, 0.0)
        low = min(h, self.land_alt_low_m)
        return (h - low) / self.descent_mps + low / self.land_mps + self.settle_s

    def return_s(self, height_m: float, distance_m: float) -> float:
        """RTL from ``height_m`` above home, ``distance_m`` from it, until landed."""
        top = max(height_m, self.return_altitude_m)
        return (
            (top - max(height_m, 0.0)) / self.climb_mps
            + distance_m / self.horizontal_mps
            + self.return_hover_s
            + self.land_s(top)
            + 2 * self.settle_s
        )


PX4_SPEEDS = FlightSpeeds(3.0, 1.0, 0.7, 10.0, 5.0, 60.0, 0.0)


class VehicleLink(Protocol):
    """connect, wait until ready, preflight, arm, take off, send a position target, read
    state, hold, return."""

    connection: str
    track_mode: str  # the mode (as ``state().mode`` names it) that flies position targets

    def connect(self, timeout_s: float) -> None:
        """Open the link and wait for the vehicle's first heartbeat."""

    def request_telemetry(self, rate_hz: float, timeout_s: float) -> None:
        """Ask for the position and status streams at ``rate_hz``."""

    def missing(self) -> list[str]:
        """What the vehicle still lacks to fly ("EKF origin", "position estimate", "pre-arm
        checks (REASON)"); empty once it is ready. Non-blocking."""

    def speeds(self, timeout_s: float) -> FlightSpeeds:
        """The vehicle's climb, landing and return speeds (its parameters where it tells
        them, else its autopilot family's defaults)."""

    def origin(self, timeout_s: float) -> Geodetic:
        """The vehicle's EKF origin (lat deg, lon deg, height m)."""

    def preflight(self, rate_hz: float, timeout_s: float) -> None:
        """Request telemetry at ``rate_hz`` (unless done) and enter the mode that takes
        position targets; once ``missing()`` is empty."""

    def arm(self, timeout_s: float) -> None:
        """Arm; LinkError carries the pre-arm reason if the vehicle refuses."""

    def take_off(self, altitude_m: float, timeout_s: float) -> None:
        """Start climbing to ``altitude_m`` above the origin (returns once accepted, or once
        seen climbing when only the answer to a resent copy, judged again, was a refusal)."""

    def send_position(self, ned_m: np.ndarray, velocity_ned_mps: np.ndarray | None = None) -> None:
        """Position target (3,) LOCAL_NED m, with a velocity feed-forward (3,) m/s if given;
        non-blocking."""

    def state(self) -> VehicleState:
        """A snapshot of the latest telemetry."""

    def hold(self) -> None:
        """Stop and hover where it is (best effort, non-blocking)."""

    def return_home(self) -> None:
        """Fly home and land (best effort, non-blocking)."""

    def close(self) -> None:
        """Release the link; idempotent."""


def wait_for(predicate, timeout_s: float, poll_s: float = 0.005) -> bool:
    """Poll ``predicate()`` until true or ``timeout_s`` (wall) passes; returns the last value."""
    deadline = time.monotonic() + timeout_s
    while True:
        if predicate():
            return True
        if time.monotonic() >= deadline:
            return False
        time.sleep(poll_s)
