"""The BS's uniform planar array: direction cosines, steering vectors and array gains."""

from __future__ import annotations

import numpy as np


def direction_cosines(points: np.ndarray, bs_position: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """psi, phi of the unit vectors from the BS to ``points``.

    points: (..., 3) m; bs_position: (3,) m. Returns two arrays of shape (...,).
    psi = (p_x - bs_x)/dist, phi = (p_y - bs_y)/dist (SPEC.md).
    """
    rel = points - bs_position
    dist = np.linalg.norm(rel, axis=-1)
    return rel[..., 0] / dist, rel[..., 1] / dist


def _factors(
    points: np.ndarray, bs_position: np.ndarray, mx: int, my: int
) -> tuple[np.ndarray, np.ndarray]:
    """a_x (..., Mx) and a_y (..., My) of points (..., 3) m: a_x[m] = exp(+j pi m psi),
    a_y[m] = exp(+j pi m phi)."""
    psi, phi = direction_cosines(points, bs_position)
    return (np.exp(1j * np.pi * np.arange(mx) * psi[..., None]),
            np.exp(1j * np.pi * np.arange(my) * phi[..., None]))  # fmt: skip


def steering_vector(points: np.ndarray, bs_position: np.ndarray, mx: int, my: int) -> np.ndarray:
    """Eq. SteeringVector: a(p) = kron(a_x, a_y), half-wavelength spacing.

    points: (..., 3) m. Returns (..., Mx*My) complex with a_x[m] = exp(+j pi m psi),
    a_y[m] = exp(+j pi m phi), so ||a||^2 = M and a^H carries the paper's exp(-j ...).
    """
    ax, ay = _factors(points, bs_position, mx, my)
    return (ax[..., :, None] * ay[..., None, :]).reshape(*ax.shape[:-1], mx * my)


def steering_jacobian(
    points: np.ndarray, bs_position: np.ndarray, steering: np.ndarray, mx: int, my: int
) -> np.ndarray:
    """da/dp of ``steering_vector``: how each element's phase moves with the point, (..., M, 3)
    complex in 1/m for points (..., 3) m whose steering vectors a are ``steering`` (..., M).

    a depends on p through psi, phi only: da/dpsi = j pi m_x a, da/dphi = j pi m_y a, and
    d(psi, phi)/dp are the first two rows of (I - u u^T) / dist, u the unit vector to p.
    """
    rel = points - bs_position
    dist = np.linalg.norm(rel, axis=-1)[..., None, None]
    u = rel / dist[..., 0]
    du_dp = (np.eye(3) - u[..., :, None] * u[..., None, :])[..., :2, :] / dist  # (..., 2, 3)
    m_x = np.repeat(np.arange(mx), my)  # a's element order: kron(a_x, a_y)
    m_y = np.tile(np.arange(my), mx)
    da_du = 1j * np.pi * steering[..., None] * np.stack([m_x, m_y], axis=-1)  # (..., M, 2)
    return da_du @ du_dp


def array_gains(steering: np.ndarray, beams: np.ndarray) -> np.ndarray:
    """a^H w for every point and every beam.

    steering: (B, P, M) complex for P points; beams: (B, M, N+K) complex.
    Returns (B, P, N+K): entry [b, p, j] = a_p^H w_j.
    """
    return np.matmul(steering.conj(), beams)


def point_array_gains(
    points: np.ndarray, bs_position: np.ndarray, beams: np.ndarray, mx: int, my: int
) -> np.ndarray:
    """``array_gains`` of the steering vectors of P points (B, P, 3) m under beams
    (B, M, N+K) complex: (B, P, N+K), a_p^H w_j. a = kron(a_x, a_y) is never formed:
    a^H w = sum_x conj(a_x[x]) sum_y conj(a_y[y]) W[x My + y], one factor at a time (the
    same products, summed in another order: equal to ``array_gains`` to rounding)."""
    ax, ay = (f.conj() for f in _factors(points, bs_position, mx, my))  # (B, P, Mx), (B, P, My)
    b, p, cols = *ax.shape[:2], beams.shape[-1]
    w = beams.reshape(b, mx, my, cols).transpose(0, 2, 1, 3).reshape(b, my, mx * cols)
    partial = (ay @ w).reshape(b, p, mx, cols)  # sum over y, (B, P, Mx, N+K)
    return (ax[..., None, :] @ partial)[..., 0, :]


def normalise_power(beams: np.ndarray, power_w: float) -> np.ndarray:
    """Eq. OptimizationProblemd: sqrt(P) W / ||W||_F, so ||W||_F^2 = P.

    beams: (B, M, N+K) complex. An all-zero W is returned as zeros.
    """
    norm = np.sqrt((beams.real**2 + beams.imag**2).sum(axis=(-2, -1), keepdims=True))
    scale = np.sqrt(power_w) / np.where(norm > 0, norm, np.inf)
    return beams * scale
