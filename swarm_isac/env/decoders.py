"""Action decoding (eq. Action as SPEC.md reads it): raw actor outputs -> waypoints and beams.

UAV agent: a raw vector a in R^3 is mapped radially into the unit ball and scaled by
Delta u_max (the speed mapping), then the waypoints pass ``safe_waypoints`` (speed clip,
collision-avoidance projection, altitude floor).

BS agent: either Kronecker factors (eq. Kronecker, rank r) or the raw beam matrix W (NKR,
HAPPO); then optionally QR (eq. QR: W = Q diag(|diag R|)); the environment core applies the
power normalisation sqrt(P) W / ||W||_F (eq. OptimizationProblemd).

Residual (beyond the paper, ``ResidualDecoder``): the actions are corrections to a
model-based reference policy. Each UAV's raw action, speed-mapped, is added to the
reference's waypoint; the BS's raw action holds, per beam, a pointing offset in
direction-cosine space (a linear phase ramp across the array) and a log-power weight (the
power split, renormalised to P), applied to the reference's beams at the waypoints flown.
A zero action is the reference policy itself.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from swarm_isac.env.core import Observation
from swarm_isac.env.safety import SafetyLimits, safe_waypoints
from swarm_isac.isac import normalise_power


def speed_mapping(raw: np.ndarray, max_step_m: float) -> np.ndarray:
    """Map raw UAV actions (B, N, 3) to displacements with ||Delta u|| <= max_step_m (m).

    Points inside the unit ball scale linearly; points outside are projected radially onto
    its surface, so the nominal action range [-1, 1]^3 covers the whole Delta u_max ball.
    """
    norm = np.linalg.norm(raw, axis=-1, keepdims=True)
    return max_step_m * raw / np.maximum(norm, 1.0)


def decode_waypoints(previous: np.ndarray, raw: np.ndarray, limits: SafetyLimits) -> np.ndarray:
    """Next UAV positions (B, N, 3) m from the previous positions and raw actions (B, N, 3)."""
    return safe_waypoints(previous, previous + speed_mapping(raw, limits.max_step_m), limits)


def kronecker_beams(factors: np.ndarray, mx: int, my: int, n_beams: int, rank: int) -> np.ndarray:
    """Eq. Kronecker: w_j = sum_{k=1}^r u_{jk} (x) v_{jk}, u in C^Mx, v in C^My.

    factors: (B, 2 (Mx + My) n_beams r) real, read as [real parts, imaginary parts], each
    (n_beams, r, Mx + My) with u first. Returns W, shape (B, Mx My, n_beams) complex; column
    order as the beam matrix's, [w_1..w_N, w_t1..w_tK].
    """
    b = factors.shape[0]
    half = factors.reshape(b, 2, n_beams, rank, mx + my)
    z = half[:, 0] + 1j * half[:, 1]
    u, v = z[..., :mx], z[..., mx:]
    w = np.einsum("bjkx,bjky->bjxy", u, v).reshape(b, n_beams, mx * my)
    return np.swapaxes(w, 1, 2)


def qr_beams(beams: np.ndarray) -> np.ndarray:
    """Eq. QR: W = W_Q W_R; returns W_Q diag(|diag W_R|), shape (B, M, K) for W (B, M, K).

    The columns are orthogonal (interference between beams suppressed) and beam j keeps the
    power |R_jj|^2 that the decomposition assigns it. Needs M >= K.
    """
    q, r = np.linalg.qr(beams)
    return q * np.abs(np.diagonal(r, axis1=-2, axis2=-1))[:, None, :]


def raw_beams(values: np.ndarray, m: int, n_beams: int) -> np.ndarray:
    """NKR/HAPPO: the actor outputs W directly, (B, 2 M n_beams) -> (B, M, n_beams) complex,
    [real parts, imaginary parts] each (M, n_beams)."""
    half = values.reshape(values.shape[0], 2, m, n_beams)
    return half[:, 0] + 1j * half[:, 1]


@dataclass(frozen=True)
class BeamDecoder:
    """The BS action decoder of one method: Kronecker (rank r) or raw W, then QR or not.

    mx, my: array size; n_beams: N + K (UAV beams, then one per target); power_w: P.
    """

    mx: int
    my: int
    n_beams: int
    kronecker: bool
    qr: bool
    rank: int
    power_w: float

    def __post_init__(self) -> None:
        if self.qr and self.mx * self.my < self.n_beams:
            raise ValueError(
                f"QR decoding needs mx * my >= n_uavs + n_targets (got {self.mx * self.my} "
                f"antennas for {self.n_beams} beams); use a method without QR (happo, nqr)"
            )

    @property
    def action_dim(self) -> int:
        """Length of the BS actor's output: 2 (Mx + My)(N+K) r or 2 M (N+K) reals."""
        if self.kronecker:
            return 2 * (self.mx + self.my) * self.n_beams * self.rank
        return 2 * self.mx * self.my * self.n_beams

    def decode(
        self, obs: Observation, raw_uav: np.ndarray, raw_bs: np.ndarray, limits: SafetyLimits
    ) -> tuple[np.ndarray, np.ndarray]:
        """Raw UAV (B, N, 3) and BS (B, action_dim) actions -> (safe waypoints (B, N, 3) m,
        power-normalised beams (B, M, N+K))."""
        return decode_waypoints(obs.uav_positions, raw_uav, limits), self(raw_bs)

    def __call__(self, raw: np.ndarray) -> np.ndarray:
        """Raw BS actions (B, action_dim) -> power-normalised beams (B, M, N+K) complex."""
        if raw.shape[-1] != self.action_dim:
            raise ValueError(f"BS action: expected {self.action_dim} values, got {raw.shape[-1]}")
        raw = np.asarray(raw, dtype=float)
        if self.kronecker:
            w = kronecker_beams(raw, self.mx, self.my, self.n_beams, self.rank)
        else:
            w = raw_beams(raw, self.mx * self.my, self.n_beams)
        if self.qr:
            w = qr_beams(w)
        return normalise_power(w, self.power_w)


class Reference(Protocol):
    """A model-based policy split in two, as ``policies.model_based.ModelBasedPolicy`` is."""

    def waypoints(self, obs: Observation) -> np.ndarray:
        """Next UAV positions (B, N, 3) m."""
        ...

    def beams(self, obs: Observation, waypoints: np.ndarray) -> np.ndarray:
        """Beams (B, M, N+K) complex for UAVs at ``waypoints`` (B, N, 3) m."""
        ...

    def transmit_positions(self, obs: Observation, waypoints: np.ndarray) -> np.ndarray:
        """Where UAVs sent to ``waypoints`` (B, N, 3) m are when the beams are used."""
        ...

    def keeps_margin(
        self, obs: Observation, waypoints: np.ndarray, beams: np.ndarray, margin_db: float
    ) -> np.ndarray:
        """(B,) whether every UAV's modelled SINR is >= gamma_min + margin_db."""
        ...


def steer_beams(beams: np.ndarray, offsets: np.ndarray, mx: int, my: int) -> np.ndarray:
    """Shift each beam's pattern by (d psi, d phi) in direction-cosine space.

    beams: (B, Mx My, K) complex, rows ordered as ``steering_vector`` (kron(a_x, a_y));
    offsets: (B, K, 2). Multiplying w_j by the ramp exp(+j pi (m d psi_j + l d phi_j)) moves
    every lobe and null of w_j by the offset, keeping its norm. Returns (B, Mx My, K).
    """
    ramp_x = np.exp(1j * np.pi * np.arange(mx) * offsets[..., 0:1])  # (B, K, Mx)
    ramp_y = np.exp(1j * np.pi * np.arange(my) * offsets[..., 1:2])  # (B, K, My)
    ramp = (ramp_x[..., :, None] * ramp_y[..., None, :]).reshape(*offsets.shape[:2], mx * my)
    return beams * np.swapaxes(ramp, -1, -2)


def reweight_powers(beams: np.ndarray, log_weights: np.ndarray, power_w: float) -> np.ndarray:
    """Beam powers p_j = ||w_j||^2 (B, K) re-split as P p_j e^{l_j} / sum_k p_k e^{l_k}.

    beams: (B, M, K) complex; log_weights: (B, K). Zero weights keep the split (up to the
    renormalisation to P). Returns (B, M, K) with ||W||_F^2 = P.
    """
    powers = (beams.real**2 + beams.imag**2).sum(axis=-2)  # (B, K)
    shifted = log_weights - log_weights.max(axis=-1, keepdims=True)  # no overflow
    weighted = powers * np.exp(shifted)
    scale = np.sqrt(power_w * np.exp(shifted) / np.maximum(weighted.sum(-1, keepdims=True), 1e-300))
    return beams * scale[:, None, :]


@dataclass(frozen=True)
class ResidualDecoder:
    """Actions as corrections to a model-based ``reference`` (see module doc).

    BS action per beam j in [w_1..w_N, w_t1..w_tK]: (d psi_j, d phi_j) in units of
    ``offset_scale`` (direction cosines) and a log-power weight in units of
    ``log_power_scale``; action_dim = 3 (N+K). UAV action: a raw (3,) speed-mapped into the
    Delta u_max ball and added to the reference's waypoint, then the safety filter.
    shield_db: where the corrected beams would leave some UAV's modelled line-of-sight SINR
    under gamma_min + shield_db, that environment flies the reference's beams instead (a
    shield over the communication constraint; None: no shield).
    """

    reference: Reference
    mx: int
    my: int
    n_beams: int
    power_w: float
    offset_scale: float = 0.02
    log_power_scale: float = 1.0
    shield_db: float | None = None

    @property
    def action_dim(self) -> int:
        return 3 * self.n_beams

    def decode(
        self, obs: Observation, raw_uav: np.ndarray, raw_bs: np.ndarray, limits: SafetyLimits
    ) -> tuple[np.ndarray, np.ndarray]:
        """Raw UAV (B, N, 3) and BS (B, 3 (N+K)) actions -> (safe waypoints (B, N, 3) m,
        beams (B, M, N+K) with ||W||_F^2 = P): the reference's beams at the waypoints
        flown, steered and re-split."""
        if raw_bs.shape[-1] != self.action_dim:
            raise ValueError(
                f"BS action: expected {self.action_dim} values, got {raw_bs.shape[-1]}"
            )
        nominal = self.reference.waypoints(obs)
        waypoints = safe_waypoints(
            obs.uav_positions, nominal + speed_mapping(raw_uav, limits.max_step_m), limits
        )
        raw = np.asarray(raw_bs, dtype=float).reshape(-1, self.n_beams, 3)
        at = self.reference.transmit_positions(obs, waypoints)  # where the beams find the UAVs
        reference = self.reference.beams(obs, at)
        beams = steer_beams(reference, self.offset_scale * raw[..., :2], self.mx, self.my)
        beams = reweight_powers(beams, self.log_power_scale * raw[..., 2], self.power_w)
        if self.shield_db is None:
            return waypoints, beams
        keep = self.reference.keeps_margin(obs, at, beams, self.shield_db)
        return waypoints, np.where(keep[:, None, None], beams, reference)
