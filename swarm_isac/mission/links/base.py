"""The one interface every vehicle link offers the mission runtime.

A link speaks its vehicle's own frame, LOCAL_NED in m about the vehicle's EKF origin; the
runtime converts to and from the mission frame (``mission.frames``). Blocking calls wait
at most the wall-clock timeout they are given and raise ``LinkError`` with the vehicle's
reason (a COMMAND_ACK result, a STATUSTEXT) when they fail.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from swarm_isac.mission.frames import Geodetic


class LinkError(RuntimeError):
    """A vehicle refused or did not answer; the message says which and why."""


@dataclass
class VehicleState:
    """The latest telemetry of one vehicle.

    position_ned_m: (3,) LOCAL_NED m, None before the first position report;
    last_heartbeat: time.monotonic() when the vehicle was last heard (None: never): its
    HEARTBEAT or any other message it sent; status_texts: the most recent STATUSTEXT lines,
    oldest first.
    """

    armed: bool = False
    mode: str = "UNKNOWN"
    position_ned_m: np.ndarray | None = None
    last_heartbeat: float | None = None
    status_texts: list[str] = field(default_factory=list)

    def snapshot(self) -> VehicleState:
        """An independent copy (the links hand these out while their reader threads write)."""
        pos = None if self.position_ned_m is None else self.position_ned_m.copy()
        texts = list(self.status_texts)
        return VehicleState(self.armed, self.mode, pos, self.last_heartbeat, texts)

    def heartbeat_age_s(self, now: float | None = None) -> float:
        """Wall-clock seconds since the last heartbeat (inf if none yet)."""
        if self.last_heartbeat is None:
            return float("inf")
        return (time.monotonic() if now is None else now) - self.last_heartbeat


class VehicleLink(Protocol):
    """connect, preflight, arm, take off, send a position target, read state, hold, return."""

    connection: str

    def connect(self, timeout_s: float) -> None:
        """Open the link and wait for the vehicle's first heartbeat."""

    def origin(self, timeout_s: float) -> Geodetic:
        """The vehicle's EKF origin (lat deg, lon deg, height m)."""

    def preflight(self, rate_hz: float, timeout_s: float) -> None:
        """Request telemetry at ``rate_hz`` and enter the mode that takes position targets."""

    def arm(self, timeout_s: float) -> None:
        """Arm; LinkError carries the pre-arm reason if the vehicle refuses."""

    def take_off(self, altitude_m: float, timeout_s: float) -> None:
        """Start climbing to ``altitude_m`` above the origin (returns once accepted)."""

    def send_position(self, ned_m: np.ndarray) -> None:
        """Position target (3,) LOCAL_NED m; non-blocking."""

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
