"""Observation and global-state vectors (eqs. Observation and State), normalised for networks.

Each entry is scaled to order one: SINRs in dB / 10 (floored at -50 dB, the value before the
first slot is 0 linear), positions relative to the BS in units of 100 m, velocities in units
of 5 m/s, rho as log10. Every agent observes the same vector (the paper: the communication
state is observed by every agent, the sensing state comes from the EKF).

``observation="geometry"`` (beyond the paper, for the residual methods) appends what the
beams and the trajectories need in the array's own terms: the direction cosines (psi, phi)
of each UAV and of the target as the BS array sees them, and each UAV's offset to the target
in units of 100 m.

``observation="search"`` (targets to find, ``tracker: gm-phd``) appends to the geometry
features what the filter knows beyond its confirmed tracks: which target slots hold one
(1, else 0) and the K heaviest unconfirmed components (``Observation.cues``), each one's
position relative to the BS in units of 100 m and its weight. Told every target (ekf, imm),
every slot is tracked and the cues are zero.

K targets: each target's position and velocity in turn, then (K > 1) each target's log10
trace(PCRB); the geometry features have every target's direction cosines and every UAV's
offset to every target. K = 1 is the single-target vector, entry for entry.
"""

from __future__ import annotations

import numpy as np

from swarm_isac.config import linear_to_db
from swarm_isac.config.training import ObservationKind
from swarm_isac.env.core import Observation
from swarm_isac.isac.array import direction_cosines

GEOMETRY_KINDS = ("geometry", "search")  # the kinds with ``geometry_features``

SINR_FLOOR_DB = -50.0
SINR_SCALE_DB = 10.0
POSITION_SCALE_M = 100.0
VELOCITY_SCALE_MPS = 5.0
FEATURE_BOUND = 10.0


def observation_dim(n_uavs: int, kind: ObservationKind = "paper", n_targets: int = 1) -> int:
    """Length of the observation vector: N SINRs, 3N positions, rho, 6 entries per target
    (and K per-target rho when K > 1); with ``geometry`` and ``search`` also 2 (N+K)
    direction cosines and 3NK UAV-to-target offsets; with ``search`` also 5K (K tracked
    flags, K cues' positions and weights)."""
    n, k = n_uavs, n_targets
    size = 4 * n + 1 + 6 * k + (k if k > 1 else 0)
    geometry = 2 * (n + k) + 3 * n * k if kind in GEOMETRY_KINDS else 0
    return size + geometry + (5 * k if kind == "search" else 0)


def state_dim(n_uavs: int, kind: ObservationKind = "paper", n_targets: int = 1) -> int:
    """Length of the global state vector: the observation's entries plus slot / T."""
    return observation_dim(n_uavs, kind, n_targets) + 1


def geometry_features(
    uav_positions: np.ndarray, targets: np.ndarray, bs_position: np.ndarray
) -> np.ndarray:
    """[psi, phi of u_1..u_N and t_1..t_K (2 (N+K)), (xi_k - u_n) / 100 m (3NK, n-major)].

    uav_positions: (B, N, 3) m; targets: (B, K, 6) or (B, K, 3). Returns (B, 2(N+K) + 3NK).
    """
    b = uav_positions.shape[0]
    points = np.concatenate([uav_positions, targets[..., :3]], axis=1)
    psi, phi = direction_cosines(points, bs_position)
    offsets = (targets[:, None, :, :3] - uav_positions[:, :, None]) / POSITION_SCALE_M
    return np.concatenate([psi, phi, offsets.reshape(b, -1)], axis=1)


def search_features(obs: Observation, bs_position: np.ndarray) -> np.ndarray:
    """[tracked (K, 1 or 0), the cues' (xi - bs) / 100 m (3K, cue-major), their weights (K)]
    of ``obs`` (module doc). Returns (B, 5K)."""
    b, k = obs.target_estimate.shape[:2]
    tracked = np.ones((b, k)) if obs.target_tracked is None else obs.target_tracked
    if obs.cues is None:
        cues, weights = np.zeros((b, 3 * k)), np.zeros((b, k))
    else:
        weights = obs.cues.weights
        cues = (obs.cues.states[..., :3] - bs_position) / POSITION_SCALE_M
        cues = np.where(weights[..., None] > 0, cues, 0.0).reshape(b, -1)
    return np.concatenate([tracked.astype(float), cues, weights], axis=1)


def _features(
    obs: Observation, targets: np.ndarray, bs_position: np.ndarray, kind: ObservationKind
) -> np.ndarray:
    """[SINR dB / 10 (N), (u - bs) / 100 m (3N), log10 rho, per target (xi - bs) / 100 m and
    v / 5 m/s (6K), log10 rho_k (K, when K > 1)] of ``obs`` with the target states
    ``targets`` (B, K, 6) (its estimates, or the truth), then ``geometry_features`` for
    ``geometry`` and ``search``, then ``search_features`` ((B, 5K)) for ``search``.
    Returns (B, observation_dim(N, kind, K)) float32, clipped to +-10.
    """
    uav_positions = obs.uav_positions
    b, k = targets.shape[:2]
    sinr_db = np.maximum(linear_to_db(np.maximum(obs.comm_sinr, 1e-30)), SINR_FLOOR_DB)
    scaled = np.concatenate(
        [
            (targets[..., :3] - bs_position) / POSITION_SCALE_M,
            targets[..., 3:] / VELOCITY_SCALE_MPS,
        ],
        axis=-1,
    )
    parts = [
        sinr_db / SINR_SCALE_DB,
        ((uav_positions - bs_position) / POSITION_SCALE_M).reshape(b, -1),
        np.log10(np.maximum(obs.rho, 1e-30))[:, None],
        scaled.reshape(b, 6 * k),
    ]
    if k > 1:
        parts.append(np.log10(np.maximum(obs.target_rho, 1e-30)))
    if kind in GEOMETRY_KINDS:
        parts.append(geometry_features(uav_positions, targets, bs_position))
    if kind == "search":
        parts.append(search_features(obs, bs_position))
    out = np.concatenate(parts, axis=1)
    return np.clip(out, -FEATURE_BOUND, FEATURE_BOUND).astype(np.float32)


def observation_vector(
    obs: Observation, bs_position: np.ndarray, kind: ObservationKind = "paper"
) -> np.ndarray:
    """Eq. Observation o_t = {SINR^c, u_t, rho_t, zeta_hat_t} with the trackers' predicted
    states. Returns (B, observation_dim(N, kind, K)) float32.
    """
    return _features(obs, obs.target_estimate, bs_position, kind)


def state_vector(
    obs: Observation,
    truth: np.ndarray,
    bs_position: np.ndarray,
    slots: int,
    kind: ObservationKind = "paper",
) -> np.ndarray:
    """Eq. State s_t = {SINR^c, u_t, rho_t, zeta_t} with the true target states (B, K, 6),
    plus the time left as (slot - 1) / T (the horizon is finite). Returns (B, state_dim)
    float32."""
    feats = _features(obs, truth, bs_position, kind)
    progress = np.full((feats.shape[0], 1), (obs.slot - 1) / slots, dtype=np.float32)
    return np.concatenate([feats, progress], axis=1)
