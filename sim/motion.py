"""The stub vehicle's kinematics: the project's vehicle response model (``swarm_isac.vehicles``)
in LOCAL_NED, with the ground.

The stub flies exactly the model that the environment, the planner and the ``kinematic`` link
fly, with its autopilot family's parameters (``arducopter``, fitted to ArduCopter SITL, or
``px4``), and the speed limits of the moment (``MotionLimits``: WPNAV_SPEED, WPNAV_SPEED_UP,
WPNAV_SPEED_DN and the landing speeds). The model runs in fixed steps of its own whatever the
stub's tick (``ResponseClock``), so a mission flies the same at any speed-up. A position
target within 1 mm is snapped onto, at rest (the land detector and the take-off's "at
altitude" look for a vehicle that stopped).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm_isac.vehicles import NED_TO_UP, Motion, ResponseClock, ResponseParams, response_params

SNAP_M = 1e-3


@dataclass(frozen=True)
class MotionLimits:
    """Speed limits (m/s) of a stub vehicle now (the autopilot's parameters and phase)."""

    max_speed_h_mps: float = 10.0
    max_climb_mps: float = 2.5
    max_descent_mps: float = 1.5


class PointMass:
    """position_ned_m, velocity_ned_mps: (3,) each; the ground is down = 0."""

    def __init__(self, limits: MotionLimits, response: ResponseParams | None = None) -> None:
        self.limits = limits
        self.response = response or response_params("arducopter")
        self._clock = ResponseClock(self.response)
        self._motion = Motion.at_rest(np.zeros(3))  # z up

    @property
    def position_ned_m(self) -> np.ndarray:
        return self._motion.position_m * NED_TO_UP

    @property
    def velocity_ned_mps(self) -> np.ndarray:
        return self._motion.velocity_mps * NED_TO_UP

    @property
    def reported_position_ned_m(self) -> np.ndarray:
        """(3,) m where the vehicle is now, between the model's steps: the last step's
        position moved on at its velocity for the time since (an autopilot's EKF reports the
        present, not its last control step)."""
        return self.position_ned_m + self.velocity_ned_mps * self._clock.pending_s

    @property
    def on_ground(self) -> bool:
        return self.position_ned_m[2] >= -0.05 and self.velocity_ned_mps[2] >= 0.0

    def step(
        self,
        dt_s: float,
        target_ned_m: np.ndarray | None = None,
        target_velocity_mps: np.ndarray | None = None,
    ) -> np.ndarray | None:
        """Advance ``dt_s`` (sim time) toward a position target (with ``target_velocity_mps``
        as its feed-forward), else a velocity target, else to a stop. Returns the position
        target as it is now (ArduCopter moves a target sent with a velocity along it)."""
        lim = self.limits
        self._clock.params = self.response.with_speeds(
            speed_h_mps=lim.max_speed_h_mps,
            speed_up_mps=lim.max_climb_mps,
            speed_down_mps=lim.max_descent_mps,
        )
        target = None if target_ned_m is None else np.asarray(target_ned_m, float) * NED_TO_UP
        velocity = None if target_velocity_mps is None else (
            np.asarray(target_velocity_mps, float) * NED_TO_UP)  # fmt: skip
        if target is None and velocity is None:
            velocity = np.zeros(3)
        motion, target, _ = self._clock.run(self._motion, dt_s, target, velocity)
        if motion.position_m[2] < 0.0:  # the ground stops a descent
            motion = Motion.at_rest(motion.position_m * np.array([1.0, 1.0, 0.0]))
        if (
            target is not None
            and velocity is None
            and (np.linalg.norm(target - motion.position_m) < SNAP_M)
        ):
            motion = Motion.at_rest(target)
        self._motion = motion
        return None if target is None else target * NED_TO_UP
