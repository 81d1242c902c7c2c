"""Model-based baselines that need no training: UAVs hover, beams from the LoS model.

``hover-mrt``: maximum-ratio beams a/sqrt(M) toward each UAV and the predicted target.
``hover-zf``: zero-forcing communication beams that null the predicted target and the other
UAVs; the target beam stays maximum-ratio.
Both give each UAV the least power that meets gamma_min plus ``margin_db`` on the
line-of-sight channel (a linear power-control system, solved exactly), the rest to the
target beam. Where that is infeasible the power is split evenly over all N+1 beams.
The default margin, 10 dB, covers the Rician (K = 10) fades of the paper's channel: on the
paper scenario it leaves ~0.1 % of UAV-slots under gamma_min for ~0.4 % more trace(PCRB)
than a 0 dB margin (which leaves ~50 %), because the communication beams need little power.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from swarm_isac.config import SystemConfig, db_to_linear
from swarm_isac.env.core import Action, Observation
from swarm_isac.isac import Fading, LinkGains, array_gains, link_gains
from swarm_isac.isac.channels import draw_fading


def beam_directions(steering: np.ndarray, kind: Literal["mrt", "zf"]) -> np.ndarray:
    """Unit-norm beam columns [d_1..d_N, d_0], shape (B, M, N+1).

    steering: (B, N+1, M) for [u_1..u_N, target]. MRT: d = a / ||a||. ZF: the UAV columns of
    A (A^H A)^+ with A = [a_1..a_N, a_t] (each orthogonal to every other steering vector),
    normalised; the target column stays MRT.
    """
    a = np.swapaxes(steering, -1, -2)  # (B, M, N+1)
    mrt = a / np.linalg.norm(a, axis=-2, keepdims=True)
    if kind == "mrt":
        return mrt
    zf = np.linalg.pinv(np.swapaxes(a.conj(), -1, -2))  # (B, M, N+1) = A (A^H A)^-1
    zf = zf / np.maximum(np.linalg.norm(zf, axis=-2, keepdims=True), 1e-30)
    return np.concatenate([zf[..., :-1], mrt[..., -1:]], axis=-1)


def min_power_allocation(
    cfg: SystemConfig, ch: LinkGains, directions: np.ndarray, sinr_target: float
) -> np.ndarray:
    """Per-beam powers p (B, N+1) in W, sum P: each UAV's SINR (eq. UAVCommSINR on the given
    channel) exactly ``sinr_target``, the remainder on the target beam.

    Solves A p_uav = rhs with A_nk = c_nn delta_nk - G (c~_nk + e_nk - e_n0),
    rhs_n = G (sigma_0^2 + P e_n0), where c are the direct-path powers per unit beam power,
    e the echo powers and p_0 = P - sum p_n.
    """
    n = cfg.n_uavs
    gains = np.abs(array_gains(ch.steering, directions)) ** 2
    gu, gt = gains[:, :n, :], gains[:, n, :]  # (B, N, N+1), (B, N+1)
    direct = np.abs(ch.comm[:, :, None]) ** 2 * gu
    echo = np.abs(cfg.rcs_target * ch.uav[:, :, None]) ** 2 * gt[:, None, :] + np.einsum(
        "bni,bik->bnk", np.abs(cfg.rcs_uav * ch.echo) ** 2, gu
    )
    eye = np.eye(n, dtype=bool)
    cross = np.where(eye, 0.0, direct[:, :, :n])
    e0 = echo[:, :, n] + (direct[:, :, n] if cfg.comm_count_target_leakage else 0.0)
    lhs = np.where(eye, direct[:, :, :n], 0.0) - sinr_target * (
        cross + echo[:, :, :n] - e0[:, :, None]
    )
    rhs = sinr_target * (cfg.noise_w + cfg.power_w * e0)
    # pinv, not solve: with many UAVs a ZF beam can have almost no gain at its own UAV, and
    # the system turns singular; such an env then fails the feasibility check below
    p_uav = (np.linalg.pinv(lhs) @ rhs[..., None])[..., 0]
    feasible = np.all(p_uav >= 0, axis=-1) & (p_uav.sum(axis=-1) < cfg.power_w)
    even = np.full_like(p_uav, cfg.power_w / (n + 1))
    p_uav = np.where(feasible[:, None], p_uav, even)
    return np.concatenate([p_uav, cfg.power_w - p_uav.sum(axis=-1, keepdims=True)], axis=-1)


class HoverPolicy:
    """UAVs hold position; beams and powers from the line-of-sight model (see module doc)."""

    def __init__(
        self, cfg: SystemConfig, kind: Literal["mrt", "zf"] = "mrt", margin_db: float = 10.0
    ) -> None:
        self.cfg = cfg
        self.kind = kind
        self.name = f"hover-{kind}"
        self.sinr_target = db_to_linear(cfg.gamma_min_db + margin_db)

    def reset(self, seed: int | None = None) -> None:
        """Deterministic: nothing to reset."""

    def act(self, obs: Observation) -> Action:
        uav = obs.uav_positions
        target = obs.target_estimate[:, :3]
        ch = link_gains(self.cfg, uav, target, Fading.draw(None, uav.shape[0], uav.shape[1]))
        directions = beam_directions(ch.steering, self.kind)
        powers = min_power_allocation(self.cfg, ch, directions, self.sinr_target)
        return Action(uav.copy(), directions * np.sqrt(powers)[:, None, :])


class RandomPolicy:
    """SPEC.md's random baseline: waypoints uniform in the Delta u_max ball, W i.i.d. CN(0,1)
    (normalised by the environment)."""

    name = "random"

    def __init__(self, cfg: SystemConfig, seed: int | None = None) -> None:
        self.cfg = cfg
        self.reset(seed)

    def reset(self, seed: int | None = None) -> None:
        self.rng = np.random.default_rng(seed)

    def act(self, obs: Observation) -> Action:
        b, n, _ = obs.uav_positions.shape
        direction = self.rng.standard_normal((b, n, 3))
        direction /= np.linalg.norm(direction, axis=-1, keepdims=True)
        radius = self.cfg.max_step_m * self.rng.random((b, n, 1)) ** (1.0 / 3.0)
        beams = draw_fading(self.rng, (b, self.cfg.n_antennas, n + 1))
        return Action(obs.uav_positions + radius * direction, beams)
