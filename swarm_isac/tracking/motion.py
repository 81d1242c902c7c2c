"""Target motion: the tracker's nearly-constant-velocity model and the ground truth."""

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
