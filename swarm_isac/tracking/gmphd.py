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

The gate. With clutter (kappa > 0) a pair (j, z) whose term p_D,j w_j q_j(z) is below GATE
kappa weighs less than GATE (its denominator is at least kappa) and moves every other
weight of z by less than GATE of itself: it is neither formed nor counted. The bound comes
before the likelihood, from the range residual alone: r^T S^-1 r >= r_d^2 / S_dd (S's range
marginal), so log p_D w q <= log p_D w - (r_d^2 / S_dd + log det 2 pi S) / 2, taken with
each component's largest S_dd and smallest det S over its measurements' Psi. On
``intruders`` at clutter rate 10 about 1 pair in 18 passes it. With ``prune_threshold`` 0
or no clutter nothing is gated.

A mixture is one environment's (``mixture``'s note); the update is vectorised over
components and measurements, and over environments too (``phd_update_all``: blocks of
environments padded to their largest J and Z, (G, J, Z) for the gate, then the pairs that
pass it). The Gaussian likelihoods are taken in the log domain (the range variance of the
CRB-derived Psi is ~1e-9 m^2; densities overflow and underflow).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from swarm_isac.tracking.ekf import covariance_update, innovation_covariance, predict_covariance
from swarm_isac.tracking.measurement import measure, measurement_jacobian, wrap_angles
from swarm_isac.tracking.mixture import GaussianMixture

LOG_2PI = float(np.log(2.0 * np.pi))
UPDATE_BLOCK = 32  # phd_update_all: environments padded and updated together
GATE = 1e-15  # a pair that cannot weigh this (times kappa) is dropped (module docstring)
PAD_OFFSET_M = np.array([50.0, 0.0, 50.0])  # a padded component's mean, off the BS and its axis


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


def _log_density(quadratic: np.ndarray, logdet: np.ndarray, m: int) -> np.ndarray:
    """log N(r; 0, S) = -(r^T S^-1 r + log det S + m log 2 pi) / 2 from r^T S^-1 r and
    log det S (any matching shapes) of an m-dimensional Gaussian."""
    return -0.5 * (quadratic + logdet + m * LOG_2PI)


def gaussian_log_likelihood(residual: np.ndarray, innov_cov: np.ndarray) -> np.ndarray:
    """log q = log N(r; 0, S) = -(r^T S^-1 r + log det(2 pi S)) / 2 of residuals r (..., m)
    with covariances S (..., m, m), in Proposition 2's q_k(z). Returns (...)."""
    solved = np.linalg.solve(innov_cov, residual[..., None])[..., 0]
    _, logdet = np.linalg.slogdet(innov_cov)
    return _log_density(np.einsum("...i,...i->...", residual, solved), logdet, residual.shape[-1])


def detection_weights(
    numerators: np.ndarray, starts: np.ndarray, log_kappa: float
) -> tuple[np.ndarray, np.ndarray]:
    """Proposition 2's updated weights, w_j(z) = p_D,j w_j q_j(z) / (kappa(z) +
    sum_l p_D,l w_l q_l(z)), in the log domain, for pairs (P,) grouped by measurement:
    numerators (P,) log p_D,j w_j q_j(z), the pairs of one measurement consecutive from each
    of ``starts`` (Q,) on; log_kappa: log kappa, the clutter density uniform over the
    measurement space (1 / (m rad^2 m/s)), -inf without clutter. Returns (the weights (P,),
    each measurement's sum of them (Q,))."""
    # kappa + sum_l p_D,l w_l q_l(z), scaled by the largest term of each measurement
    shift = np.maximum(np.maximum.reduceat(numerators, starts), log_kappa)  # (Q,)
    column = np.repeat(np.arange(starts.size), np.diff(np.r_[starts, numerators.size]))
    with np.errstate(invalid="ignore"):  # -inf - -inf: nothing explains z and kappa = 0
        terms = np.exp(numerators - shift[column])
        weights = terms / (np.exp(log_kappa - shift) + np.add.reduceat(terms, starts))[column]
    weights = np.nan_to_num(weights, nan=0.0)
    return weights, np.add.reduceat(weights, starts)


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
    is explained.sum() less the formed detected components'), nor one that the gate drops
    (module docstring). Returns (the posterior, with ``prune_threshold`` 0 J (Z + 1)
    components, less the pairs of components with p_D w = 0: for z_0 components 0..J-1,
    z_1 ..., then the missed; and ``explained`` (Z,), sum_j w_j(z): the share of each
    measurement that the predicted targets explain, in [0, 1)). ``phd_update_all`` of one
    environment.
    """
    return phd_update_all([predicted], [measurements], [meas_cov], bs_position,
                          [detection_probability], clutter_density, prune_threshold)[0]  # fmt: skip


def phd_update_all(
    predicted: list[GaussianMixture],
    measurements: list[np.ndarray],
    meas_cov: list[np.ndarray],
    bs_position: np.ndarray,
    detection_probability: list[float | np.ndarray],
    clutter_density: float,
    prune_threshold: float = 0.0,
) -> list[tuple[GaussianMixture, np.ndarray]]:
    """``phd_update`` of each of B environments (its predicted mixture, measurement set,
    Psi and p_D), blocks of ``UPDATE_BLOCK`` of them at once: components and measurements
    padded to the block's largest J and Z (the padding forms nothing)."""
    out: list[tuple[GaussianMixture, np.ndarray] | None] = [None] * len(predicted)
    busy = []
    for env, (mx, z) in enumerate(zip(predicted, measurements, strict=True)):
        p_d = np.broadcast_to(np.asarray(detection_probability[env], dtype=float), (len(mx),))
        if len(mx) == 0 or z.shape[0] == 0:
            out[env] = mx.with_weights((1.0 - p_d) * mx.weights), np.zeros(z.shape[0])
        else:
            busy.append((env, p_d))
    for start in range(0, len(busy), UPDATE_BLOCK):
        block = busy[start : start + UPDATE_BLOCK]
        envs = [env for env, _ in block]
        results = _update_block([predicted[e] for e in envs], [measurements[e] for e in envs],
                                [meas_cov[e] for e in envs], bs_position,
                                [p_d for _, p_d in block], clutter_density,
                                prune_threshold)  # fmt: skip
        for env, result in zip(envs, results, strict=True):
            out[env] = result
    return out  # type: ignore[return-value]


class _Padded(NamedTuple):
    """G environments' components and measurements padded together (``_pad``): means
    (G, J, n) m, m/s; covs (G, J, n, n); log_detected (G, J) log p_D w (-inf where padded);
    comp (G, J) bool, the real components; meas (G, Z, 4) and real_z (G, Z) bool, the real
    measurements; psi (G, U, 4, 4), each environment's distinct Psi (identity where padded),
    and of_z (G, Z) int, which one each measurement has."""

    means: np.ndarray
    covs: np.ndarray
    log_detected: np.ndarray
    comp: np.ndarray
    meas: np.ndarray
    real_z: np.ndarray
    psi: np.ndarray
    of_z: np.ndarray


def _pad(
    predicted: list[GaussianMixture], measurements: list[np.ndarray], meas_cov: list[np.ndarray],
    bs_position: np.ndarray, p_d: list[np.ndarray],
) -> _Padded:  # fmt: skip
    """``_Padded`` of G environments, each with J_g >= 1 components and Z_g >= 1 measurements.
    The covariances depend on z only through its Psi, so they are computed once per distinct
    Psi (U of them per environment; clutter shares one) and taken for every measurement with
    it. A padded component stands off the BS (``PAD_OFFSET_M``), where h is smooth."""
    g = len(predicted)
    sizes = np.array([len(mx) for mx in predicted])
    counts = np.array([z.shape[0] for z in measurements])
    j, z, n = int(sizes.max()), int(counts.max()), predicted[0].means.shape[1]
    means = np.broadcast_to(np.r_[bs_position + PAD_OFFSET_M, np.zeros(n - 3)], (g, j, n)).copy()
    covs = np.broadcast_to(np.eye(n), (g, j, n, n)).copy()
    log_detected = np.full((g, j), -np.inf)
    meas = np.zeros((g, z, 4))
    of_z = np.zeros((g, z), dtype=np.int64)
    distinct = []
    for env, (mx, y, psi, pd) in enumerate(zip(predicted, measurements, meas_cov, p_d,
                                               strict=True)):  # fmt: skip
        means[env, : sizes[env]], covs[env, : sizes[env]] = mx.means, mx.covs
        with np.errstate(divide="ignore"):  # p_D w = 0
            log_detected[env, : sizes[env]] = np.log(pd * mx.weights)
        meas[env, : counts[env]] = y
        rows = np.ascontiguousarray(psi.reshape(-1, 16), dtype=float)
        _, first, of = np.unique(rows.view(np.dtype((np.void, 128))).ravel(), return_index=True,
                                 return_inverse=True)  # fmt: skip
        of_z[env, : counts[env]] = of.ravel()
        distinct.append(psi[first])
    psi_u = np.broadcast_to(np.eye(4), (g, max(d.shape[0] for d in distinct), 4, 4)).copy()
    for env, d in enumerate(distinct):
        psi_u[env, : d.shape[0]] = d
    comp = np.arange(j)[None] < sizes[:, None]
    real_z = np.arange(z)[None] < counts[:, None]
    return _Padded(means, covs, log_detected, comp, meas, real_z, psi_u, of_z)


def _gate(
    block: _Padded, predicted_z: np.ndarray, innov_cov: np.ndarray, logdet: np.ndarray,
    log_kappa: float, prune_threshold: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """The pairs that pass the gate (module docstring): log p_D w q <= log p_D w -
    (r_d^2 / S_dd + log det 2 pi S) / 2 under GATE kappa leaves a pair out. predicted_z
    (G, J, 4) h at each component; innov_cov (G, J, U, 4, 4) and its logdet (G, J, U).
    Returns three (P,) int arrays, environment, measurement and component, ordered by
    environment, then measurement, then component."""
    with np.errstate(divide="ignore"):  # prune_threshold = 0: every pair
        log_gate = np.log(min(prune_threshold, GATE))
    with np.errstate(invalid="ignore"):  # p_D w = 0 and kappa = 0: nothing to form
        ceiling = block.log_detected + _log_density(0.0, logdet.min(axis=2), 4)  # at r = 0
        room = ceiling - log_kappa - log_gate  # (G, J)
        reach = 2.0 * innov_cov[..., 0, 0].max(axis=2) * room  # (G, J): the largest r_d^2 (m^2)
        gap = block.meas[:, None, :, 0] - predicted_z[:, :, None, 0]  # (G, J, Z) m
        passed = (gap * gap < reach[:, :, None]) & block.comp[:, :, None] & block.real_z[:, None]
    return np.nonzero(np.swapaxes(passed, 1, 2))


def _update_block(
    predicted: list[GaussianMixture], measurements: list[np.ndarray], meas_cov: list[np.ndarray],
    bs_position: np.ndarray, p_d: list[np.ndarray], clutter_density: float,
    prune_threshold: float,
) -> list[tuple[GaussianMixture, np.ndarray]]:  # fmt: skip
    """``phd_update_all`` of G environments, each with J_g >= 1 components and Z_g >= 1
    measurements, padded together (``_pad``): the gate's pairs (``_gate``), their
    likelihoods and weights, and the Kalman update of those the pruning keeps."""
    block = _pad(predicted, measurements, meas_cov, bs_position, p_d)
    g, j, n = block.means.shape
    z, u = block.meas.shape[1], block.psi.shape[1]
    jac = np.broadcast_to(measurement_jacobian(block.means, bs_position)[:, :, None],
                          (g, j, u, 4, n))  # fmt: skip
    cov_u = np.broadcast_to(block.covs[:, :, None], (g, j, u, n, n))
    psi = np.broadcast_to(block.psi[:, None], (g, j, u, 4, 4))
    innov_cov = innovation_covariance(jac, cov_u @ np.swapaxes(jac, -1, -2), psi)  # (G, J, U, 4, 4)
    inverse, (_, logdet) = np.linalg.inv(innov_cov), np.linalg.slogdet(innov_cov)
    predicted_z = measure(block.means, bs_position)  # (G, J, 4)
    with np.errstate(divide="ignore"):  # kappa = 0: no clutter, no gate
        log_kappa = np.log(clutter_density)
    gs, zs, js = _gate(block, predicted_z, innov_cov, logdet, log_kappa, prune_threshold)
    us = block.of_z[gs, zs]
    residual = wrap_angles(block.meas[gs, zs] - predicted_z[gs, js])  # (P, 4)
    solved = (residual[:, None, :] @ inverse[gs, js, us])[:, 0]  # S^-1 r (S^-1 is symmetric)
    log_q = _log_density(np.einsum("pa,pa->p", solved, residual), logdet[gs, js, us], 4)
    column = gs * z + zs  # (P,) the pair's measurement, pairs of one measurement consecutive
    starts = np.flatnonzero(np.r_[True, column[1:] != column[:-1]]) if gs.size else column
    weights, sums = detection_weights(block.log_detected[gs, js] + log_q, starts, log_kappa)
    explained = np.zeros(g * z)
    explained[column[starts]] = sums
    explained = explained.reshape(g, z)
    formed = weights >= prune_threshold
    gs, js, us, residual = gs[formed], js[formed], us[formed], residual[formed]
    # the Kalman update of each (component, Psi) that a formed pair has, once
    _, first, which = np.unique((gs * j + js) * u + us, return_index=True, return_inverse=True)
    at = gs[first], js[first], us[first]
    post_covs, gain = covariance_update(cov_u[at], jac[at], psi[at])  # (P, n, n), (P, n, 4)
    post_means = block.means[gs, js] + np.einsum("kia,ka->ki", gain[which], residual)
    post_weights, post_p = weights[formed], post_covs[which]
    ends = np.cumsum(np.bincount(gs, minlength=g))
    out = []
    for env, mx in enumerate(predicted):
        rows = slice(ends[env - 1] if env else 0, ends[env])
        detected = GaussianMixture(post_weights[rows], post_means[rows], post_p[rows],
                                   mx.labels[js[rows]])  # fmt: skip
        missed = mx.with_weights((1.0 - p_d[env]) * mx.weights)
        count = measurements[env].shape[0]
        out.append((GaussianMixture.concatenate(detected, missed), explained[env, :count]))
    return out
