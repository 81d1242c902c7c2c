"""Observation and global-state vectors (eqs. Observation and State), normalised for networks.

Each entry is scaled to order one: SINRs in dB / 10 (floored at -50 dB, the value before the
first slot is 0 linear), positions relative to the BS in units of 100 m, velocities in units
of 5 m/s, rho as log10. Every agent observes the same vector (the paper: the communication
state is observed by every agent, the sensing state comes from the EKF).
"""

from __future__ import annotations

import numpy as np

from swarm_isac.config import linear_to_db
from swarm_isac.env.core import Observation

SINR_FLOOR_DB = -50.0
SINR_SCALE_DB = 10.0
POSITION_SCALE_M = 100.0
VELOCITY_SCALE_MPS = 5.0
FEATURE_BOUND = 10.0


def observation_dim(n_uavs: int) -> int:
    """Length of the observation vector: N SINRs, 3N positions, rho, 6 target entries."""
    return 4 * n_uavs + 7


def state_dim(n_uavs: int) -> int:
    """Length of the global state vector: the observation's entries plus slot / T."""
    return observation_dim(n_uavs) + 1


def _features(
    comm_sinr: np.ndarray,
    uav_positions: np.ndarray,
    rho: np.ndarray,
    target: np.ndarray,
    bs_position: np.ndarray,
) -> np.ndarray:
    """[SINR dB / 10 (N), (u - bs) / 100 m (3N), log10 rho, (xi - bs) / 100 m, v / 5 m/s].

    comm_sinr: (B, N) linear; uav_positions: (B, N, 3) m; rho: (B,); target: (B, 6).
    Returns (B, 4N + 7) float32, clipped to +-10.
    """
    b = comm_sinr.shape[0]
    sinr_db = np.maximum(linear_to_db(np.maximum(comm_sinr, 1e-30)), SINR_FLOOR_DB)
    parts = [
        sinr_db / SINR_SCALE_DB,
        ((uav_positions - bs_position) / POSITION_SCALE_M).reshape(b, -1),
        np.log10(np.maximum(rho, 1e-30))[:, None],
        (target[:, :3] - bs_position) / POSITION_SCALE_M,
        target[:, 3:] / VELOCITY_SCALE_MPS,
    ]
    out = np.concatenate(parts, axis=1)
    return np.clip(out, -FEATURE_BOUND, FEATURE_BOUND).astype(np.float32)


def observation_vector(obs: Observation, bs_position: np.ndarray) -> np.ndarray:
    """Eq. Observation o_t = {SINR^c, u_t, rho_t, zeta_hat_t} with the EKF's predicted state.

    Returns (B, 4N + 7) float32.
    """
    return _features(
        obs.comm_sinr, obs.uav_positions, obs.rho, obs.target_estimate, bs_position
    )


def state_vector(obs: Observation, truth: np.ndarray, bs_position: np.ndarray, slots: int):
    """Eq. State s_t = {SINR^c, u_t, rho_t, zeta_t} with the true target state (B, 6), plus
    the time left as (slot - 1) / T (the horizon is finite). Returns (B, 4N + 8) float32."""
    feats = _features(obs.comm_sinr, obs.uav_positions, obs.rho, truth, bs_position)
    progress = np.full((feats.shape[0], 1), (obs.slot - 1) / slots, dtype=np.float32)
    return np.concatenate([feats, progress], axis=1)
