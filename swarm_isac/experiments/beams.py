"""Per-slot beam diagnostics: where a beam points, how much of it reaches a point, how the
BS splits its power -- what separates a learned BS actor from the model-based beams.

All functions are numpy, batched over a leading axis B. Beams are columns of W (B, M, N+K)
in SPEC.md's order [w_1..w_N, w_t1..w_tK] (the UAV beams, then one beam per target; K = 1:
the paper's [w_1..w_N, w_0]), or single beams (B, M) laid out as the steering vector
a = kron(a_x, a_y) (``isac.array.steering_vector``). The diagnostics are single-target:
with K targets, ``slot_measures`` measures target 0 and its beam, column N of W. Direction cosines
are psi (along x) and phi (along y) of the unit vector from the BS; the array's broadside
(boresight) is +z, and directions are taken in the upper hemisphere z >= 0.
"""

from __future__ import annotations

import numpy as np

from swarm_isac.config import SystemConfig, linear_to_db
from swarm_isac.env.core import SlotResult
from swarm_isac.isac.array import direction_cosines, steering_vector

COARSE_STEP_DC = 0.01
REFINE_POINTS = 41


def pattern_on_grid(
    beams: np.ndarray, psi: np.ndarray, phi: np.ndarray, mx: int, my: int
) -> np.ndarray:
    """Beam pattern |a(psi, phi)^H w|^2 on a per-environment grid of direction cosines.

    beams: (B, M) complex, M = mx * my; psi: (B, Gx), phi: (B, Gy) direction cosines.
    Returns (B, Gx, Gy) in units of ||w||^2 (a matched beam of norm 1 peaks at M).
    """
    w = beams.reshape(-1, mx, my)
    ax = np.exp(-1j * np.pi * np.arange(mx) * psi[..., None])  # (B, Gx, mx) = a_x^*
    ay = np.exp(-1j * np.pi * np.arange(my) * phi[..., None])  # (B, Gy, my) = a_y^*
    values = ax @ w @ np.swapaxes(ay, -1, -2)  # (B, Gx, Gy) = a^H w
    return values.real**2 + values.imag**2


def _grid_argmax(
    beams: np.ndarray, psi: np.ndarray, phi: np.ndarray, mx: int, my: int
) -> tuple[np.ndarray, np.ndarray]:
    """(psi, phi) (B,) of the pattern's largest value on the grid inside the unit disk."""
    pattern = pattern_on_grid(beams, psi, phi, mx, my)
    inside = psi[:, :, None] ** 2 + phi[:, None, :] ** 2 <= 1.0
    flat = np.where(inside, pattern, -np.inf).reshape(len(beams), -1).argmax(axis=-1)
    ix, iy = np.unravel_index(flat, pattern.shape[1:])
    rows = np.arange(len(beams))
    return psi[rows, ix], phi[rows, iy]


def peak_direction(
    beams: np.ndarray,
    mx: int,
    my: int,
    coarse_step_dc: float = COARSE_STEP_DC,
    refinements: int = 2,
) -> tuple[np.ndarray, np.ndarray]:
    """Direction cosines (psi, phi), each (B,), where |a(psi, phi)^H w|^2 peaks in the unit
    disk: a grid of step ``coarse_step_dc`` over [-1, 1]^2, then ``refinements`` local grids
    of ``REFINE_POINTS``^2 points, each spanning +-1 step of the previous one (resolution
    coarse_step_dc / 20^refinements; 2.5e-5 by default).

    beams: (B, M) complex. A beam sharper than the coarse step (not possible for an
    mx x my array at half-wavelength spacing when the step is below 1/max(mx, my)) could
    be missed. An all-zero beam has no peak; its result is meaningless (see
    ``normalised_gain``, which is 0 there).
    """
    b = len(beams)
    axis = np.linspace(-1.0, 1.0, int(round(2.0 / coarse_step_dc)) + 1)
    psi, phi = _grid_argmax(beams, np.tile(axis, (b, 1)), np.tile(axis, (b, 1)), mx, my)
    step = coarse_step_dc
    offsets = np.linspace(-1.0, 1.0, REFINE_POINTS)
    for _ in range(refinements):
        grid_psi = np.clip(psi[:, None] + step * offsets, -1.0, 1.0)
        grid_phi = np.clip(phi[:, None] + step * offsets, -1.0, 1.0)
        psi, phi = _grid_argmax(beams, grid_psi, grid_phi, mx, my)
        step = step * 2.0 / (REFINE_POINTS - 1)
    return psi, phi


def direction_vector(psi: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """Unit vectors (..., 3) with direction cosines psi, phi (...,) in the hemisphere z >= 0."""
    z = np.sqrt(np.maximum(1.0 - psi**2 - phi**2, 0.0))
    return np.stack([psi, phi, z], axis=-1)


def pointing_error(
    beams: np.ndarray, points: np.ndarray, bs_position: np.ndarray, mx: int, my: int
) -> dict[str, np.ndarray]:
    """How far the peak of beam w (B, M) is from the direction of ``points`` (B, 3) m.

    Returns, each (B,):
    - ``error_dc``: || (psi, phi)_peak - (psi, phi)_point ||, direction-cosine units;
    - ``error_deg``: the angle between the two directions (upper hemisphere), degrees;
    - ``error_boresight_deg``: arcsin(min(error_dc, 1)), degrees -- the angle the same
      direction-cosine offset would be at boresight (off boresight at angle theta, an
      offset in the elevation plane is error_dc / cos(theta) radians instead);
    - ``error_psi_dc``, ``error_phi_dc``: the signed components psi_peak - psi_point and
      phi_peak - phi_point;
    - ``peak_psi``, ``peak_phi``: the peak's direction cosines.
    """
    peak_psi, peak_phi = peak_direction(beams, mx, my)
    psi, phi = direction_cosines(points, bs_position)
    error_dc = np.hypot(peak_psi - psi, peak_phi - phi)
    u, v = direction_vector(peak_psi, peak_phi), direction_vector(psi, phi)
    angle = np.arctan2(np.linalg.norm(np.cross(u, v), axis=-1), np.sum(u * v, axis=-1))
    return {
        "error_dc": error_dc,
        "error_deg": np.degrees(angle),
        "error_boresight_deg": np.degrees(np.arcsin(np.minimum(error_dc, 1.0))),
        "error_psi_dc": peak_psi - psi,
        "error_phi_dc": peak_phi - phi,
        "peak_psi": peak_psi,
        "peak_phi": peak_phi,
    }


def point_gain(
    beams: np.ndarray, points: np.ndarray, bs_position: np.ndarray, mx: int, my: int
) -> np.ndarray:
    """|a(p)^H w_j|^2 of every beam toward ``points``.

    beams: (B, M, J) complex; points: (B, 3) m. Returns (B, J) in W (for beams in sqrt(W)).
    """
    a = steering_vector(points, bs_position, mx, my)  # (B, M)
    values = np.einsum("bm,bmj->bj", a.conj(), beams)
    return values.real**2 + values.imag**2


def normalised_gain(
    beams: np.ndarray, points: np.ndarray, bs_position: np.ndarray, mx: int, my: int
) -> np.ndarray:
    """|a(p)^H w|^2 / (M ||w||^2) of beams w (B, M) toward ``points`` (B, 3) m; (B,), linear.

    1 for the maximum-ratio beam w ~ a(p), below 1 otherwise; 0 for an all-zero beam.
    1 - the gain is the share of the beam's power that does not reach p.
    """
    gain = point_gain(beams[..., None], points, bs_position, mx, my)[:, 0]
    power = np.sum(beams.real**2 + beams.imag**2, axis=-1)
    return np.where(power > 0, gain / (mx * my * np.where(power > 0, power, 1.0)), 0.0)


def power_split(beams: np.ndarray) -> np.ndarray:
    """||w_j||^2 / ||W||_F^2 for each column of W (B, M, J); (B, J), each row sums to 1
    (= ||w_j||^2 / P for beams normalised to ||W||_F^2 = P). All-zero W gives zeros."""
    power = np.sum(beams.real**2 + beams.imag**2, axis=-2)
    total = power.sum(axis=-1, keepdims=True)
    return np.where(total > 0, power / np.where(total > 0, total, 1.0), 0.0)


def target_leakage(
    beams: np.ndarray, target: np.ndarray, bs_position: np.ndarray, mx: int, my: int
) -> np.ndarray:
    """|a(target)^H w_n|^2 / |a(target)^H w_0|^2 of each communication beam, (B, N), linear.

    beams: (B, M, N+1) [w_1..w_N, w_0]; target: (B, 3) m. This is what the UAV beams add,
    relative to the target beam's echo, to the interference of the sensing SINRs
    (eqs. BSSensingSINR, UAVSensingSINR). inf where the target beam has no gain there.
    """
    gain = point_gain(beams, target, bs_position, mx, my)
    with np.errstate(divide="ignore", invalid="ignore"):
        return gain[:, :-1] / gain[:, -1:]


def slot_measures(
    result: SlotResult, predicted: np.ndarray, cfg: SystemConfig
) -> dict[str, np.ndarray]:
    """Every diagnostic of one played slot, batched, of target 0 alone (single-target: with
    K targets, target 0 and its beam w_t1, column N of W; K = 1 is the paper's system).

    result: ``IsacCore.step``'s output (its ``beams`` are the power-normalised W);
    predicted: (B, 3) m, the predicted position of target 0 the policy acted on
    (``Observation.target_estimate[:, 0, :3]``). Pointing and gain are measured at the
    predicted target, the leakage and the SINRs at the true one (where the core evaluates
    them). Returns arrays (B,) or (B, N): pointing errors (``pointing_error``), the target
    beam's normalised gain, linear and dB, its wasted share 1 - gain, the power shares
    (B, N+K), the target beam's matched power share_N * gain in dB of P, target 0's sensing
    SINRs and every communication SINR in dB, the UAV beams' leakage toward target 0 in dB
    (relative to its beam), its fused range CRB in m^2, the UAV-target 0 distances in m and
    the objective trace(PCRB) (summed over the targets).
    """
    bs = np.asarray(cfg.bs_position_m, dtype=float)
    n = cfg.n_uavs
    w, truth = result.beams, result.truth[:, 0, :3]
    target_beam = w[..., n]
    pointing = pointing_error(target_beam, predicted, bs, cfg.mx, cfg.my)
    gain = normalised_gain(target_beam, predicted, bs, cfg.mx, cfg.my)
    share = power_split(w)
    return {
        "pointing_error_dc": pointing["error_dc"],
        "pointing_error_deg": pointing["error_deg"],
        "pointing_error_boresight_deg": pointing["error_boresight_deg"],
        "pointing_error_psi_dc": pointing["error_psi_dc"],
        "pointing_error_phi_dc": pointing["error_phi_dc"],
        "target_gain": gain,
        "target_gain_db": linear_to_db(gain),
        "target_power_wasted": 1.0 - gain,
        "power_share": share,
        "matched_target_power_db": linear_to_db(share[:, n] * gain),
        "sinr_bs_sensing_db": linear_to_db(result.links.sinr_bs_sensing[:, 0]),
        "sinr_uav_sensing_db": linear_to_db(result.links.sinr_uav_sensing[:, 0]),
        "sinr_comm_db": linear_to_db(result.links.sinr_comm),
        "leakage_db": linear_to_db(target_leakage(w[..., : n + 1], truth, bs, cfg.mx, cfg.my)),
        "crb_range_m2": result.links.crb_fused[:, 0, 0],
        "uav_target_distance_m": np.linalg.norm(result.uav_positions - truth[:, None], axis=-1),
        "pcrb_trace": result.pcrb_trace,
    }
