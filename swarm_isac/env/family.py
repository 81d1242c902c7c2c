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
from swarm_isac.config.family import IntruderFamily, TargetFamily
from swarm_isac.env.seeding import BatchRng
from swarm_isac.isac.detection import poisson_counts


def _uniform(rng: BatchRng, bounds: tuple[float, float], size: tuple[int, ...]) -> np.ndarray:
    """U[low, high) draws of shape ``size`` (size[0] the batch)."""
    lo, hi = bounds
    return lo + (hi - lo) * rng.random(size)


def _on_edge(cfg: SystemConfig, radius_m: float, azimuth: np.ndarray) -> np.ndarray:
    """Points (..., 2) m on the horizontal circle of ``radius_m`` about the BS at ``azimuth``."""
    bs = np.asarray(cfg.bs_position_m, dtype=float)
    return bs[:2] + radius_m * np.stack([np.cos(azimuth), np.sin(azimuth)], -1)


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
    distance = _uniform(rng, family.horizontal_distance_m, (b, 1))[:, 0]
    azimuth = 2.0 * np.pi * rng.random((b, 1))[:, 0]
    altitude = _uniform(rng, family.altitude_m, (b, 1))[:, 0]
    speed = _uniform(rng, family.speed_mps, (b, 1))[:, 0]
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


def intruder_starts(
    family: IntruderFamily, cfg: SystemConfig, rng: BatchRng
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each environment's intruders (``IntruderFamily``): zeta_0 (B, K, 6) [m, m/s], the state
    at slot 0 of the straight level path that crosses the edge circle inward at the birth
    slot; the first and last slot each is in the air, appear (B, K) and leave (B, K), 1-based
    (appear = slots + 1 for a target slot with no birth: never in the air)."""
    b, k, slots, dt = rng.batch, cfg.n_targets, cfg.slots, cfg.slot_duration_s
    count = np.maximum(poisson_counts(rng.random((b, 1))[:, 0], family.births_per_episode, k), 1)
    window = max(1, int(np.floor(family.birth_window * slots)))
    birth = np.sort(1 + np.floor(window * rng.random((b, k))).astype(int), axis=1)  # ordered
    azimuth = 2.0 * np.pi * rng.random((b, k))
    altitude = _uniform(rng, family.altitude_m, (b, k))
    speed = _uniform(rng, family.speed_mps, (b, k))
    spread = np.deg2rad(family.heading_spread_deg)
    heading = azimuth + np.pi + spread * (2.0 * rng.random((b, k)) - 1.0)
    bs = np.asarray(cfg.bs_position_m, dtype=float)
    edge = _on_edge(cfg, family.edge_radius_m, azimuth)
    velocity = speed[..., None] * np.stack([np.cos(heading), np.sin(heading)], -1)  # (B, K, 2)
    # the chord: |edge + v t - bs| = R again at t = -2 (edge - bs) . v / |v|^2
    crossing = -2.0 * np.einsum("bki,bki->bk", edge - bs[:2], velocity) / speed**2  # s
    leave = np.minimum(birth + np.floor(crossing / dt).astype(int), slots)
    start_xy = edge - velocity * (birth * dt)[..., None]  # slot 0 of the straight path
    zeros = np.zeros((b, k, 1))
    start = np.concatenate([start_xy, altitude[..., None], velocity, zeros], axis=-1)
    born = np.arange(k)[None] < count[:, None]
    return start, np.where(born, birth, slots + 1), np.where(born, leave, slots)


def presence(appear: np.ndarray, leave: np.ndarray, batch: int, slots: int) -> np.ndarray:
    """Which targets are in the air in each slot, (B, T+1, K) bool, from their first and last
    slots appear and leave, (K,) or (B, K), 1-based; index 0 (zeta_0, before slot 1) is as
    slot 1."""
    t = np.arange(slots + 1)
    t[0] = 1
    first = np.broadcast_to(appear, (batch, np.shape(appear)[-1]))[:, None]
    last = np.broadcast_to(leave, first[:, 0].shape)[:, None]
    return (t[None, :, None] >= first) & (t[None, :, None] <= last)


def edge_prior(
    family: IntruderFamily, cfg: SystemConfig, batch: int
) -> tuple[np.ndarray, np.ndarray]:
    """The K target slots' start for a tracker told nothing of the intruders: slot k at
    rest on the edge circle at azimuth 2 pi k / K, at the middle of ``altitude_m``, with
    sigma the edge radius in position and the top speed in velocity. Returns states
    (B K, 6) and covariances (B K, 6, 6)."""
    k = cfg.n_targets
    azimuth = 2.0 * np.pi * np.arange(k) / k
    xy = _on_edge(cfg, family.edge_radius_m, azimuth)
    state = np.concatenate([xy, np.full((k, 1), np.mean(family.altitude_m)), np.zeros((k, 3))], -1)
    sigma = np.r_[np.full(3, family.edge_radius_m), np.full(3, family.speed_mps[1])]
    cov = np.broadcast_to(np.diag(sigma**2), (batch * k, 6, 6)).copy()
    return np.tile(state, (batch, 1)), cov
