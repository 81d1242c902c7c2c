"""Model-based baselines that need no training: UAVs hover, beams from the LoS model.

``hover-mrt``: maximum-ratio beams a/sqrt(M) toward each UAV and the predicted target.
``hover-zf``: zero-forcing communication beams that null the predicted target and the other
UAVs; the target beam stays maximum-ratio.
Both steer at where the UAVs will be when the beams are used: the waypoints for ideal
vehicles, else the positions the vehicle response model flies them to in the slot
(``transmit_positions``). Both give each UAV the least power that meets gamma_min plus
``margin_db`` on the line-of-sight channel (a linear power-control system, solved exactly),
the rest to the target beam. Where that is infeasible the power is split evenly over all N+1 beams.
The default margin, 10 dB, covers the Rician (K = 10) fades of the paper's channel: on the
paper scenario it leaves ~0.1 % of UAV-slots under gamma_min for ~0.4 % more trace(PCRB)
than a 0 dB margin (which leaves ~50 %), because the communication beams need little power.
With ``beam_position_error_m`` > 0 the zero-forcing nulls are widened over that position
error of the UAVs (``_zero_forcing``) and the power control counts the other beams'
expected leakage over it; the margin then covers the fading alone.
``approach-zf``: the UAVs fly toward a standoff point near the predicted target instead of
hovering, with hover-zf's beams and power control at the waypoints flown.

K targets (``targets``): one beam per target, after the UAV beams; the zero-forcing UAV beams
null every target and every other UAV, the target beams stay maximum-ratio, and the power the
UAVs leave goes to the target beams in equal shares. approach-zf assigns the UAVs to the
targets round robin (``assigned_targets``: UAV n follows target n mod K) and judges a step
by the objective (sum, or max) of the targets' modelled range CRBs.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from swarm_isac.config import SystemConfig, db_to_linear
from swarm_isac.env.core import Action, Observation, objective, reach_model, safety_limits
from swarm_isac.env.safety import safe_waypoints
from swarm_isac.isac import (
    Fading,
    LinkGains,
    LinkReport,
    array_gains,
    evaluate_links,
    link_gains,
)
from swarm_isac.isac.array import steering_jacobian
from swarm_isac.isac.channels import draw_fading
from swarm_isac.tracking import modelled_pcrb_step, process_noise, transition_matrix


def beam_directions(
    steering: np.ndarray,
    kind: Literal["mrt", "zf"],
    n_uavs: int,
    spread: np.ndarray | None = None,
) -> np.ndarray:
    """Unit-norm beam columns [d_1..d_N, d_t1..d_tK], shape (B, M, N+K).

    steering: (B, N+K, M) for [u_1..u_N, t_1..t_K]. MRT: d = a / ||a||. ZF: the UAV columns
    of A (A^H A)^+ with A = [a_1..a_N, a_t1..a_tK] (each orthogonal to every other steering
    vector), normalised; the target columns stay MRT. ``spread`` (B, N, M, 3), where given,
    widens the zero-forcing nulls (``_zero_forcing``).
    """
    a = np.swapaxes(steering, -1, -2)  # (B, M, N+K)
    mrt = a / np.linalg.norm(a, axis=-2, keepdims=True)
    if kind == "mrt":
        return mrt
    zf = _zero_forcing(a, spread)
    zf = zf / np.maximum(np.linalg.norm(zf, axis=-2, keepdims=True), 1e-30)
    return np.concatenate([zf[..., :n_uavs], mrt[..., n_uavs:]], axis=-1)


def _zero_forcing(a: np.ndarray, spread: np.ndarray | None = None) -> np.ndarray:
    """A (A^H A)^-1 for A (B, M, K): through the K x K Gram matrix (ten times faster than an
    SVD of A), or the pseudo-inverse where a Gram matrix is singular or K > M.

    With ``spread`` (B, N, M, 3), the nulls are widened over the UAVs' position error: each
    column w_k still keeps a_j^H w_k = delta_jk for every steering vector in A and, among
    those beams, has the least first-order leakage over the error: it minimises
    ||w||^2 + ||D^H w||^2, with D (B, M, 3N) the columns of ``spread``, each UAV's sigma da/dp
    weighted by its SNR. That is R^-1 A (A^H R^-1 A)^-1 with R = I + D D^H, and
    R^-1 = I - D (I + D^H D)^-1 D^H (Woodbury: only 3N x 3N solves); D = 0 gives plain ZF.
    """
    a_h = np.swapaxes(a.conj(), -1, -2)
    r_inv_a = a
    if spread is not None:
        b, n, m, _ = spread.shape
        d = np.moveaxis(spread, 1, 2).reshape(b, m, 3 * n)
        d_h = np.swapaxes(d.conj(), -1, -2)
        r_inv_a = a - d @ np.linalg.solve(np.eye(3 * n) + d_h @ d, d_h @ a)
    if a.shape[-1] <= a.shape[-2]:
        try:
            return r_inv_a @ np.linalg.inv(a_h @ r_inv_a)
        except np.linalg.LinAlgError:
            pass
    return np.linalg.pinv(a_h) if spread is None else r_inv_a @ np.linalg.pinv(a_h @ r_inv_a)


def position_spread(
    cfg: SystemConfig, uav_positions: np.ndarray, steering: np.ndarray
) -> np.ndarray | None:
    """sigma da/dp of each UAV's steering vector, (B, N, M, 3) in steering units, for UAVs at
    (B, N, 3) m with steering vectors (B, N, M) and ``cfg.beam_position_sigma_m``; None where
    that is 0 (plain beams)."""
    sigma = cfg.beam_position_sigma_m
    if sigma == 0:
        return None
    bs = np.asarray(cfg.bs_position_m, dtype=float)
    return sigma * steering_jacobian(uav_positions, bs, steering, cfg.mx, cfg.my)


def min_power_allocation(
    cfg: SystemConfig,
    ch: LinkGains,
    directions: np.ndarray,
    sinr_target: float,
    spread: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Per-beam powers p (B, N+K) in W, sum P: each UAV's SINR (eq. UAVCommSINR on the given
    channel) exactly ``sinr_target``, the remainder on the target beams in equal shares; and
    ``feasible`` (B,) bool. Where that is infeasible the power is split evenly over all N+K
    beams. With ``spread`` (B, N, M, 3; ``position_spread``) the gains of the other beams at
    each UAV are their expected values over its position error, to first order:
    |a^H w|^2 + ||(sigma da/dp)^H w||^2.

    Solves A p_uav = rhs with A_nk = c_nn delta_nk - G (c~_nk + e_nk - e_n0),
    rhs_n = G (sigma_0^2 + P e_n0), where c are the direct-path powers per unit beam power,
    e the echo powers, e_n0 the mean over the target beams of what one unit of target-beam
    power puts on UAV n, and each target beam's power is (P - sum p_n) / K.
    """
    n, k = cfg.n_uavs, cfg.n_targets
    gains = np.abs(array_gains(ch.steering, directions)) ** 2
    gu, gt = gains[:, :n, :], gains[:, n:, :]  # (B, N, N+K), (B, K, N+K)
    if spread is not None:
        leak = (np.abs(np.einsum("bnmi,bmj->bnij", spread.conj(), directions)) ** 2).sum(-2)
        gu = gu + np.where(np.eye(n, n + k, dtype=bool), 0.0, leak)  # not a UAV's own beam
    direct = np.abs(ch.comm[:, :, None]) ** 2 * gu
    target_echoes = [
        np.abs(cfg.rcs_target * ch.uav[:, j, :, None]) ** 2 * gt[:, j, None, :] for j in range(k)
    ]
    echo = sum(target_echoes[1:], target_echoes[0]) + np.einsum(
        "bni,bik->bnk", np.abs(cfg.rcs_uav * ch.echo) ** 2, gu
    )
    eye = np.eye(n, dtype=bool)
    cross = np.where(eye, 0.0, direct[:, :, :n])
    leak = direct[:, :, n:] if cfg.comm_count_target_leakage else 0.0
    e0 = (echo[:, :, n:] + leak).sum(axis=-1) / k
    lhs = np.where(eye, direct[:, :, :n], 0.0) - sinr_target * (
        cross + echo[:, :, :n] - e0[:, :, None]
    )
    rhs = sinr_target * (cfg.noise_w + cfg.power_w * e0)
    # pinv, not solve: with many UAVs a ZF beam can have almost no gain at its own UAV, and
    # the system turns singular; such an env then fails the feasibility check below
    p_uav = (np.linalg.pinv(lhs) @ rhs[..., None])[..., 0]
    feasible = np.all(p_uav >= 0, axis=-1) & (p_uav.sum(axis=-1) < cfg.power_w)
    even = np.full_like(p_uav, cfg.power_w / (n + k))
    p_uav = np.where(feasible[:, None], p_uav, even)
    p_target = (cfg.power_w - p_uav.sum(axis=-1, keepdims=True)) / k
    return np.concatenate([p_uav, np.repeat(p_target, k, axis=-1)], axis=-1), feasible


def model_beams(
    cfg: SystemConfig,
    uav_positions: np.ndarray,
    target_positions: np.ndarray,
    kind: Literal["mrt", "zf"],
    sinr_target: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The baselines' beams for UAVs at (B, N, 3) m and the targets believed at (B, K, 3) m,
    on the line-of-sight channel: directions of ``kind`` scaled by ``min_power_allocation``.

    Returns (beams (B, M, N+K) complex with ||W||_F^2 = P, feasible (B,) bool).
    """
    b, n, _ = uav_positions.shape
    ch = link_gains(cfg, uav_positions, target_positions, line_of_sight(cfg, b))
    spread = position_spread(cfg, uav_positions, ch.steering[:, :n])
    weighted = None
    if spread is not None:  # each UAV's leakage weighed by its SNR at full power
        snr = cfg.power_w * np.abs(ch.comm) ** 2 / cfg.noise_w  # (B, N)
        weighted = spread * np.sqrt(snr)[:, :, None, None]
    directions = beam_directions(ch.steering, kind, n, weighted)
    powers, feasible = min_power_allocation(cfg, ch, directions, sinr_target, spread)
    return directions * np.sqrt(powers)[:, None, :], feasible


def line_of_sight(cfg: SystemConfig, batch: int) -> Fading:
    """No fading (g = 0 on every link): the channel the model-based beams are designed on."""
    return Fading.draw(None, batch, cfg.n_uavs, cfg.n_targets)


def assigned_targets(n_uavs: int, n_targets: int) -> np.ndarray:
    """The target each UAV follows, round robin: UAV n -> target n mod K, shape (N,)."""
    return np.arange(n_uavs) % n_targets


class ModelBasedPolicy:
    """Waypoints from ``waypoints`` (the subclass's), beams from ``beams``: the line-of-sight
    model's beams and power control at the waypoints flown (see module doc).

    Both halves are public so that a learned residual (``env.decoders.ResidualDecoder``) can
    move the waypoints and still get the model's beams at the waypoints it flies.
    """

    name: str

    def __init__(
        self, cfg: SystemConfig, kind: Literal["mrt", "zf"], margin_db: float = 10.0
    ) -> None:
        self.cfg = cfg
        self.kind = kind
        self.sinr_target = db_to_linear(cfg.gamma_min_db + margin_db)
        self.limits = safety_limits(cfg)

    def reset(self, seed: int | None = None) -> None:
        """Deterministic: nothing to reset."""

    def waypoints(self, obs: Observation) -> np.ndarray:
        """Next UAV positions (B, N, 3) m, safe (speed, separation, altitude floor)."""
        raise NotImplementedError

    def beams(self, obs: Observation, waypoints: np.ndarray) -> np.ndarray:
        """The model's beams (B, M, N+K) for UAVs at ``waypoints`` (B, N, 3) m and the
        predicted targets, ||W||_F^2 = P."""
        beams, _ = model_beams(
            self.cfg, waypoints, obs.target_estimate[..., :3], self.kind, self.sinr_target
        )
        return beams

    def modelled_links(
        self, waypoints: np.ndarray, target: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Each target's fused CRB (B, K, 4) on line of sight with the model's beams for UAVs
        at ``waypoints`` (B, N, 3) m and the targets at (B, K, 3) m, and whether the
        communication constraint (gamma_min plus the margin) can be met there, (B,) bool."""
        beams, feasible = model_beams(self.cfg, waypoints, target, self.kind, self.sinr_target)
        return self._line_of_sight(waypoints, target, beams).crb_fused, feasible

    def _line_of_sight(
        self, waypoints: np.ndarray, target: np.ndarray, beams: np.ndarray
    ) -> LinkReport:
        """The radio model without fading (the channel the beams are designed on)."""
        los = line_of_sight(self.cfg, waypoints.shape[0])
        return evaluate_links(self.cfg, waypoints, target, beams, los)

    def keeps_margin(
        self, obs: Observation, waypoints: np.ndarray, beams: np.ndarray, margin_db: float
    ) -> np.ndarray:
        """Whether every UAV's communication SINR on line of sight, at the predicted targets,
        with UAVs at ``waypoints`` (B, N, 3) m and ``beams`` (B, M, N+K) (||W||_F^2 = P), is at
        least gamma_min + ``margin_db``: (B,) bool."""
        sinr = self._line_of_sight(waypoints, obs.target_estimate[..., :3], beams).sinr_comm
        return np.all(sinr >= db_to_linear(self.cfg.gamma_min_db + margin_db), axis=-1)

    def transmit_positions(self, obs: Observation, waypoints: np.ndarray) -> np.ndarray:
        """Where the UAVs will be when the slot's beams are used (its end), (B, N, 3) m: the
        waypoints for ideal vehicles, else where ``vehicle_response`` has them fly from
        their reported state."""
        reach = reach_model(self.cfg, obs)
        return waypoints if reach is None else reach(waypoints)

    def act(self, obs: Observation) -> Action:
        waypoints = self.waypoints(obs)
        return Action(waypoints, self.beams(obs, self.transmit_positions(obs, waypoints)))


class HoverPolicy(ModelBasedPolicy):
    """``hover-mrt`` / ``hover-zf``: the UAVs hold the stations (B, N, 3) m where an
    episode's first slot saw them, as a loitering copter holds its point: a vehicle that
    wind, a gust or the safety filter moved flies back, where holding wherever it was last
    seen would let each such error move the station for good."""

    def __init__(
        self, cfg: SystemConfig, kind: Literal["mrt", "zf"] = "mrt", margin_db: float = 10.0
    ) -> None:
        super().__init__(cfg, kind, margin_db)
        self.name = f"hover-{kind}"
        self.stations: np.ndarray | None = None

    def reset(self, seed: int | None = None) -> None:
        """Forget the stations: the next observation sets them."""
        self.stations = None

    def waypoints(self, obs: Observation) -> np.ndarray:
        seen = obs.uav_positions
        if self.stations is None or obs.slot == 1 or self.stations.shape != seen.shape:
            self.stations = seen.copy()
        return self.stations.copy()


class ApproachPolicy(ModelBasedPolicy):
    """``approach-zf``: each UAV flies at up to Delta u_max toward a standoff point
    ``standoff_m`` from the EKF-predicted target it is assigned (``assigned_targets``; on
    the line from the target to the UAV),
    through the safety filter (speed, separation, altitude floor), with hover-zf's beams and
    power control (and margin) at the waypoints flown.

    An environment's UAVs take the approach step only where the communication constraint
    (gamma_min plus the margin, line of sight, at the predicted target) can be met there and
    the modelled fused CRB is no worse than when hovering (close to the target, in the
    target beam's main lobe, the echoes and the cost of nulling the target outweigh the
    shorter sensing path); otherwise they hover, and where the constraint cannot be met
    when hovering either, they back off toward their start positions.
    """

    def __init__(
        self,
        cfg: SystemConfig,
        standoff_m: float = 20.0,
        kind: Literal["mrt", "zf"] = "zf",
        margin_db: float = 10.0,
    ) -> None:
        if standoff_m < 0:
            raise ValueError(f"standoff_m: must be >= 0 m, got {standoff_m}")
        super().__init__(cfg, kind, margin_db)
        self.name = f"approach-{kind}"
        self.standoff_m = standoff_m

    def standoff_points(self, uav_positions: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """Where each UAV heads: (B, N, 3) m, ``standoff_m`` from its assigned target of
        ``targets`` (B, K, 3) m toward the UAV (B, N, 3) m (straight above the target for a
        UAV exactly on it)."""
        target = targets[:, assigned_targets(uav_positions.shape[1], targets.shape[1])]
        rel = uav_positions - target
        dist = np.linalg.norm(rel, axis=-1, keepdims=True)
        up = np.broadcast_to(np.array([0.0, 0.0, 1.0]), rel.shape)
        unit = np.where(dist > 1e-9, rel / np.maximum(dist, 1e-9), up)
        return target + self.standoff_m * unit

    def _modelled_crb(self, waypoints: np.ndarray, target: np.ndarray) -> np.ndarray:
        """The objective (sum, or max) of the targets' fused range CRBs (B,) m^2 on line of
        sight at the waypoints, inf where the communication constraint cannot be met (the
        other entries scale with it)."""
        crb, feasible = self.modelled_links(waypoints, target)
        return np.where(feasible, objective(crb[..., 0], self.cfg), np.inf)

    def waypoints(self, obs: Observation) -> np.ndarray:
        uav = obs.uav_positions
        target = obs.target_estimate[..., :3]
        approach = safe_waypoints(uav, self.standoff_points(uav, target), self.limits)
        crb_approach = self._modelled_crb(approach, target)
        crb_hover = self._modelled_crb(uav, target)
        back = safe_waypoints(uav, np.broadcast_to(self.cfg.uav_positions0, uav.shape), self.limits)
        fallback = np.where(np.isfinite(crb_hover)[:, None, None], uav, back)
        take = np.isfinite(crb_approach) & (crb_approach <= crb_hover)
        return np.where(take[:, None, None], approach, fallback)


class ModelledPcrb:
    """The PCRB a planning policy keeps for itself: eq. PCRB driven by the fused CRB its own
    actions are modelled to give (the GA and mpc-zf score candidates by it). ``pcrb``: (B, K,
    6, 6), one per target, M_0 again at each slot 1 (None before the first)."""

    def __init__(self, cfg: SystemConfig) -> None:
        self.m0 = cfg.m0_scale * np.eye(6)
        self.bs = np.asarray(cfg.bs_position_m, dtype=float)
        self.f = transition_matrix(cfg.slot_duration_s)
        self.q = process_noise(cfg.slot_duration_s, cfg.process_noise_intensity)
        self.pcrb: np.ndarray | None = None

    def start(self, obs: Observation) -> None:
        """Restart at M_0 on an episode's first slot (or for a batch of another size)."""
        b, k = obs.target_estimate.shape[:2]
        if self.pcrb is None or obs.slot == 1 or self.pcrb.shape[0] != b:
            self.pcrb = np.broadcast_to(self.m0, (b, k, 6, 6)).copy()

    def step(self, pcrb: np.ndarray, state: np.ndarray, crb: np.ndarray) -> np.ndarray:
        """One recursion step from ``pcrb`` (C, K, 6, 6) at target states (C, K, 6) with
        fused CRBs (C, K, 4), for C candidates and K targets; returns (C, K, 6, 6)."""
        flat = modelled_pcrb_step(
            pcrb.reshape(-1, 6, 6),
            self.f,
            self.q,
            state.reshape(-1, state.shape[-1]),
            self.bs,
            crb.reshape(-1, 4),
        )
        return flat.reshape(pcrb.shape)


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
        beams = draw_fading(self.rng, (b, self.cfg.n_antennas, self.cfg.n_beams))
        return Action(obs.uav_positions + radius * direction, beams)
