"""Eq. CartesianTosphericalTransformation: target state -> [d, theta, varphi, v] about the BS."""

from __future__ import annotations

import numpy as np


def measure(state: np.ndarray, bs_position: np.ndarray) -> np.ndarray:
    """h(zeta): range d (m), polar angle theta = arccos(z/d), azimuth varphi = atan2(y, x)
    (rad) and radial velocity v = (r . v)/d (m/s), r = position - BS.

    state: (..., n >= 6), [x, y, z, vx, vy, vz, ...]; components past the sixth (the IMM's
    turn rate) do not enter h. Returns (..., 4).
    """
    r = state[..., :3] - bs_position
    vel = state[..., 3:6]
    d = np.linalg.norm(r, axis=-1)
    theta = np.arccos(np.clip(r[..., 2] / d, -1.0, 1.0))
    varphi = np.arctan2(r[..., 1], r[..., 0])
    v = np.einsum("...i,...i->...", r, vel) / d
    return np.stack([d, theta, varphi, v], axis=-1)


def measurement_jacobian(state: np.ndarray, bs_position: np.ndarray) -> np.ndarray:
    """Analytic Jacobian dh/dzeta, shape (..., 4, n), for state (..., n >= 6) (zero past the
    sixth column)."""
    r = state[..., :3] - bs_position
    vel = state[..., 3:6]
    x, y, z = r[..., 0], r[..., 1], r[..., 2]
    d2 = np.einsum("...i,...i->...", r, r)
    d = np.sqrt(d2)
    rho2 = x**2 + y**2
    rho = np.sqrt(rho2)
    rv = np.einsum("...i,...i->...", r, vel)
    jac = np.zeros((*state.shape[:-1], 4, state.shape[-1]))
    jac[..., 0, :3] = r / d[..., None]
    jac[..., 1, 0] = x * z / (rho * d2)
    jac[..., 1, 1] = y * z / (rho * d2)
    jac[..., 1, 2] = -rho / d2
    jac[..., 2, 0] = -y / rho2
    jac[..., 2, 1] = x / rho2
    jac[..., 3, :3] = vel / d[..., None] - (rv / d**3)[..., None] * r
    jac[..., 3, 3:6] = r / d[..., None]
    return jac


def wrap_angles(residual: np.ndarray) -> np.ndarray:
    """Wrap the two angle components (theta, varphi) of residuals (..., 4) to (-pi, pi]."""
    out = residual.copy()
    out[..., 1:3] = np.pi - np.mod(np.pi - residual[..., 1:3], 2.0 * np.pi)
    return out
