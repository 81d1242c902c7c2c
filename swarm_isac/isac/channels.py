"""Rician channel amplitudes (eqs. BSSensingChannelGain, UAVSensingChannelGain, CommChannelGain).

Each gain is (sqrt(K/(K+1)) + sqrt(1/(K+1)) g) * sqrt(beta0 / PL) with g ~ CN(0, 1) drawn
per link per slot (g = 0 for line of sight only). Distances in m, gains linear.
"""

from __future__ import annotations

import numpy as np


def rician_term(k_factor: float, g: np.ndarray) -> np.ndarray:
    """sqrt(K/(K+1)) + sqrt(1/(K+1)) g for small-scale fading draws g (any shape, complex)."""
    return np.sqrt(k_factor / (k_factor + 1.0)) + np.sqrt(1.0 / (k_factor + 1.0)) * g


def draw_fading(rng: np.random.Generator | None, shape: tuple[int, ...]) -> np.ndarray:
    """g ~ CN(0, 1) of the given shape; zeros (line of sight only) when rng is None."""
    if rng is None:
        return np.zeros(shape, dtype=complex)
    return (rng.standard_normal(shape) + 1j * rng.standard_normal(shape)) / np.sqrt(2.0)


def bs_sensing_gain(d_bt: np.ndarray, beta0: float, k_factor: float, g: np.ndarray) -> np.ndarray:
    """Eq. BSSensingChannelGain, BS -> target -> BS: path loss d_bt^4. Shapes (B, K) ->
    (B, K), one per target."""
    return rician_term(k_factor, g) * np.sqrt(beta0 / d_bt**4)


def uav_sensing_gain(
    d_bt: np.ndarray, d_ut: np.ndarray, beta0: float, k_factor: float, g: np.ndarray
) -> np.ndarray:
    """Eq. UAVSensingChannelGain, BS -> target k -> UAV n: d_bt^2 d_ut^2.

    d_bt: (B, K), d_ut: (B, K, N), g: (B, K, N). Returns (B, K, N).
    """
    return rician_term(k_factor, g) * np.sqrt(beta0 / (d_bt[..., None] ** 2 * d_ut**2))


def comm_gain(d_bu: np.ndarray, beta0: float, k_factor: float, g: np.ndarray) -> np.ndarray:
    """Eq. CommChannelGain, BS -> UAV n: d_bu^2. d_bu, g: (B, N). Returns (B, N)."""
    return rician_term(k_factor, g) * np.sqrt(beta0 / d_bu**2)


def uav_echo_gain(
    d_bu: np.ndarray, d_uu: np.ndarray, beta0: float, k_factor: float, g: np.ndarray
) -> np.ndarray:
    """Echo off UAV i seen at UAV n (SPEC.md): sqrt(beta0_s / (d(bs,u_i)^2 d(u_i,u_n)^2)).

    d_bu: (B, N) distances BS-u_i; d_uu: (B, N, N) with [b, n, i] = d(u_i, u_n); g: (B, N, N).
    Returns (B, N, N) indexed [b, n, i]; the diagonal (i = n) is set to 0.
    """
    n = d_uu.shape[-1]
    off = ~np.eye(n, dtype=bool)
    safe = np.where(off, d_uu, 1.0)
    gain = rician_term(k_factor, g) * np.sqrt(beta0 / (d_bu[:, None, :] ** 2 * safe**2))
    return np.where(off, gain, 0.0)
