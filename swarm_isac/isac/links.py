"""One slot of the whole radio model: geometry + beams + fading -> SINRs -> fused CRB.

Batched over B environments and K targets (``targets``; K = 1 is the paper's system): every
UAV senses every target, and each target's CRBs are fused on their own (eq. FusedCRB).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from swarm_isac.config import SystemConfig
from swarm_isac.isac.array import array_gains, point_array_gains, steering_vector
from swarm_isac.isac.channels import (
    bs_sensing_gain,
    comm_gain,
    draw_fading,
    uav_echo_gain,
    uav_sensing_gain,
)
from swarm_isac.isac.crb import fused_crb, sensing_crb
from swarm_isac.isac.sinr import bs_sensing_sinr, comm_sinr, strongest_beam, uav_sensing_sinr


@dataclass(frozen=True)
class Fading:
    """Small-scale fading draws g ~ CN(0,1) of one slot, one per link.

    bs: (B, K) BS-target-BS; uav: (B, K, N) BS-target-UAV; comm: (B, N) BS-UAV;
    echo: (B, N, N) BS-UAV_i-UAV_n.
    """

    bs: np.ndarray
    uav: np.ndarray
    comm: np.ndarray
    echo: np.ndarray

    @classmethod
    def draw(
        cls, rng: np.random.Generator | None, batch: int, n_uavs: int, n_targets: int
    ) -> Fading:
        """Independent CN(0,1) draws; all zeros (line of sight) when ``rng`` is None. K = 1
        draws the numbers it drew before targets were a list, in the same order."""
        b, n, k = batch, n_uavs, n_targets
        return cls(
            draw_fading(rng, (b, k)),
            draw_fading(rng, (b, k, n)),
            draw_fading(rng, (b, n)),
            draw_fading(rng, (b, n, n)),
        )


@dataclass(frozen=True)
class LinkReport:
    """SINRs (linear) and CRBs of one slot, per target k.

    sinr_bs_sensing: (B, K); sinr_uav_sensing: (B, K, N); sinr_comm: (B, N);
    crb_fused: (B, K, 4) = [sigma_d^2 m^2, sigma_theta^2 rad^2, sigma_varphi^2 rad^2,
    sigma_v^2].
    """

    sinr_bs_sensing: np.ndarray
    sinr_uav_sensing: np.ndarray
    sinr_comm: np.ndarray
    crb_fused: np.ndarray


@dataclass(frozen=True)
class LinkGains:
    """Complex channel amplitudes of one slot (eqs. *ChannelGain), batched.

    bs: (B, K) BS-target-BS; uav: (B, K, N) BS-target k-UAV n; comm: (B, N) BS-UAV n;
    echo: (B, N, N) [b, n, i] BS-UAV i-UAV n (zero diagonal); steering: (B, N+K, M) the
    steering vectors of [u_1..u_N, t_1..t_K].
    """

    bs: np.ndarray
    uav: np.ndarray
    comm: np.ndarray
    echo: np.ndarray
    steering: np.ndarray


@dataclass(frozen=True)
class UavLinks:
    """The part of one slot's channels that does not depend on the target, computed once
    when the same slot is evaluated at several target positions (true and predicted).

    comm: (B, N) BS-UAV gains; echo: (B, N, N) BS-UAV i-UAV n gains; steering: (B, N, M)
    the UAVs' steering vectors.
    """

    comm: np.ndarray
    echo: np.ndarray
    steering: np.ndarray


def _sensing_gains(
    cfg: SystemConfig, uav_positions: np.ndarray, target_positions: np.ndarray, fading: Fading
) -> tuple[np.ndarray, np.ndarray]:
    """(bs (B, K), uav (B, K, N)) sensing channel gains of the targets at (B, K, 3) m, UAVs
    (B, N, 3) m."""
    bs = np.asarray(cfg.bs_position_m, dtype=float)
    d_bt = np.linalg.norm(target_positions - bs, axis=-1)
    d_ut = np.linalg.norm(uav_positions[:, None] - target_positions[:, :, None], axis=-1)
    return (
        bs_sensing_gain(d_bt, cfg.beta0_sense, cfg.rician_k, fading.bs),
        uav_sensing_gain(d_bt, d_ut, cfg.beta0_sense, cfg.rician_k, fading.uav),
    )


def _target_gains(
    cfg: SystemConfig, uav_positions: np.ndarray, target_positions: np.ndarray, fading: Fading
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(bs (B, K), uav (B, K, N), steering (B, K, M)) of the targets at (B, K, 3) m, UAVs
    (B, N, 3) m."""
    bs = np.asarray(cfg.bs_position_m, dtype=float)
    steering = steering_vector(target_positions, bs, cfg.mx, cfg.my)
    return (*_sensing_gains(cfg, uav_positions, target_positions, fading), steering)


def uav_links(cfg: SystemConfig, uav_positions: np.ndarray, fading: Fading) -> UavLinks:
    """The target-independent channels of UAVs at (B, N, 3) m."""
    bs = np.asarray(cfg.bs_position_m, dtype=float)
    d_bu = np.linalg.norm(uav_positions - bs, axis=-1)
    d_uu = np.linalg.norm(uav_positions[:, :, None, :] - uav_positions[:, None, :, :], axis=-1)
    return UavLinks(
        comm_gain(d_bu, cfg.beta0_comm, cfg.rician_k, fading.comm),
        uav_echo_gain(d_bu, d_uu, cfg.beta0_sense, cfg.rician_k, fading.echo),
        steering_vector(uav_positions, bs, cfg.mx, cfg.my),
    )


def link_gains(
    cfg: SystemConfig, uav_positions: np.ndarray, target_positions: np.ndarray, fading: Fading
) -> LinkGains:
    """Channel amplitudes and steering vectors for UAVs (B, N, 3) m and targets (B, K, 3) m."""
    uav = uav_links(cfg, uav_positions, fading)
    g_bs, g_uav, a_t = _target_gains(cfg, uav_positions, target_positions, fading)
    return LinkGains(g_bs, g_uav, uav.comm, uav.echo, np.concatenate([uav.steering, a_t], 1))


def evaluate_links(
    cfg: SystemConfig,
    uav_positions: np.ndarray,
    target_positions: np.ndarray,
    beams: np.ndarray,
    fading: Fading,
    shared: UavLinks | None = None,
    association: Literal["known", "unknown"] = "known",
) -> LinkReport:
    """All SINRs and every target's fused CRB for B environments.

    uav_positions: (B, N, 3) m; target_positions: (B, K, 3) m; beams: (B, M, N+K) complex,
    already power-normalised, columns [w_1..w_N, w_t1..w_tK]. shared: ``uav_links`` of these
    positions and fading, when the caller evaluates the same slot at other target positions
    (true and predicted). association: "known", target k's signal is beam t_k's echo (the
    paper's); "unknown", the echo of the target beam that illuminates it most
    (``sinr.strongest_beam``; ``tracker: gm-phd``).
    """
    uav = shared if shared is not None else uav_links(cfg, uav_positions, fading)
    g_bs, g_uav, a_t = _target_gains(cfg, uav_positions, target_positions, fading)
    gains = array_gains(np.concatenate([uav.steering, a_t], axis=1), beams)
    n = uav_positions.shape[1]
    gu, gt = gains[:, :n, :], gains[:, n:, :]
    own = strongest_beam(gt, n) if association == "unknown" else None
    s_bs = bs_sensing_sinr(g_bs, gt, cfg.rcs_target, cfg.bs_interference_w, cfg.noise_w, own=own)
    s_uav = uav_sensing_sinr(
        g_uav, gt, cfg.rcs_target, cfg.uav_interference_w, cfg.noise_w, own=own
    )
    s_comm = comm_sinr(
        uav.comm,
        gu,
        g_uav,
        gt,
        uav.echo,
        cfg.rcs_target,
        cfg.rcs_uav,
        cfg.noise_w,
        cfg.comm_count_target_leakage,
    )
    sinr_all = np.concatenate([s_bs[:, :, None], s_uav], axis=2)  # (B, K, N+1) [BS, u_1..u_N]
    crbs = sensing_crb(sinr_all, cfg.kappas, cfg.bandwidth_hz, cfg.crb_sinr_power)
    return LinkReport(s_bs, s_uav, s_comm, fused_crb(crbs, cfg.weights))


def point_sensing_sinrs(
    cfg: SystemConfig, uav_positions: np.ndarray, points: np.ndarray, beams: np.ndarray
) -> np.ndarray:
    """Each sensor's sensing SINR (linear) of an echo off each of P points (B, P, 3) m, on
    line of sight, under beams (B, M, N+K) (power-normalised): the signal the target beam
    that illuminates the point most (association unknown), the rest interference. UAVs at
    (B, N, 3) m. Returns (B, S, P), sensors [BS, u_1..u_N]. What a tracker that does not
    know the fading expects at a hypothesised target (the GM-PHD's p_D(x))."""
    b, n, p = uav_positions.shape[0], uav_positions.shape[1], points.shape[1]
    los = Fading.draw(None, b, n, p)
    g_bs, g_uav = _sensing_gains(cfg, uav_positions, points, los)
    bs = np.asarray(cfg.bs_position_m, dtype=float)
    gt = point_array_gains(points, bs, beams, cfg.mx, cfg.my)  # (B, P, N+K)
    own = strongest_beam(gt, n)
    s_bs = bs_sensing_sinr(
        g_bs, gt, cfg.rcs_target, cfg.bs_interference_w, cfg.noise_w, n_uavs=n, own=own
    )
    s_uav = uav_sensing_sinr(
        g_uav, gt, cfg.rcs_target, cfg.uav_interference_w, cfg.noise_w, own=own
    )
    return np.concatenate([s_bs[:, None], np.moveaxis(s_uav, 2, 1)], axis=1)
