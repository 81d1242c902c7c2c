"""Target motion: the tracker's nearly-constant-velocity model, the paper's ground truth and
the coordinated turn (the IMM's second model and a truth model)."""

from __future__ import annotations

import numpy as np


def transition_matrix(dt_s: float) -> np.ndarray:
    """Eq. StateTransferMatrix: F = [[1, T], [0, 1]] (x) I_3, shape (6, 6)."""
    return np.kron(np.array([[1.0, dt_s], [0.0, 1.0]]), np.eye(3))


def process_noise(dt_s: float, intensity: float) -> np.ndarray:
    """Eq. ProcessNoiseCovariance: [[T^3/3, T^2/2], [T^2/2, T]] (x) sigma^2 I_3, shape (6, 6).

    intensity: sigma_zeta^2 in m^2/s^3.
    """
    block = np.array([[dt_s**3 / 3.0, dt_s**2 / 2.0], [dt_s**2 / 2.0, dt_s]])
    return np.kron(block, intensity * np.eye(3))


def ground_truth(
    state0: np.ndarray,
    acceleration: np.ndarray,
    slots: int,
    dt_s: float,
    batch: int = 1,
    noise_cov: np.ndarray | None = None,
    rng: np.random.Generator | None = None,
) -> np.ndarray:
    """Target states zeta_0..zeta_T, shape (B, T+1, 6).

    Deterministic constant acceleration from ``state0`` (6,) or (B, 6) with ``acceleration``
    (3,) or (B, 3) m/s^2;
    with ``noise_cov`` (6, 6) and ``rng`` also NCV process noise per slot (SPEC.md option).
    """
    f = transition_matrix(dt_s)
    drive = np.concatenate([0.5 * acceleration * dt_s**2, acceleration * dt_s], axis=-1)
    states = np.empty((batch, slots + 1, 6))
    states[:, 0] = state0
    chol = None if noise_cov is None or rng is None else np.linalg.cholesky(noise_cov)
    for t in range(1, slots + 1):
        states[:, t] = states[:, t - 1] @ f.T + drive
        if chol is not None:
            states[:, t] += rng.standard_normal((batch, 6)) @ chol.T
    return states


def turn_coefficients(omega: np.ndarray, dt_s: float) -> tuple[np.ndarray, ...]:
    """sin(wT), cos(wT), sin(wT)/w, (1 - cos wT)/w and the last two's derivatives in w, each
    shaped as ``omega`` (rad/s); the quotients by their series where |wT| < 1e-4, so that
    w = 0 is the straight line exactly."""
    wt = omega * dt_s
    small = np.abs(wt) < 1e-4
    w = np.where(small, 1.0, omega)
    s, c = np.sin(wt), np.cos(wt)
    sin_w = np.where(small, dt_s * (1.0 - wt**2 / 6.0), s / w)
    cos_w = np.where(small, 0.5 * dt_s * wt * (1.0 - wt**2 / 12.0), (1.0 - c) / w)
    d_sin_w = np.where(small, -omega * dt_s**3 / 3.0, (dt_s * c * w - s) / w**2)
    d_cos_w = np.where(
        small, 0.5 * dt_s**2 * (1.0 - wt**2 / 4.0), (dt_s * s * w - (1.0 - c)) / w**2
    )
    return s, c, sin_w, cos_w, d_sin_w, d_cos_w


def turn_step(state: np.ndarray, omega: np.ndarray, dt_s: float) -> np.ndarray:
    """One slot of a horizontal coordinated turn at rate ``omega`` (...,) rad/s (positive:
    counter-clockwise seen from above; 0: straight), constant speed and vertical velocity.
    state: (..., 6) [x, y, z, vx, vy, vz]. Returns (..., 6)."""
    s, c, sin_w, cos_w, _, _ = turn_coefficients(omega, dt_s)
    x, y, z, vx, vy, vz = np.moveaxis(state, -1, 0)
    return np.stack(
        [
            x + sin_w * vx - cos_w * vy,
            y + cos_w * vx + sin_w * vy,
            z + dt_s * vz,
            c * vx - s * vy,
            s * vx + c * vy,
            vz,
        ],
        axis=-1,
    )
