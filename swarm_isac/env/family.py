"""Draws of a scenario family: each environment's target start from its episode's stream.

``target_starts`` is what ``IsacCore.reset`` calls when the configuration has a
``target_family`` (``swarm_isac.config.family``); without one every environment starts from
the configuration's fixed target state. The draw uses a stream of its own, one generator
per environment (``BatchSeeds.spawn_per_environment``, spawned after the fading,
measurement and initial-condition streams), so a fixed preset's episodes are bit for bit
what they were before families existed, and under one seed S episode b's geometry depends
on S and b alone: the same in ``simulate`` and ``evaluate --seed S`` whatever the number of
episodes, in ``replay`` (its ``geometry_seed``: episode 0) and in a mission (its ``seed``).
"""

from __future__ import annotations

import numpy as np

from swarm_isac.config import SystemConfig
from swarm_isac.config.family import TargetFamily
from swarm_isac.env.seeding import BatchRng


def _uniform(rng: BatchRng, bounds: tuple[float, float], batch: int) -> np.ndarray:
    lo, hi = bounds
    return lo + (hi - lo) * rng.random((batch, 1))[:, 0]


def vertical_speed_bounds(
    altitude_m: np.ndarray,
    acceleration_z_mps2: np.ndarray,
    bounds_m: tuple[float, float],
    duration_s: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The vertical speeds v (B,) m/s that keep z0 + v t + a t^2 / 2 within ``bounds_m`` for
    every t in [0, duration_s], as (low, high), each (B,); low > high where none does.

    altitude_m, acceleration_z_mps2: (B,). The constraint is linear in v for each t, so the
    interval is an intersection; it is taken on a fine grid of t (endpoints included), where
    the quadratic's extremes lie within a fraction of a metre of the grid's.
    """
    t = np.linspace(0.0, duration_s, 257)[1:]  # (K,), t > 0
    drift = altitude_m[:, None] + 0.5 * acceleration_z_mps2[:, None] * t**2  # (B, K)
    low = ((bounds_m[0] - drift) / t).max(axis=1)
    high = ((bounds_m[1] - drift) / t).min(axis=1)
    return low, high


def target_starts(
    family: TargetFamily, cfg: SystemConfig, rng: BatchRng
) -> tuple[np.ndarray, np.ndarray]:
    """Each environment's target start zeta_0 (B, 6) [m, m/s] and acceleration (B, 3) m/s^2,
    drawn from ``family`` (see ``TargetFamily``) around the BS at ``cfg.bs_position_m``."""
    b = rng.batch
    distance = _uniform(rng, family.horizontal_distance_m, b)
    azimuth = 2.0 * np.pi * rng.random((b, 1))[:, 0]
    altitude = _uniform(rng, family.altitude_m, b)
    speed = _uniform(rng, family.speed_mps, b)
    direction = rng.standard_normal((b, 3))
    direction /= np.maximum(np.linalg.norm(direction, axis=1, keepdims=True), 1e-12)
    accelerated = rng.random((b, 1)) < family.acceleration_probability  # (B, 1)
    acceleration = np.where(accelerated, np.asarray(cfg.target_acceleration_mps2), 0.0)

    velocity = speed[:, None] * direction
    duration = cfg.slots * cfg.slot_duration_s
    low, high = vertical_speed_bounds(
        altitude, acceleration[:, 2], family.altitude_bounds_m, duration
    )
    if np.any(low > high):
        raise ValueError(
            "target_family: with target_acceleration_mps2 z = "
            f"{cfg.target_acceleration_mps2[2]} m/s^2 over {duration:g} s no vertical speed "
            f"keeps a start in altitude_m = {list(family.altitude_m)} within altitude_bounds_m "
            f"= {list(family.altitude_bounds_m)}; widen the bounds or lower the acceleration"
        )
    # clip the vertical part; the horizontal part takes up the rest of the drawn speed
    vertical = np.clip(velocity[:, 2], low, high)
    horizontal = (
        velocity[:, :2] / np.maximum(np.linalg.norm(velocity[:, :2], axis=1), 1e-12)[:, None]
    )
    velocity[:, :2] = horizontal * np.sqrt(np.maximum(speed**2 - vertical**2, 0.0))[:, None]
    velocity[:, 2] = vertical

    bs = np.asarray(cfg.bs_position_m, dtype=float)
    position = np.stack(
        [
            bs[0] + distance * np.cos(azimuth),
            bs[1] + distance * np.sin(azimuth),
            altitude,
        ],
        axis=1,
    )
    return np.concatenate([position, velocity], axis=1), acceleration
