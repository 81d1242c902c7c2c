"""Sensing and communication SINRs (eqs. BSSensingSINR, UAVSensingSINR, UAVCommSINR).

Beam order is SPEC.md's: columns [w_1, ..., w_N, w_0], the target beam LAST. All powers in W,
SINRs linear. ``gt`` = a_target^H W, shape (B, N+1); ``gu`` = a_{u_n}^H W, shape (B, N, N+1).
"""

from __future__ import annotations

import numpy as np


def bs_sensing_sinr(
    beta_bs: np.ndarray, gt: np.ndarray, rcs: float, interference_w: float, noise_w: float
) -> np.ndarray:
    """Eq. BSSensingSINR. beta_bs: (B,) complex; gt: (B, N+1). Returns (B,).

    Signal: the target beam's echo; interference: the UAV beams' echoes (k = 1..N).
    """
    echo = np.abs(rcs * beta_bs[:, None] * gt) ** 2
    return echo[:, -1] / (echo[:, :-1].sum(axis=1) + interference_w + noise_w)


def uav_sensing_sinr(
    beta_un: np.ndarray, gt: np.ndarray, rcs: float, interference_w: float, noise_w: float
) -> np.ndarray:
    """Eq. UAVSensingSINR. beta_un: (B, N) complex; gt: (B, N+1). Returns (B, N)."""
    echo = np.abs(rcs * beta_un[:, :, None] * gt[:, None, :]) ** 2
    return echo[..., -1] / (echo[..., :-1].sum(axis=-1) + interference_w + noise_w)


def comm_sinr(
    beta_c: np.ndarray,
    gu: np.ndarray,
    beta_un: np.ndarray,
    gt: np.ndarray,
    beta_echo: np.ndarray,
    rcs_target: float,
    rcs_uav: float,
    noise_w: float,
    count_target_leakage: bool = False,
) -> np.ndarray:
    """Eq. UAVCommSINR at every UAV, shape (B, N).

    beta_c: (B, N) BS-UAV gains; gu: (B, N, N+1); beta_un: (B, N) BS-target-UAV gains;
    gt: (B, N+1); beta_echo: (B, N, N) echo gains [b, n, i] off UAV i at UAV n (zero diagonal).
    The direct interference runs over the other UAV beams k != n (plus the target beam's
    leakage when ``count_target_leakage``); the target and UAV echoes over all N+1 beams.
    """
    n = beta_c.shape[1]
    direct = np.abs(beta_c[:, :, None] * gu) ** 2  # (B, N, N+1)
    signal = np.einsum("bnn->bn", direct[:, :, :n])
    leak = direct[:, :, :n].sum(axis=-1) - signal
    if count_target_leakage:
        leak = leak + direct[:, :, -1]
    target_echo = np.abs(rcs_target * beta_un) ** 2 * (np.abs(gt) ** 2).sum(axis=-1)[:, None]
    beam_power_at_uav = (np.abs(gu) ** 2).sum(axis=-1)  # (B, N): sum_k |a_{u_i}^H w_k|^2
    uav_echo = np.einsum("bni,bi->bn", np.abs(rcs_uav * beta_echo) ** 2, beam_power_at_uav)
    return signal / (leak + target_echo + uav_echo + noise_w)
