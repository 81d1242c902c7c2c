"""Sensing and communication SINRs (eqs. BSSensingSINR, UAVSensingSINR, UAVCommSINR).

Beam order is SPEC.md's, for K targets: columns [w_1, ..., w_N, w_t1, ..., w_tK], the UAV
beams first, then one beam per target (K = 1: the paper's [w_1..w_N, w_0]). All powers in W,
SINRs linear. ``gt`` = a_{t_k}^H W per target, shape (B, K, N+K); ``gu`` = a_{u_n}^H W, shape
(B, N, N+K).

With K targets (beyond the paper; the association of echoes to targets is known, as in the
ISAC literature): target k's sensing signal is its own beam's echo off it, and its
interference every other beam's echo off it (the UAV beams, as the paper has it, and the
other targets' beams). A UAV's communication interference counts every target's echo of
every beam, and with ``count_target_leakage`` the direct leakage of every target beam.

Where the association is not known (``tracker: gm-phd``: the beam of target slot k need not
be on target k), ``own`` gives each target's signal beam instead: ``strongest_beam``, the
target beam that illuminates it most; its echo is the signal and every other beam's echo
interference, as above.
"""

from __future__ import annotations

import numpy as np


def strongest_beam(gt: np.ndarray, n_uavs: int) -> np.ndarray:
    """Each point's most illuminating target beam, (B, P) in 0..K-1, from gt (B, P, N+K)."""
    return np.argmax(np.abs(gt[..., n_uavs:]), axis=-1)


def _own_beam_share(
    echo: np.ndarray, n_uavs: int, own: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(signal, interference) of echo powers (B, K, R, N+K) at R receivers: target k's own
    beam N + k (``own`` (B, K): N + own[b, k] instead), and the sum over every other beam.
    Returns two (B, K, R) arrays.

    The UAV beams' share is summed first, as in the single-target form, so that K = 1 adds
    the same numbers in the same order as before targets were a list."""
    k = echo.shape[1]
    if own is not None:
        targets = echo[..., n_uavs:]
        pick = np.broadcast_to(own[:, :, None, None], (*targets.shape[:-1], 1))
        signal = np.take_along_axis(targets, pick, axis=-1)[..., 0]
        return signal, echo[..., :n_uavs].sum(axis=-1) + targets.sum(axis=-1) - signal
    signal = np.stack([echo[:, j, :, n_uavs + j] for j in range(k)], axis=1)
    interference = echo[..., :n_uavs].sum(axis=-1)
    if k > 1:
        others = ~np.eye(k, dtype=bool)[:, None, :]  # (K, 1, K): target beams j != k
        interference = interference + np.where(others, echo[..., n_uavs:], 0.0).sum(axis=-1)
    return signal, interference


def bs_sensing_sinr(
    beta_bs: np.ndarray, gt: np.ndarray, rcs: float, interference_w: float, noise_w: float,
    n_uavs: int | None = None, own: np.ndarray | None = None,
) -> np.ndarray:  # fmt: skip
    """Eq. BSSensingSINR per target (or point). beta_bs: (B, K) complex; gt: (B, K, N+K'),
    n_uavs N (None: N+K' - K, K' = K). Returns (B, K).

    Signal: target k's beam's echo (``own`` (B, K): that target beam's); interference:
    every other beam's echo off target k.
    """
    n = gt.shape[-1] - gt.shape[1] if n_uavs is None else n_uavs
    echo = np.abs(rcs * beta_bs[:, :, None] * gt) ** 2
    signal, interference = _own_beam_share(echo[:, :, None, :], n, own)
    return (signal / (interference + interference_w + noise_w))[:, :, 0]


def uav_sensing_sinr(
    beta_un: np.ndarray, gt: np.ndarray, rcs: float, interference_w: float, noise_w: float,
    own: np.ndarray | None = None,
) -> np.ndarray:  # fmt: skip
    """Eq. UAVSensingSINR per target (or point) and UAV. beta_un: (B, K, N) complex; gt:
    (B, K, N+K'); ``own`` as in ``bs_sensing_sinr``. Returns (B, K, N)."""
    n = beta_un.shape[-1]
    echo = np.abs(rcs * beta_un[:, :, :, None] * gt[:, :, None, :]) ** 2
    signal, interference = _own_beam_share(echo, n, own)
    return signal / (interference + interference_w + noise_w)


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

    beta_c: (B, N) BS-UAV gains; gu: (B, N, N+K); beta_un: (B, K, N) BS-target-UAV gains;
    gt: (B, K, N+K); beta_echo: (B, N, N) echo gains [b, n, i] off UAV i at UAV n (zero
    diagonal). The direct interference runs over the other UAV beams k != n (plus the target
    beams' leakage when ``count_target_leakage``); the targets' and UAVs' echoes over all
    N+K beams.
    """
    n = beta_c.shape[1]
    direct = np.abs(beta_c[:, :, None] * gu) ** 2  # (B, N, N+K)
    signal = np.einsum("bnn->bn", direct[:, :, :n])
    leak = direct[:, :, :n].sum(axis=-1) - signal
    if count_target_leakage:
        leak = leak + direct[:, :, n:].sum(axis=-1)
    echoes = [
        np.abs(rcs_target * beta_un[:, k]) ** 2 * (np.abs(gt[:, k]) ** 2).sum(axis=-1)[:, None]
        for k in range(gt.shape[1])
    ]
    target_echo = sum(echoes[1:], echoes[0])
    beam_power_at_uav = (np.abs(gu) ** 2).sum(axis=-1)  # (B, N): sum_k |a_{u_i}^H w_k|^2
    uav_echo = np.einsum("bni,bi->bn", np.abs(rcs_uav * beta_echo) ** 2, beam_power_at_uav)
    return signal / (leak + target_echo + uav_echo + noise_w)
