"""Batched EKF of the paper's Section III-D and the PCRB recursion (covariance form)."""

from __future__ import annotations

import numpy as np

from swarm_isac.tracking.measurement import measure, measurement_jacobian, wrap_angles


def predict_state(state: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Eq. MotionStatePrediction: zeta_{t|t-1} = F zeta_{t-1}. state: (B, 6)."""
    return state @ f.T


def predict_covariance(cov: np.ndarray, f: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Eq. MSEMatrixPrediction: M_{t|t-1} = F M F^T + Phi. cov: (B, 6, 6)."""
    return f @ cov @ f.T + q


def innovation_covariance(jac: np.ndarray, pht: np.ndarray, meas_cov: np.ndarray) -> np.ndarray:
    """S = H M H^T + Psi from H (..., 4, n), M H^T (..., n, 4) and Psi (..., 4, 4)."""
    return jac @ pht + meas_cov


def covariance_update(
    cov_pred: np.ndarray, jac: np.ndarray, meas_cov: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Eqs. almanGainCalculation and MSEMatrixUpdate in Joseph form.

    cov_pred: (B, 6, 6); jac: (B, 4, 6); meas_cov: (B, 4, 4). Returns (posterior (B, 6, 6),
    gain K (B, 6, 4)). Joseph form keeps the posterior symmetric and PSD even though
    sigma_d^2 is ~1e-9 m^2 while the prior is ~1 m^2.
    """
    pht = cov_pred @ np.swapaxes(jac, -1, -2)
    innov_cov = innovation_covariance(jac, pht, meas_cov)
    gain = np.swapaxes(np.linalg.solve(innov_cov, np.swapaxes(pht, -1, -2)), -1, -2)
    i_kh = np.eye(cov_pred.shape[-1]) - gain @ jac
    post = i_kh @ cov_pred @ np.swapaxes(i_kh, -1, -2) + gain @ meas_cov @ np.swapaxes(gain, -1, -2)
    return 0.5 * (post + np.swapaxes(post, -1, -2)), gain


def ekf_update(
    state_pred: np.ndarray,
    cov_pred: np.ndarray,
    measurement: np.ndarray,
    meas_cov: np.ndarray,
    bs_position: np.ndarray,
    iterations: int = 1,
) -> tuple[np.ndarray, np.ndarray]:
    """Eq. MotionStateTracking with angle residuals wrapped; Gauss-Newton iterated when
    ``iterations`` > 1 (IEKF).

    With ``iterations`` = 1 this is the paper's EKF: H at the predicted state. Each further
    iteration relinearises h at the current estimate x_i:
    x_{i+1} = x_pred + K_i (y - h(x_i) - H_i (x_pred - x_i)).
    state_pred: (B, n); cov_pred: (B, n, n); measurement: (B, 4); meas_cov: (B, 4, 4), n = 6
    (the paper's state) or 7 (an IMM model's, with the turn rate). Returns (state (B, n),
    covariance (B, n, n)).
    """
    state = state_pred
    for _ in range(iterations):
        jac = measurement_jacobian(state, bs_position)
        post, gain = covariance_update(cov_pred, jac, meas_cov)
        residual = wrap_angles(measurement - measure(state, bs_position))
        residual = residual - np.einsum("bij,bj->bi", jac, state_pred - state)
        state = state_pred + np.einsum("bij,bj->bi", gain, residual)
    return state, post


def pcrb_step(
    pcrb_prev: np.ndarray, f: np.ndarray, q: np.ndarray, jac: np.ndarray, meas_cov: np.ndarray
) -> np.ndarray:
    """Eqs. PriorFIM, DataFIM, PCRB in covariance (Riccati) form.

    PCRB_t = ((Phi + F PCRB_{t-1} F^T)^-1 + H^T Psi^-1 H)^-1, computed without inverting
    the FIM. pcrb_prev: (B, 6, 6); jac: (B, 4, 6); meas_cov: (B, 4, 4). Returns (B, 6, 6).
    """
    return covariance_update(predict_covariance(pcrb_prev, f, q), jac, meas_cov)[0]


def modelled_pcrb_step(
    pcrb_prev: np.ndarray,
    f: np.ndarray,
    q: np.ndarray,
    state: np.ndarray,
    bs_position: np.ndarray,
    crb: np.ndarray,
) -> np.ndarray:
    """``pcrb_step`` with the Jacobian at ``state`` (B, 6) and Psi = diag(``crb``) (B, 4), the
    fused CRB a planner predicts for its action. Returns (B, 6, 6)."""
    psi = np.zeros((*crb.shape, crb.shape[-1]))
    idx = np.arange(crb.shape[-1])
    psi[..., idx, idx] = crb
    return pcrb_step(pcrb_prev, f, q, measurement_jacobian(state, bs_position), psi)
