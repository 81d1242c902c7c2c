"""The target's true path under each ``target_motion`` model (``config.motion``), batched.

``truth_path`` is what ``IsacCore.reset`` calls. ``constant_acceleration`` is
``motion.ground_truth``, the paper's, unchanged; the coordinated turn, Singer's random
acceleration and a scripted waypoint path live here. All return (B, T+1, 6): zeta_0..zeta_T,
positions in m and velocities in m/s, slot t at time t * dt_s.
"""

from __future__ import annotations

import numpy as np

from swarm_isac.config.motion import (
    ConstantAcceleration,
    CoordinatedTurn,
    Singer,
    TargetMotion,
    WaypointPath,
)
from swarm_isac.tracking.motion import ground_truth, turn_step


def turn_rates(motion: CoordinatedTurn, slots: int) -> np.ndarray:
    """The turn rate over each slot t = 1..T, shape (T,), rad/s (0 outside the turns)."""
    rates = np.zeros(slots)
    for turn in motion.turns:
        rates[turn.start_slot : min(turn.stop_slot, slots)] = np.deg2rad(turn.rate_dps)
    return rates


def _turn_path(motion: CoordinatedTurn, start: np.ndarray, slots: int, dt_s: float) -> np.ndarray:
    states = np.empty((start.shape[0], slots + 1, 6))
    states[:, 0] = start
    for t, omega in enumerate(turn_rates(motion, slots), start=1):
        states[:, t] = turn_step(states[:, t - 1], omega, dt_s)
    return states


def _singer_path(
    motion: Singer, start: np.ndarray, slots: int, dt_s: float, rng: np.random.Generator
) -> np.ndarray:
    b = start.shape[0]
    r = np.exp(-dt_s / motion.time_constant_s)
    sigma = motion.acceleration_sigma_mps2
    draws = rng.standard_normal((b, slots + 1, 3))
    acc = sigma * draws[:, 0]
    states = np.empty((b, slots + 1, 6))
    states[:, 0] = start
    for t in range(1, slots + 1):
        pos, vel = states[:, t - 1, :3], states[:, t - 1, 3:]
        states[:, t, :3] = pos + vel * dt_s + 0.5 * acc * dt_s**2
        states[:, t, 3:] = vel + acc * dt_s
        acc = r * acc + sigma * np.sqrt(1.0 - r**2) * draws[:, t]
    return states


def _waypoint_path(motion: WaypointPath, start: np.ndarray, slots: int, dt_s: float) -> np.ndarray:
    b = start.shape[0]
    points = np.asarray(motion.waypoints_m, dtype=float)  # (P, 3)
    states = np.zeros((b, slots + 1, 6))
    states[:, 0] = start
    pos, leg = start[:, :3].copy(), np.zeros(b, dtype=int)
    for t in range(1, slots + 1):
        budget = np.full(b, motion.speed_mps * dt_s)
        heading = np.zeros((b, 3))
        for _ in range(len(points)):  # a slot may pass several waypoints
            active = leg < len(points)
            goal = points[np.minimum(leg, len(points) - 1)]
            to_goal = goal - pos
            dist = np.linalg.norm(to_goal, axis=1)
            unit = to_goal / np.maximum(dist, 1e-12)[:, None]
            move = np.where(active, np.minimum(budget, dist), 0.0)
            pos = pos + unit * move[:, None]
            heading = np.where((active & (move > 0))[:, None], unit, heading)
            reached = active & (budget >= dist)
            budget = np.where(reached, budget - dist, 0.0)
            leg = leg + reached
        holding = leg >= len(points)
        states[:, t, :3] = pos
        states[:, t, 3:] = np.where(holding[:, None], 0.0, heading * motion.speed_mps)
    return states


def truth_path(
    motion: TargetMotion,
    start: np.ndarray,
    acceleration: np.ndarray,
    slots: int,
    dt_s: float,
    noise_cov: np.ndarray | None = None,
    rng: np.random.Generator | None = None,
    motion_rng: np.random.Generator | None = None,
) -> np.ndarray:
    """The target's states zeta_0..zeta_T, (B, T+1, 6), from ``start`` (B, 6).

    acceleration: (B, 3) m/s^2, the paper's constant acceleration (``constant_acceleration``
    only); noise_cov, rng: its optional NCV process noise (``motion.ground_truth``);
    motion_rng: the stream of Singer's accelerations (required for ``singer``). Any object
    with numpy's ``standard_normal(size)`` serves as a stream (``env.seeding.BatchRng``).
    """
    start = np.asarray(start, dtype=float)
    if isinstance(motion, ConstantAcceleration):
        return ground_truth(
            start, acceleration, slots, dt_s, batch=start.shape[0], noise_cov=noise_cov, rng=rng
        )
    if isinstance(motion, CoordinatedTurn):
        return _turn_path(motion, start, slots, dt_s)
    if isinstance(motion, Singer):
        if motion_rng is None:
            raise ValueError("truth_path: the singer model needs motion_rng")
        return _singer_path(motion, start, slots, dt_s, motion_rng)
    return _waypoint_path(motion, start, slots, dt_s)
