"""The trackers of a batch of targets as the environment core steps them: predict, update,
and start a lost track afresh.

One track per row (B environments times K targets, flattened): the paper's EKF (or the
IEKF, ``ekf_iterations``) or the IMM (``tracker: imm``), each with the zenith guard
(``pole_guard_sigmas``, ``ekf.ekf_update``).

Divergence (``track_reinit``; off by default, the paper has none): a track is lost when
- its normalised innovation squared (``ekf.normalised_innovation_squared``, of the slot's
  measurement against the prediction, 4 degrees of freedom) exceeds ``NIS_BOUND`` for
  ``NIS_SLOTS`` slots in a row. The bound is far beyond chi-square's (chi2_4(1 - 1e-6) =
  33.4) on purpose: a tracker whose covariance is merely too small (the CV EKF in a turn,
  NEES ~120: NIS ~33 for several slots while its error is 0.1 m) has not lost its target,
  and restarting it costs its velocity; three slots over 1000 is a track that has (measured:
  the Singer target at 900 m, the unguarded zenith pass at 40 m and growing); or
- its estimate or covariance is not finite, or its position's standard deviation
  (sqrt of the trace of the position covariance) exceeds the measured range: the track
  then knows less than that the target is within d of the BS (a covariance that blew up
  makes every innovation look small, so the NIS alone misses this case).
A lost track starts again from that slot's measurement (``Tracker.restart``, ``measurement.
state_from_measurement``): position and radial velocity from the measurement and its CRB
Psi where the measurement places the target (not where the lost track predicted it: a beam
steered at a wrong prediction measures the target poorly, and the restart must know it),
the two transverse velocity components 0 with M_0's variance (``m0_scale``), what a
track's start assumes. Where the PCRB is the EKF's own covariance (the paper's reading,
``env.core``) it restarts with it.
"""

from __future__ import annotations

import numpy as np

from swarm_isac.config import SystemConfig
from swarm_isac.tracking.ekf import (
    ekf_update,
    innovation,
    normalised_innovation_squared,
    predict_covariance,
    predict_state,
)
from swarm_isac.tracking.imm import ImmModels, imm_predict, imm_restart, imm_start, imm_update
from swarm_isac.tracking.measurement import state_from_measurement
from swarm_isac.tracking.motion import process_noise, transition_matrix

NIS_BOUND = 1000.0  # a NIS that no filter whose covariance is within 40x of the truth shows
NIS_SLOTS = 3


def lost_tracks(
    nis_run: np.ndarray,
    nis: np.ndarray,
    estimate: np.ndarray,
    covariance: np.ndarray,
    measured_range_m: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The divergence test of one slot (module docstring).

    nis_run: (R,) int, slots in a row so far with NIS over ``NIS_BOUND``; nis: (R,) this
    slot's NIS; estimate (R, 6), covariance (R, 6, 6): the update's result; measured_range_m
    (R,) m. Returns (lost (R,) bool, the new run lengths (R,), 0 where lost).
    """
    run = np.where(nis > NIS_BOUND, nis_run + 1, 0)
    finite = np.isfinite(estimate).all(axis=-1) & np.isfinite(covariance).all(axis=(-2, -1))
    with np.errstate(invalid="ignore"):
        spread_m = np.sqrt(np.trace(covariance[..., :3, :3], axis1=-2, axis2=-1))
        lost = (run >= NIS_SLOTS) | ~finite | ~(spread_m <= measured_range_m)
    return lost, np.where(lost, 0, run)


class Tracker:
    """R = B K tracks started at ``state`` (R, 6) with covariance ``cov`` (R, 6, 6).

    After ``predict``: ``state_pred`` (R, 6), ``cov_pred`` (R, 6, 6); after ``update``:
    ``estimate``, ``covariance`` the same shapes, and ``reinitialised`` (R,) bool."""

    def __init__(self, cfg: SystemConfig, bs_position: np.ndarray, state: np.ndarray,
                 cov: np.ndarray) -> None:  # fmt: skip
        self.cfg, self.bs = cfg, bs_position
        self.f = transition_matrix(cfg.slot_duration_s)
        self.q = process_noise(cfg.slot_duration_s, cfg.process_noise_intensity)
        self.imm = ImmModels.from_config(cfg) if cfg.tracker == "imm" else None
        self.imm_state = None if self.imm is None else imm_start(self.imm, state, cov)
        self.estimate, self.covariance = state, cov
        self.state_pred, self.cov_pred = state, cov
        self.nis_run = np.zeros(state.shape[0], dtype=int)
        self.reinitialised = np.zeros(state.shape[0], dtype=bool)

    def predict(self) -> None:
        """One slot ahead: eqs. MotionStatePrediction and MSEMatrixPrediction (or the IMM's)."""
        if self.imm is not None:
            self.imm_state = imm_predict(self.imm, self.imm_state)
            self.state_pred, self.cov_pred = self.imm_state.combined()
            return
        self.state_pred = predict_state(self.estimate, self.f)
        self.cov_pred = predict_covariance(self.covariance, self.f, self.q)

    def update(self, measurement: np.ndarray, psi: np.ndarray) -> None:
        """The update with y (R, 4) and its Psi (R, 4, 4); with ``track_reinit``,
        ``reinitialised`` marks the tracks found lost (``restart`` starts them again)."""
        cfg, guard = self.cfg, self.cfg.pole_guard_sigmas
        if self.imm is not None:
            self.imm_state, _ = imm_update(
                self.imm_state, measurement, psi, self.bs, cfg.ekf_iterations, guard
            )
            self.estimate, self.covariance = self.imm_state.combined()
        else:
            self.estimate, self.covariance = ekf_update(
                self.state_pred, self.cov_pred, measurement, psi, self.bs, cfg.ekf_iterations,
                guard,
            )  # fmt: skip
        if not cfg.track_reinit:
            return
        nis = normalised_innovation_squared(
            *innovation(self.state_pred, self.cov_pred, measurement, psi, self.bs, guard)
        )
        self.reinitialised, self.nis_run = lost_tracks(
            self.nis_run, nis, self.estimate, self.covariance, measurement[:, 0]
        )

    def restart(self, measurement: np.ndarray, psi: np.ndarray) -> None:
        """Start the ``reinitialised`` tracks again from their measurement y (R, 4) with
        Psi (R, 4, 4), the measurement's CRB where it places the target
        (``measurement.state_from_measurement``)."""
        lost = self.reinitialised
        state, cov = state_from_measurement(
            measurement[lost], psi[lost], self.bs, self.cfg.m0_scale
        )
        self.estimate, self.covariance = self.estimate.copy(), self.covariance.copy()
        self.estimate[lost], self.covariance[lost] = state, cov
        if self.imm is not None:
            self.imm_state = imm_restart(self.imm, self.imm_state, lost, state, cov)
