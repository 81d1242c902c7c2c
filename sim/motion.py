"""The stub vehicle's kinematics: a point mass in LOCAL_NED, speed- and acceleration-limited.

A position target is approached at the largest speed from which braking at the
acceleration limit, in the steps the simulation takes, stops exactly on it (sqrt(2 a d) as
the steps shrink), so coarse steps (a loaded host, a high speedup) do not overshoot. Speeds
are capped by the horizontal, climb and descent limits; a velocity target is tracked
directly. Velocity changes are limited to ``max_accel_mps2``. The defaults are ArduCopter's
WPNAV_SPEED, WPNAV_SPEED_UP, WPNAV_SPEED_DN; the acceleration is a brisk 5 m/s^2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class MotionLimits:
    """Speed limits (m/s) and the acceleration limit (m/s^2) of a stub vehicle."""

    max_speed_h_mps: float = 10.0
    max_climb_mps: float = 2.5
    max_descent_mps: float = 1.5
    max_accel_mps2: float = 5.0


def stopping_speed(dist_m: float, dt_s: float, accel_mps2: float) -> float:
    """The largest speed (m/s) for the next ``dt_s`` step from which steps braking
    ``accel_mps2 * dt_s`` each end exactly ``dist_m`` ahead, the last at most that fast.

    m steps of speeds v_m + (m - k) s (s = a dt, 0 < v_m <= s) cover d = dt (m v_m +
    s m (m - 1) / 2); m is the fewest that reach d. sqrt(2 a d) as dt -> 0."""
    s = accel_mps2 * dt_s
    if s <= 0.0:
        return math.sqrt(2.0 * accel_mps2 * dist_m)
    reach = dist_m / dt_s  # d / dt, in units of speed
    m = max(1, math.ceil((math.sqrt(1.0 + 8.0 * reach / s) - 1.0) / 2.0 - 1e-12))
    last = (reach - s * m * (m - 1) / 2.0) / m
    return last + (m - 1) * s


class PointMass:
    """position_ned_m, velocity_ned_mps: (3,) each; the ground is down = 0."""

    def __init__(self, limits: MotionLimits) -> None:
        self.limits = limits
        self.position_ned_m = np.zeros(3)
        self.velocity_ned_mps = np.zeros(3)

    @property
    def on_ground(self) -> bool:
        return self.position_ned_m[2] >= -0.05 and self.velocity_ned_mps[2] >= 0.0

    def _cap(self, v: np.ndarray) -> np.ndarray:
        """Clip a velocity (3,) to the horizontal, climb and descent limits."""
        lim = self.limits
        out = v.copy()
        h = math.hypot(v[0], v[1])
        if h > lim.max_speed_h_mps:
            out[:2] *= lim.max_speed_h_mps / h
        out[2] = min(max(v[2], -lim.max_climb_mps), lim.max_descent_mps)
        return out

    def step(
        self,
        dt_s: float,
        target_ned_m: np.ndarray | None = None,
        target_velocity_mps: np.ndarray | None = None,
    ) -> None:
        """Advance ``dt_s`` (sim time) toward a position target, else a velocity target,
        else to a stop."""
        a = self.limits.max_accel_mps2
        if target_ned_m is not None:
            offset = np.asarray(target_ned_m, dtype=float) - self.position_ned_m
            dist = float(np.linalg.norm(offset))
            if dist < 1e-3:
                wanted = np.zeros(3)
            else:
                wanted = self._cap(offset / dist * stopping_speed(dist, dt_s, a))
        elif target_velocity_mps is not None:
            wanted = self._cap(np.asarray(target_velocity_mps, dtype=float))
        else:
            wanted = np.zeros(3)
        change = wanted - self.velocity_ned_mps
        norm = float(np.linalg.norm(change))
        if norm > a * dt_s:
            change *= a * dt_s / norm
        self.velocity_ned_mps = self.velocity_ned_mps + change
        self.position_ned_m = self.position_ned_m + self.velocity_ned_mps * dt_s
        if self.position_ned_m[2] > 0.0:  # the ground stops a descent
            self.position_ned_m[2] = 0.0
            self.velocity_ned_mps[:] = 0.0
        if target_ned_m is not None and np.linalg.norm(target_ned_m - self.position_ned_m) < 1e-3:
            self.position_ned_m = np.asarray(target_ned_m, dtype=float).copy()
            self.velocity_ned_mps[:] = 0.0
