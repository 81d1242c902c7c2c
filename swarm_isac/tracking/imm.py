"""Batched interacting multiple model (IMM) tracker: constant velocity + coordinated turn.

The option ``tracker: imm`` (``config.motion.ImmConfig``). Both models run on the augmented
state [x, y, z, vx, vy, vz, omega] (m, m/s, rad/s), omega the horizontal turn rate:
- model 0, constant velocity: the paper's F and Phi on the first six, omega held;
- model 1, coordinated turn (``motion.turn_step``), linearised for its covariance, with
  omega a random walk.
Each slot: mix (mixing probabilities from mu and the Markov matrix), predict each model,
combine the predictions with the predicted mode probabilities (what the agents observe and
where Psi is evaluated), EKF-update each model with the one measurement, reweigh the modes by
their Gaussian likelihoods (in the log domain: Psi's range variance is ~1e-9 m^2 and the
likelihoods over- and underflow), combine. Shapes: B environments, R = 2 models.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm_isac.config import SystemConfig
from swarm_isac.tracking.ekf import (
    ekf_update,
    innovation,
    normalised_innovation_squared,
    predict_covariance,
    predict_state,
)
from swarm_isac.tracking.motion import (
    process_noise,
    transition_matrix,
    turn_coefficients,
    turn_step,
)

STATE_DIM = 7
MODELS = ("constant_velocity", "coordinated_turn")


@dataclass(frozen=True)
class ImmModels:
    """The IMM's fixed parts. transition: (R, R) p_ij; initial_probabilities: (R,);
    cv_f: (7, 7); cv_q, ct_q: (7, 7) process noise; omega_sigma0_rps: prior std of omega."""

    dt_s: float
    transition: np.ndarray
    initial_probabilities: np.ndarray
    cv_f: np.ndarray
    cv_q: np.ndarray
    ct_q: np.ndarray
    omega_sigma0_rps: float

    @classmethod
    def from_config(cls, cfg: SystemConfig) -> ImmModels:
        dt, imm = cfg.slot_duration_s, cfg.imm
        q6 = process_noise(dt, cfg.process_noise_intensity)
        cv_f, cv_q = np.eye(STATE_DIM), np.zeros((STATE_DIM, STATE_DIM))
        cv_f[:6, :6], cv_q[:6, :6] = transition_matrix(dt), q6
        ct_q = cv_q.copy()
        ct_q[6, 6] = np.deg2rad(imm.turn_rate_noise_dps) ** 2 * dt
        return cls(
            dt,
            np.asarray(imm.transition_matrix, dtype=float),
            np.asarray(imm.initial_probabilities, dtype=float),
            cv_f,
            cv_q,
            ct_q,
            float(np.deg2rad(imm.initial_turn_rate_sigma_dps)),
        )


@dataclass(frozen=True)
class ImmState:
    """Per-model states x: (B, R, 7), covariances p: (B, R, 7, 7), mode probabilities mu:
    (B, R) (after an update: the posterior; after a prediction: the predicted c-bar)."""

    x: np.ndarray
    p: np.ndarray
    mu: np.ndarray

    def combined(self) -> tuple[np.ndarray, np.ndarray]:
        """The moment-matched mixture of the models over the target state: (B, 6), (B, 6, 6)."""
        x, p = _mixture(self.mu[:, :, None], self.x, self.p)
        return x[:, 0, :6], p[:, 0, :6, :6]


def _mixture(weights: np.ndarray, x: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Gaussian mixtures j of the models i: weights (B, R_i, J), x (B, R_i, n), p (B, R_i, n, n)
    -> means (B, J, n), covariances (B, J, n, n) with the spread of the means."""
    mean = np.einsum("bij,bin->bjn", weights, x)
    dx = x[:, :, None] - mean[:, None]  # (B, R_i, J, n)
    spread = p[:, :, None] + dx[..., :, None] * dx[..., None, :]
    return mean, np.einsum("bij,bijmn->bjmn", weights, spread)


def imm_start(models: ImmModels, state: np.ndarray, cov: np.ndarray) -> ImmState:
    """Both models at the initial estimate ``state`` (B, 6), ``cov`` (B, 6, 6), omega ~ N(0,
    omega_sigma0^2) independent of the rest, mu = the initial probabilities."""
    b, r = state.shape[0], len(MODELS)
    x = np.zeros((b, r, STATE_DIM))
    x[:, :, :6] = state[:, None]
    p = np.zeros((b, r, STATE_DIM, STATE_DIM))
    p[:, :, :6, :6] = cov[:, None]
    p[:, :, 6, 6] = models.omega_sigma0_rps**2
    return ImmState(x, p, np.broadcast_to(models.initial_probabilities, (b, r)).copy())


def turn_jacobian(x: np.ndarray, dt_s: float) -> np.ndarray:
    """d f_CT / d x of the coordinated-turn step on the augmented state x (..., 7): (..., 7, 7)."""
    omega, vx, vy = x[..., 6], x[..., 3], x[..., 4]
    s, c, sin_w, cos_w, d_sin_w, d_cos_w = turn_coefficients(omega, dt_s)
    jac = np.broadcast_to(np.eye(STATE_DIM), (*x.shape[:-1], STATE_DIM, STATE_DIM)).copy()
    jac[..., 0, 3], jac[..., 0, 4] = sin_w, -cos_w
    jac[..., 1, 3], jac[..., 1, 4] = cos_w, sin_w
    jac[..., 2, 5] = dt_s
    jac[..., 3, 3], jac[..., 3, 4], jac[..., 4, 3], jac[..., 4, 4] = c, -s, s, c
    jac[..., 0, 6] = d_sin_w * vx - d_cos_w * vy
    jac[..., 1, 6] = d_cos_w * vx + d_sin_w * vy
    jac[..., 3, 6] = -dt_s * (s * vx + c * vy)
    jac[..., 4, 6] = dt_s * (c * vx - s * vy)
    return jac


def imm_predict(models: ImmModels, post: ImmState) -> ImmState:
    """Mix, then predict each model one slot: the prior of every model and c-bar."""
    cbar = post.mu @ models.transition  # (B, R): P(model j at t | data to t-1)
    # mixing weights P(model i at t-1 | model j at t); a model no history can reach keeps
    # its own state
    reach = cbar[:, None, :] > 0
    mixing = np.where(
        reach,
        models.transition[None] * post.mu[:, :, None] / np.where(reach, cbar[:, None, :], 1.0),
        np.eye(len(MODELS)),
    )  # (B, i, j)
    x0, p0 = _mixture(mixing, post.x, post.p)
    x, p = np.empty_like(x0), np.empty_like(p0)
    cv, ct = 0, 1
    x[:, cv] = predict_state(x0[:, cv], models.cv_f)
    p[:, cv] = predict_covariance(p0[:, cv], models.cv_f, models.cv_q)
    jac = turn_jacobian(x0[:, ct], models.dt_s)
    x[:, ct, :6] = turn_step(x0[:, ct, :6], x0[:, ct, 6], models.dt_s)
    x[:, ct, 6] = x0[:, ct, 6]
    p[:, ct] = jac @ p0[:, ct] @ np.swapaxes(jac, -1, -2) + models.ct_q
    return ImmState(x, p, cbar)


def imm_update(
    prior: ImmState,
    measurement: np.ndarray,
    meas_cov: np.ndarray,
    bs_position: np.ndarray,
    iterations: int = 1,
    pole_guard_sigmas: float = 0.0,
) -> tuple[ImmState, np.ndarray]:
    """EKF-update every model with ``measurement`` (B, 4), Psi ``meas_cov`` (B, 4, 4)
    (``ekf.ekf_update``, iterated when ``iterations`` > 1, direction cosines within
    ``pole_guard_sigmas`` of the zenith), and reweigh the modes by the likelihood of their
    predicted innovations. Returns (the posterior, each model's log-likelihood (B, R))."""
    b, r = prior.mu.shape
    y = np.repeat(measurement, r, axis=0)
    psi = np.repeat(meas_cov, r, axis=0)
    x_prior = prior.x.reshape(b * r, STATE_DIM)
    p_prior = prior.p.reshape(b * r, STATE_DIM, STATE_DIM)
    x, p = ekf_update(x_prior, p_prior, y, psi, bs_position, iterations, pole_guard_sigmas)
    residual, innov = innovation(x_prior, p_prior, y, psi, bs_position, pole_guard_sigmas)
    _, logdet = np.linalg.slogdet(2.0 * np.pi * innov)
    maha = normalised_innovation_squared(residual, innov)
    loglik = (-0.5 * (maha + logdet)).reshape(b, r)
    log_mu = np.log(np.maximum(prior.mu, 1e-300)) + loglik
    mu = np.exp(log_mu - log_mu.max(axis=1, keepdims=True))
    post = ImmState(
        x.reshape(b, r, STATE_DIM),
        p.reshape(b, r, STATE_DIM, STATE_DIM),
        mu / mu.sum(axis=1, keepdims=True),
    )
    return post, loglik


def imm_restart(
    models: ImmModels, post: ImmState, rows: np.ndarray, state: np.ndarray, cov: np.ndarray
) -> ImmState:
    """``post`` with the environments ``rows`` (B,) bool started afresh (``imm_start``) at
    ``state`` (R_new, 6), ``cov`` (R_new, 6, 6), one per True row."""
    fresh = imm_start(models, state, cov)
    x, p, mu = post.x.copy(), post.p.copy(), post.mu.copy()
    x[rows], p[rows], mu[rows] = fresh.x, fresh.p, fresh.mu
    return ImmState(x, p, mu)
