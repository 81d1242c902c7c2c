"""The GM-PHD predictor and updater (Vo & Ma, "The Gaussian mixture probability hypothesis
density filter", IEEE Trans. SP 54(11), 2006), extended to the BS's nonlinear h.

Prediction (their Proposition 1): each surviving component w, m, P -> p_S w, F m,
F P F^T + Q with the tracker's constant-velocity F and Q (``motion``); the birth intensity
(``birth``) joins the predicted mixture. Update (Proposition 2, with the EKF linearisation
of their Section V-A, as Stone Soup's ``PHDUpdater`` over an ``ExtendedKalmanUpdater``): h
is linearised at each predicted component's mean (``measurement.measurement_jacobian``) and
every component meets every measurement. The posterior holds, for each measurement z and
component j, the Kalman update of j with z (angle residuals wrapped, ``measurement.
wrap_angles``), and each component once more as missed, weight (1 - p_D) w. Ordered as
Stone Soup orders it: measurement-major detections, then the missed copies. The update's
components inherit their prior's label.

Per environment (``mixture``'s note); the update is vectorised over components and
measurements, (J, Z, ...). The Gaussian likelihoods are taken in the log domain (the
range variance of the CRB-derived Psi is ~1e-9 m^2; densities overflow and underflow).
"""

from __future__ import annotations

import numpy as np

from swarm_isac.tracking.ekf import covariance_update, innovation_covariance, predict_covariance
from swarm_isac.tracking.measurement import measure, measurement_jacobian, wrap_angles
from swarm_isac.tracking.mixture import GaussianMixture

LOG_2PI = float(np.log(2.0 * np.pi))


def phd_predict(
    posterior: GaussianMixture, f: np.ndarray, q: np.ndarray, survival_probability: float
) -> GaussianMixture:
    """Proposition 1, the surviving targets' intensity: weights p_S w, means F m, covariances
    F P F^T + Q (eqs. MotionStatePrediction, MSEMatrixPrediction per component). posterior:
    J components of dimension n; f, q: (n, n) (``motion.transition_matrix``,
    ``motion.process_noise``); survival_probability: p_S in [0, 1]. Labels kept."""
    return GaussianMixture(
        survival_probability * posterior.weights,
        posterior.means @ f.T,
        predict_covariance(posterior.covs, f, q),
        posterior.labels,
    )


def gaussian_log_likelihood(
    residual: np.ndarray, innov_cov: np.ndarray, of: np.ndarray | None = None
) -> np.ndarray:
    """log q = log N(r; 0, S) = -(r^T S^-1 r + log det(2 pi S)) / 2 of residuals r (..., m)
    with covariances S (..., m, m), in Proposition 2's q_k(z). Returns (...).

    With ``of`` (Z,) int the residuals are (..., Z, m) and share U covariances
    (..., U, m, m): residual z has covariance ``of[z]``; each S is inverted once, and the
    residuals of each are taken together."""
    m = residual.shape[-1]
    if of is None:
        solved = np.linalg.solve(innov_cov, residual[..., None])[..., 0]
        _, logdet = np.linalg.slogdet(innov_cov)
        quadratic = np.einsum("...i,...i->...", residual, solved)
    else:
        inverse, (_, logdet) = np.linalg.inv(innov_cov), np.linalg.slogdet(innov_cov)
        quadratic = np.empty(residual.shape[:-1])
        for u in range(innov_cov.shape[-3]):
            cols = np.flatnonzero(of == u)
            part = residual[..., cols, :]
            solved = part @ inverse[..., u, :, :]  # S^-1 is symmetric
            quadratic[..., cols] = np.einsum("...za,...za->...z", solved, part)
        logdet = logdet[..., of]
    return -0.5 * (quadratic + logdet + m * LOG_2PI)


def detection_weights(
    log_detected_weight: np.ndarray, log_likelihood: np.ndarray, clutter_density: float
) -> np.ndarray:
    """Proposition 2's updated weights, w_j(z) = p_D,j w_j q_j(z) / (kappa(z) +
    sum_l p_D,l w_l q_l(z)), in the log domain. log_detected_weight: (J,) log p_D,j w_j;
    log_likelihood: (J, Z) log q_j(z); clutter_density: kappa, uniform over the measurement
    space (1 / (m rad^2 m/s)). Returns (J, Z)."""
    numerators = log_detected_weight[:, None] + log_likelihood
    with np.errstate(divide="ignore"):  # kappa = 0: no clutter
        log_kappa = np.log(clutter_density)
    # kappa + sum_l p_D,l w_l q_l(z), scaled by the largest term of each column
    shift = np.maximum(numerators.max(axis=0), log_kappa)  # (Z,)
    with np.errstate(invalid="ignore"):  # -inf - -inf: nothing explains z and kappa = 0
        terms = np.exp(numerators - shift)
        weights = terms / (np.exp(log_kappa - shift) + terms.sum(axis=0))
    return np.nan_to_num(weights, nan=0.0)


def phd_update(
    predicted: GaussianMixture,
    measurements: np.ndarray,
    meas_cov: np.ndarray,
    bs_position: np.ndarray,
    detection_probability: float | np.ndarray,
    clutter_density: float,
    prune_threshold: float = 0.0,
) -> tuple[GaussianMixture, np.ndarray]:
    """Proposition 2 with h linearised at each predicted mean (module docstring).

    predicted: J components of dimension n >= 6; measurements: (Z, 4) [d (m), theta (rad),
    varphi (rad), v (m/s)]; meas_cov: (Z, 4, 4) each measurement's Psi; bs_position: (3,) m;
    detection_probability: p_D, a scalar or (J,) per predicted component (p_D at the
    component, e.g. from its SINR); clutter_density: kappa (``detection_weights``);
    prune_threshold: a detected component lighter than this is not formed (the reduction's
    pruning, done before the states are: most of the J Z pairs weigh nothing; their weight
    is explained.sum() less the formed detected components'). Returns (the posterior, with
    ``prune_threshold`` 0 J (Z + 1) components: for z_0 components 0..J-1, z_1 ..., then
    the missed; and ``explained`` (Z,), sum_j w_j(z): the share of each measurement that the
    predicted targets explain, in [0, 1)).
    """
    j, z = len(predicted), measurements.shape[0]
    p_d = np.broadcast_to(np.asarray(detection_probability, dtype=float), (j,))
    missed = predicted.with_weights((1.0 - p_d) * predicted.weights)
    if z == 0 or j == 0:
        return missed, np.zeros(z)
    # the covariances depend on z only through its Psi: computed once per distinct Psi (U of
    # them; clutter shares one), then taken for every measurement that has it
    rows = np.ascontiguousarray(meas_cov.reshape(z, 16), dtype=float).view(np.dtype((np.void, 128)))
    _, first, of_z = np.unique(rows.ravel(), return_index=True, return_inverse=True)
    u, psi_u = first.size, meas_cov[first]
    jac_j = measurement_jacobian(predicted.means, bs_position)  # (J, 4, n)
    jac = np.broadcast_to(jac_j[:, None], (j, u, *jac_j.shape[1:]))
    covs = np.broadcast_to(predicted.covs[:, None], (j, u, *predicted.covs.shape[1:]))
    psi = np.broadcast_to(psi_u[None], (j, *psi_u.shape))
    innov_cov = innovation_covariance(jac, covs @ np.swapaxes(jac, -1, -2), psi)  # (J, U, 4, 4)
    of_z = of_z.ravel()
    residual = wrap_angles(measurements[None] - measure(predicted.means, bs_position)[:, None])
    log_q = gaussian_log_likelihood(residual, innov_cov, of_z)  # (J, Z)
    with np.errstate(divide="ignore"):  # p_D w = 0
        log_detected = np.log(p_d * predicted.weights)
    weights = detection_weights(log_detected, log_q, clutter_density)  # (J, Z)
    post_covs, gain = covariance_update(covs, jac, psi)  # (J, U, n, n), (J, U, n, 4)
    zs, js = np.nonzero(np.greater_equal(weights.T, prune_threshold))  # measurement-major
    us = of_z[zs]
    post_means = predicted.means[js] + np.einsum("kia,ka->ki", gain[js, us], residual[js, zs])
    detected = GaussianMixture(weights[js, zs], post_means, post_covs[js, us],
                               predicted.labels[js])  # fmt: skip
    return GaussianMixture.concatenate(detected, missed), weights.sum(axis=0)
