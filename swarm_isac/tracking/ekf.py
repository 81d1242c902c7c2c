"""Batched EKF of the paper's Section III-D and the PCRB recursion (covariance form)."""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from swarm_isac.tracking.measurement import (
    direction_cosine_jacobian,
    measure,
    measure_direction_cosines,
    measurement_jacobian,
    near_pole,
    to_direction_cosines,
    wrap_angles,
)


class MeasurementForm(NamedTuple):
    """How the EKF reads a measurement: h (state (..., n), BS) -> (..., 4), its Jacobian
    -> (..., 4, n), and the residual (y, h(x)) -> (..., 4)."""

    measure: Callable[[np.ndarray, np.ndarray], np.ndarray]
    jacobian: Callable[[np.ndarray, np.ndarray], np.ndarray]
    residual: Callable[[np.ndarray, np.ndarray], np.ndarray]


# eq. CartesianTosphericalTransformation, angle residuals wrapped: the paper's
SPHERICAL = MeasurementForm(measure, measurement_jacobian, lambda y, h: wrap_angles(y - h))
# [d, u, v, radial velocity]: the same measurement without the zenith's pole
DIRECTION_COSINES = MeasurementForm(
    measure_direction_cosines, direction_cosine_jacobian, np.subtract
)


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
    pole_guard_sigmas: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Eq. MotionStateTracking with angle residuals wrapped; Gauss-Newton iterated when
    ``iterations`` > 1 (IEKF).

    With ``iterations`` = 1 this is the paper's EKF: H at the predicted state. Each further
    iteration relinearises h at the current estimate x_i:
    x_{i+1} = x_pred + K_i (y - h(x_i) - H_i (x_pred - x_i)).
    Where the BS's zenith lies within ``pole_guard_sigmas`` sigma of the predicted horizontal
    position (``measurement.near_pole``; 0: never) the same update runs on the measurement
    as direction cosines (``DIRECTION_COSINES``); elsewhere it is the paper's, bit for bit.
    state_pred: (B, n); cov_pred: (B, n, n); measurement: (B, 4); meas_cov: (B, 4, 4), n = 6
    (the paper's state) or 7 (an IMM model's, with the turn rate). Returns (state (B, n),
    covariance (B, n, n)).
    """
    return _with_pole_guard(
        _iterated_update, state_pred, cov_pred, measurement, meas_cov, bs_position,
        pole_guard_sigmas, iterations,
    )  # fmt: skip


def _with_pole_guard(fn, state_pred, cov_pred, measurement, meas_cov, bs_position, guard, *extra):
    """``fn(state_pred, cov_pred, y, psi, bs_position, *extra, form)`` (a tuple of (B, ...)
    arrays) in the paper's form, with the rows near the pole (``near_pole``) redone on the
    measurement as direction cosines."""
    near = near_pole(state_pred, cov_pred, bs_position, guard)
    args = (state_pred, cov_pred, measurement, meas_cov, bs_position, *extra)
    if not near.any():
        return fn(*args, SPHERICAL)
    with np.errstate(divide="ignore", invalid="ignore"):  # h's rows at the pole: replaced
        out = fn(*args, SPHERICAL)
    y, psi = to_direction_cosines(measurement[near], meas_cov[near])
    redone = fn(state_pred[near], cov_pred[near], y, psi, bs_position, *extra, DIRECTION_COSINES)
    for full, rows in zip(out, redone, strict=True):
        full[near] = rows
    return out


def _iterated_update(
    state_pred: np.ndarray,
    cov_pred: np.ndarray,
    measurement: np.ndarray,
    meas_cov: np.ndarray,
    bs_position: np.ndarray,
    iterations: int,
    form: MeasurementForm,
) -> tuple[np.ndarray, np.ndarray]:
    """``ekf_update``'s (iterated) update with the measurement read as ``form``."""
    state = state_pred
    for _ in range(iterations):
        jac = form.jacobian(state, bs_position)
        post, gain = covariance_update(cov_pred, jac, meas_cov)
        residual = form.residual(measurement, form.measure(state, bs_position))
        residual = residual - np.einsum("bij,bj->bi", jac, state_pred - state)
        state = state_pred + np.einsum("bij,bj->bi", gain, residual)
    return state, post


def innovation(
    state_pred: np.ndarray,
    cov_pred: np.ndarray,
    measurement: np.ndarray,
    meas_cov: np.ndarray,
    bs_position: np.ndarray,
    pole_guard_sigmas: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """The innovation y - h(x_pred) (B, 4) and its covariance S = H M H^T + Psi (B, 4, 4) of
    the measurement (B, 4) with Psi (B, 4, 4) against the prediction (B, n), (B, n, n), in
    the form ``ekf_update`` reads it (direction cosines near the pole)."""
    return _with_pole_guard(
        _innovation, state_pred, cov_pred, measurement, meas_cov, bs_position, pole_guard_sigmas
    )


def _innovation(state_pred, cov_pred, measurement, meas_cov, bs_position, form):
    jac = form.jacobian(state_pred, bs_position)
    cov = innovation_covariance(jac, cov_pred @ np.swapaxes(jac, -1, -2), meas_cov)
    return form.residual(measurement, form.measure(state_pred, bs_position)), cov


def normalised_innovation_squared(residual: np.ndarray, innov_cov: np.ndarray) -> np.ndarray:
    """NIS e^T S^-1 e of innovations e (B, m) with covariances S (B, m, m): (B,), chi-square
    with m degrees of freedom for a consistent filter."""
    solved = np.linalg.solve(innov_cov, residual[..., None])[..., 0]
    return np.einsum("ni,ni->n", residual, solved)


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
