"""Birth intensities of the GM-PHD filter (Vo & Ma 2006's gamma_k, a Gaussian mixture): where
targets that the filter does not yet hold may appear. Two models, used alone or together:

- ``edge_birth``: fixed components on a horizontal ring at the surveillance region's edge,
  flying inward (targets that enter the region);
- ``measurement_birth``: driven by the measurements (Ristic, Clark, Vo and Vo, "Adaptive
  target birth intensity for PHD and CPHD filters", IEEE Trans. AES 48(2), 2012): one
  component at the inverse measurement of each of the last slot's measurements
  (``measurement.state_from_measurement``), weighted by the share of it that the tracked
  targets did not explain, so that a tracked target's echo does not also start a birth.
  The tracker predicts these one slot (F, Q, no p_S) into the slot they join.
Birth components come ``UNLABELLED``; the tracker labels them as they join.
"""

from __future__ import annotations

import numpy as np

from swarm_isac.tracking.measurement import state_from_measurement
from swarm_isac.tracking.mixture import UNLABELLED, GaussianMixture


def _unlabelled(weights: np.ndarray, means: np.ndarray, covs: np.ndarray) -> GaussianMixture:
    return GaussianMixture(weights, means, covs, np.full(weights.shape[0], UNLABELLED))


def edge_birth(
    centre_m: np.ndarray,
    radius_m: float,
    altitude_m: float,
    count: int,
    speed_mps: float,
    weight: float,
    position_sigma_m: float,
    velocity_sigma_mps: float,
) -> GaussianMixture:
    """``count`` components evenly spaced on the circle of ``radius_m`` about ``centre_m``
    (3,) at height ``altitude_m`` (m, z of the state), each moving at ``speed_mps`` towards
    the centre, with ``weight`` (expected births per slot each) and covariance
    diag(position_sigma_m^2 I_3, velocity_sigma_mps^2 I_3). Returns ``count`` components
    of dimension 6."""
    bearing = 2.0 * np.pi * np.arange(count) / count
    outward = np.stack([np.cos(bearing), np.sin(bearing), np.zeros(count)], axis=-1)
    position = np.asarray(centre_m, float)[:2] + radius_m * outward[:, :2]
    means = np.concatenate(
        [position, np.full((count, 1), altitude_m), -speed_mps * outward], axis=-1
    )
    sigmas = np.r_[np.full(3, position_sigma_m), np.full(3, velocity_sigma_mps)]
    covs = np.broadcast_to(np.diag(sigmas**2), (count, 6, 6)).copy()
    return _unlabelled(np.full(count, weight), means, covs)


def measurement_birth(
    measurements: np.ndarray,
    meas_cov: np.ndarray,
    bs_position: np.ndarray,
    weight: float,
    transverse_velocity_var: float,
    explained: np.ndarray | None = None,
) -> GaussianMixture:
    """One component per measurement (Z, 4) [d, theta, varphi, v] with its Psi (Z, 4, 4):
    the inverse measurement (``state_from_measurement``: position and radial velocity from
    z, the two transverse velocity components 0 with ``transverse_velocity_var`` m^2/s^2),
    weight ``weight`` (1 - explained_z), ``explained`` (Z,) the update's share of z that the
    predicted targets explained (``gmphd.phd_update``; None: 0). Returns Z components of
    dimension 6, at the measurements' slot."""
    if measurements.shape[0] == 0:
        return GaussianMixture.empty(6)
    means, covs = state_from_measurement(
        measurements, meas_cov, bs_position, transverse_velocity_var
    )
    unexplained = 1.0 if explained is None else 1.0 - np.clip(explained, 0.0, 1.0)
    weights = weight * np.broadcast_to(unexplained, (measurements.shape[0],))
    return _unlabelled(np.array(weights, dtype=float), means, covs)
