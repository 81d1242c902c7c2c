"""CRBs of the target parameters (eq. SensingCRB) and their CI fusion (eq. FusedCRB)."""

from __future__ import annotations

import numpy as np


def sensing_crb(
    sinr: np.ndarray, kappas: np.ndarray, bandwidth_hz: float, sinr_power: float = 2.0
) -> np.ndarray:
    """Eq. SensingCRB: [sigma_d^2, sigma_theta^2, sigma_varphi^2, sigma_v^2].

    sinr: (...,) linear; kappas: (4,). sigma_d^2 = kappa_d / (SINR^p b), the others
    kappa / SINR^p, p = ``sinr_power`` (the paper prints 2). Returns (..., 4) in m^2, rad^2,
    rad^2, (m/s)^2.
    """
    scale = np.array([1.0 / bandwidth_hz, 1.0, 1.0, 1.0])
    return kappas * scale / np.abs(sinr[..., None]) ** sinr_power


def fused_crb(crbs: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Eq. FusedCRB (covariance intersection): (sum_n w_n / sigma_n^2)^-1 per parameter.

    crbs: (..., R, 4) for R receivers in the order [BS, u_1..u_N] (leading axes: batch, and
    targets); weights: (R,). Returns (..., 4).
    """
    flat = crbs.reshape(-1, *crbs.shape[-2:])
    return (1.0 / np.einsum("r,brp->bp", weights, 1.0 / flat)).reshape(*crbs.shape[:-2], 4)
