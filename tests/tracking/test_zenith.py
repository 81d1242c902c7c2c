"""The zenith's pole: direction cosines where varphi = atan2(y, x) is undefined
(``tracking.measurement``, ``ekf.ekf_update``'s ``pole_guard_sigmas``)."""

import numpy as np
import pytest

from swarm_isac.config import build_config
from swarm_isac.experiments.rollout import rollout
from swarm_isac.policies import make_policy
from swarm_isac.tracking import ekf_update, measure, measurement_jacobian
from swarm_isac.tracking.measurement import (
    direction_cosine_jacobian,
    measure_direction_cosines,
    near_pole,
    pole_sigmas,
    state_from_measurement,
    to_direction_cosines,
)

BS = np.array([5.0, -3.0, 2.0])


def _states(rng, n=20, horizontal_m=80.0):
    return np.concatenate(
        [
            BS[:2] + rng.uniform(-horizontal_m, horizontal_m, (n, 2)),
            BS[2] + rng.uniform(20, 90, (n, 1)),
            rng.uniform(-3, 3, (n, 3)),
        ],
        axis=1,
    )


def test_direction_cosine_jacobian_matches_central_differences(rng):
    states = _states(rng)
    states[0, :2] = BS[:2]  # straight above the BS: h's Jacobian is undefined, this one is not
    jac = direction_cosine_jacobian(states, BS)
    for j in range(6):
        e = np.zeros(6)
        e[j] = 1e-6
        num = measure_direction_cosines(states + e, BS) - measure_direction_cosines(states - e, BS)
        np.testing.assert_allclose(jac[:, :, j], num / 2e-6, rtol=1e-5, atol=1e-9)
    assert np.isfinite(jac).all()


def test_converted_measurement_is_the_direction_cosines_and_its_covariance_maps(rng):
    states = _states(rng)
    y = measure(states, BS)
    psi = np.zeros((20, 4, 4))
    psi[:, range(4), range(4)] = rng.uniform(1e-6, 1e-3, (20, 4))
    y_dc, psi_dc = to_direction_cosines(y, psi)
    np.testing.assert_allclose(y_dc, measure_direction_cosines(states, BS), atol=1e-12)
    # the converted Psi carries the same information about the state: H^T Psi^-1 H is
    # invariant when h and Psi are both reparameterised
    h_sph, h_dc = measurement_jacobian(states, BS), direction_cosine_jacobian(states, BS)
    info = lambda h, p: np.swapaxes(h, -1, -2) @ np.linalg.solve(p, h)  # noqa: E731
    np.testing.assert_allclose(info(h_dc, psi_dc), info(h_sph, psi), rtol=1e-6)


def test_state_from_measurement_inverts_h(rng):
    states = _states(rng)
    y = measure(states, BS)
    psi = np.broadcast_to(np.diag([1e-4, 1e-6, 1e-6, 1e-4]), (20, 4, 4))
    state, cov = state_from_measurement(y, psi, BS, transverse_velocity_var=2.0)
    np.testing.assert_allclose(state[:, :3], states[:, :3], atol=1e-9)
    np.testing.assert_allclose(measure(state, BS)[:, 3], y[:, 3], atol=1e-12)  # radial part
    # the position covariance is Psi seen through h: H_pos cov H_pos^T = Psi's first three
    h_pos = measurement_jacobian(state, BS)[:, :3, :3]
    back = h_pos @ cov[:, :3, :3] @ np.swapaxes(h_pos, -1, -2)
    np.testing.assert_allclose(back, psi[:, :3, :3], rtol=1e-6, atol=1e-15)
    los = (states[:, :3] - BS) / y[:, :1]
    transverse = np.einsum("bi,bij,bj->b", np.cross(los, [0.0, 0.0, 1.0]), cov[:, 3:, 3:],
                           np.cross(los, [0.0, 0.0, 1.0]))  # fmt: skip
    norm2 = np.sum(np.cross(los, [0.0, 0.0, 1.0]) ** 2, axis=1)
    np.testing.assert_allclose(transverse, 2.0 * norm2)


def test_pole_sigmas_is_the_mahalanobis_distance_of_the_vertical_axis():
    state = np.array([[BS[0] + 3.0, BS[1] + 4.0, 60.0, 0, 0, 0]])
    cov = np.eye(6)[None] * 4.0  # 2 m horizontal sigma, 5 m from the axis
    assert pole_sigmas(state, cov, BS)[0] == pytest.approx(2.5)
    assert near_pole(state, cov, BS, 3.0)[0] and not near_pole(state, cov, BS, 2.0)[0]
    assert not near_pole(state, cov, BS, 0.0)[0]  # 0: the guard is off


def test_guard_is_the_papers_update_bit_for_bit_away_from_the_pole(rng):
    pred = _states(rng, 50)
    pred[:25, :2] = BS[:2] + rng.uniform(-0.5, 0.5, (25, 2))  # half of them near the zenith
    cov = np.broadcast_to(np.eye(6), (50, 6, 6)).copy()
    psi = np.broadcast_to(np.diag([1e-6, 1e-4, 1e-4, 1e-4]), (50, 4, 4)).copy()
    y = measure(pred + rng.normal(0, 0.3, (50, 6)), BS)
    near = near_pole(pred, cov, BS, 3.0)
    assert near[:25].all() and not near[25:].any()
    for iterations in (1, 3):
        paper = ekf_update(pred, cov, y, psi, BS, iterations)
        guarded = ekf_update(pred, cov, y, psi, BS, iterations, pole_guard_sigmas=3.0)
        for a, b in zip(paper, guarded, strict=True):
            assert np.array_equal(a[25:], b[25:])
            assert not np.allclose(a[:25], b[:25])


def test_a_prediction_on_the_zenith_axis_updates_to_finite_numbers():
    pred = np.array([[BS[0], BS[1], 62.0, 3.0, 0.0, 0.0]])
    cov = np.eye(6)[None]
    truth = pred + np.array([[0.2, 0.1, 0.0, 0.0, 0.0, 0.0]])
    psi = np.diag([1e-6, 1e-4, 1e-4, 1e-4])[None]
    with np.errstate(divide="ignore", invalid="ignore"):
        paper, _ = ekf_update(pred, cov, measure(truth, BS), psi, BS)
    guarded, guarded_cov = ekf_update(pred, cov, measure(truth, BS), psi, BS, 1, 3.0)
    assert not np.isfinite(paper).all()  # h's Jacobian divides by rho = 0
    assert np.isfinite(guarded).all() and np.isfinite(guarded_cov).all()
    err = guarded[0] - truth[0]
    assert err @ np.linalg.solve(guarded_cov[0], err) < 16.0  # within 4 sigma (6 dof)


ZENITH_PASS = {  # straight over the BS at 60 m, 3 m/s, x = 0 at slot 10; angle CRBs x1e4
    "target_start_velocity_mps": [3.0, 0.0, 0.0],
    "target_acceleration_mps2": [0.0, 0.0, 0.0],
    "slots": 30,
    "kappa_theta": 1e-2,
    "kappa_varphi": 1e-2,
}


def zenith_errors_m(offset_y_m: float = 0.0, **keys) -> np.ndarray:
    """Position errors (episodes, slots) m of hover-zf's EKF on the pass ``offset_y_m`` to the
    side of the BS's zenith."""
    start = {"target_start_position_m": [-30.0, offset_y_m, 60.0]}
    cfg = build_config({**ZENITH_PASS, **start, **keys})
    return rollout(make_policy("hover-zf", cfg, 0), cfg, 8, 3).position_error_m()[..., 0]


def test_the_ekf_tracks_a_target_straight_over_the_zenith():
    # the paper's EKF (guard off) loses it: 5.95e6 m at slot 30 in one episode of eight
    with np.errstate(all="ignore"):
        unguarded = zenith_errors_m(pole_guard_sigmas=0.0)
    assert np.nanmax(unguarded) > 1e3
    guarded = zenith_errors_m()
    assert guarded.max() < 5.0
    # as well as a pass 10 m to the side, where the guard never acts
    aside = zenith_errors_m(10.0)
    assert np.array_equal(aside, zenith_errors_m(10.0, pole_guard_sigmas=0.0))
    assert guarded.max() < 1.5 * aside.max()
    assert np.sqrt(np.mean(guarded**2)) < 1.5 * np.sqrt(np.mean(aside**2))
