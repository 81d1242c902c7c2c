"""Eq. CartesianTosphericalTransformation: target state -> [d, theta, varphi, v] about the BS."""

from __future__ import annotations

import numpy as np


def measure(state: np.ndarray, bs_position: np.ndarray) -> np.ndarray:
    """h(zeta): range d (m), polar angle theta = arccos(z/d), azimuth varphi = atan2(y, x)
    (rad) and radial velocity v = (r . v)/d (m/s), r = position - BS.

    state: (..., n >= 6), [x, y, z, vx, vy, vz, ...]; components past the sixth (the IMM's
    turn rate) do not enter h. Returns (..., 4).
    """
    r = state[..., :3] - bs_position
    vel = state[..., 3:6]
    d = np.linalg.norm(r, axis=-1)
    theta = np.arccos(np.clip(r[..., 2] / d, -1.0, 1.0))
    varphi = np.arctan2(r[..., 1], r[..., 0])
    v = np.einsum("...i,...i->...", r, vel) / d
    return np.stack([d, theta, varphi, v], axis=-1)


def measurement_jacobian(state: np.ndarray, bs_position: np.ndarray) -> np.ndarray:
    """Analytic Jacobian dh/dzeta, shape (..., 4, n), for state (..., n >= 6) (zero past the
    sixth column)."""
    r = state[..., :3] - bs_position
    vel = state[..., 3:6]
    x, y, z = r[..., 0], r[..., 1], r[..., 2]
    d2 = np.einsum("...i,...i->...", r, r)
    d = np.sqrt(d2)
    rho2 = x**2 + y**2
    rho = np.sqrt(rho2)
    rv = np.einsum("...i,...i->...", r, vel)
    jac = np.zeros((*state.shape[:-1], 4, state.shape[-1]))
    jac[..., 0, :3] = r / d[..., None]
    jac[..., 1, 0] = x * z / (rho * d2)
    jac[..., 1, 1] = y * z / (rho * d2)
    jac[..., 1, 2] = -rho / d2
    jac[..., 2, 0] = -y / rho2
    jac[..., 2, 1] = x / rho2
    jac[..., 3, :3] = vel / d[..., None] - (rv / d**3)[..., None] * r
    jac[..., 3, 3:6] = r / d[..., None]
    return jac


def wrap_angles(residual: np.ndarray) -> np.ndarray:
    """Wrap the two angle components (theta, varphi) of residuals (..., 4) to (-pi, pi]:
    pi - mod(pi - r, 2 pi). mod(x, 2 pi) is x itself for x in [0, 2 pi), so it is taken only
    where x is outside (most residuals are not: the same bits, several times faster)."""
    out = residual.copy()
    x = np.pi - residual[..., 1:3]
    outside = (x < 0.0) | (x >= 2.0 * np.pi)
    x[outside] = np.mod(x[outside], 2.0 * np.pi)
    np.subtract(np.pi, x, out=out[..., 1:3])
    return out


# --- the pole of varphi = atan2(y, x): the BS's zenith ---------------------------------
# Straight above the BS the azimuth is undefined and h's Jacobian (-y/rho^2, x/rho^2) grows
# without bound; linearised there, the EKF trusts an azimuth that the prior cannot place.
# Near the pole the EKF therefore processes the same measurement as direction cosines
# u = sin(theta) cos(varphi), v = sin(theta) sin(varphi) (what the planar array measures,
# SPEC.md's psi and phi), which are smooth through the zenith. Away from it nothing changes.


def measure_direction_cosines(state: np.ndarray, bs_position: np.ndarray) -> np.ndarray:
    """[d (m), u = (x - bs_x)/d, v = (y - bs_y)/d, radial velocity (m/s)] of state (..., n >= 6).
    Returns (..., 4)."""
    r = state[..., :3] - bs_position
    d = np.linalg.norm(r, axis=-1)
    v = np.einsum("...i,...i->...", r, state[..., 3:6]) / d
    return np.stack([d, r[..., 0] / d, r[..., 1] / d, v], axis=-1)


def direction_cosine_jacobian(state: np.ndarray, bs_position: np.ndarray) -> np.ndarray:
    """d measure_direction_cosines / d zeta, shape (..., 4, n), for state (..., n >= 6); the
    range and radial-velocity rows are h's."""
    with np.errstate(divide="ignore", invalid="ignore"):  # h's angle rows, replaced below
        jac = measurement_jacobian(state, bs_position)
    r = state[..., :3] - bs_position
    d = np.linalg.norm(r, axis=-1)[..., None]
    for row, axis in ((1, 0), (2, 1)):
        jac[..., row, :] = 0.0
        jac[..., row, :3] = -r[..., axis, None] * r / d**3
        jac[..., row, axis] += 1.0 / d[..., 0]
    return jac


def to_direction_cosines(
    measurement: np.ndarray, meas_cov: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """A measurement [d, theta, varphi, v] (B, 4) and its Psi (B, 4, 4) as [d, u, v_dc, v]
    and T Psi T^T, T = d(d, u, v_dc, v)/d(d, theta, varphi, v) at the measured angles.

    A negative measured theta (noise at the zenith) is the point across the pole, as it
    should be."""
    theta, varphi = measurement[..., 1], measurement[..., 2]
    st, ct, sp, cp = np.sin(theta), np.cos(theta), np.sin(varphi), np.cos(varphi)
    out = measurement.copy()
    out[..., 1], out[..., 2] = st * cp, st * sp
    t = np.broadcast_to(np.eye(4), meas_cov.shape).copy()
    t[..., 1, 1], t[..., 1, 2] = ct * cp, -st * sp
    t[..., 2, 1], t[..., 2, 2] = ct * sp, st * cp
    return out, t @ meas_cov @ np.swapaxes(t, -1, -2)


def pole_sigmas(state: np.ndarray, cov: np.ndarray, bs_position: np.ndarray) -> np.ndarray:
    """How many standard deviations of the horizontal position (cov[..., :2, :2]) the BS's
    vertical axis is from the position of ``state`` (..., n): the Mahalanobis distance of
    the pole. state (..., n), cov (..., n, n); returns (...,)."""
    h = state[..., :2] - bs_position[:2]
    p = cov[..., :2, :2]
    return np.sqrt(np.einsum("...i,...i->...", h, np.linalg.solve(p, h[..., None])[..., 0]))


def near_pole(
    state: np.ndarray, cov: np.ndarray, bs_position: np.ndarray, guard_sigmas: float
) -> np.ndarray:
    """(...,) bool: the zenith lies within ``guard_sigmas`` sigma of the horizontal position
    (``pole_sigmas``); all False when ``guard_sigmas`` is 0 (the guard off)."""
    if guard_sigmas <= 0.0:
        return np.zeros(state.shape[:-1], dtype=bool)
    return pole_sigmas(state, cov, bs_position) < guard_sigmas


def position_from_measurement(measurement: np.ndarray, bs_position: np.ndarray) -> np.ndarray:
    """The inverse of h's position part: BS + d [sin t cos p, sin t sin p, cos t] (..., 3) m
    from measurements [d, theta, varphi, v] (..., 4)."""
    d, theta, varphi = measurement[..., 0], measurement[..., 1], measurement[..., 2]
    los = np.stack([np.sin(theta) * np.cos(varphi), np.sin(theta) * np.sin(varphi),
                    np.cos(theta)], axis=-1)  # fmt: skip
    return bs_position + d[..., None] * los


def state_from_measurement(
    measurement: np.ndarray,
    meas_cov: np.ndarray,
    bs_position: np.ndarray,
    transverse_velocity_var: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The inverse of h: a target state (B, 6) and its covariance (B, 6, 6) from one
    measurement [d, theta, varphi, v] (B, 4) with covariance Psi (B, 4, 4) (a track started
    afresh).

    Position: BS + d [sin t cos p, sin t sin p, cos t], covariance G Psi G^T, G = d(position)/
    d(d, theta, varphi). Velocity: the radial velocity along the line of sight (variance
    Psi_vv); the two transverse components are not measured: 0 with variance
    ``transverse_velocity_var`` (m^2/s^2) each, uncorrelated with the rest.
    """
    d, theta, varphi, v = np.moveaxis(measurement, -1, 0)
    st, ct, sp, cp = np.sin(theta), np.cos(theta), np.sin(varphi), np.cos(varphi)
    los = np.stack([st * cp, st * sp, ct], axis=-1)  # (B, 3) unit line of sight
    g = np.zeros((*measurement.shape[:-1], 3, 3))
    g[..., :, 0] = los
    g[..., :, 1] = d[..., None] * np.stack([ct * cp, ct * sp, -st], axis=-1)
    g[..., :, 2] = (d * st)[..., None] * np.stack([-sp, cp, np.zeros_like(sp)], axis=-1)
    position = position_from_measurement(measurement, bs_position)
    state = np.concatenate([position, v[..., None] * los], axis=-1)
    cov = np.zeros((*measurement.shape[:-1], 6, 6))
    cov[..., :3, :3] = g @ meas_cov[..., :3, :3] @ np.swapaxes(g, -1, -2)
    outer = los[..., :, None] * los[..., None, :]
    cov[..., 3:, 3:] = transverse_velocity_var * (np.eye(3) - outer)
    cov[..., 3:, 3:] += meas_cov[..., 3, 3, None, None] * outer
    return state, cov
