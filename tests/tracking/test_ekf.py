import numpy as np
from filterpy.kalman import ExtendedKalmanFilter
from scipy import stats

from swarm_isac.config import SystemConfig
from swarm_isac.env import IsacCore
from swarm_isac.isac import steering_vector
from swarm_isac.tracking import (
    ekf_update,
    ground_truth,
    measure,
    measurement_jacobian,
    pcrb_step,
    predict_covariance,
    predict_state,
    process_noise,
    transition_matrix,
    wrap_angles,
)

BS = np.zeros(3)
F = transition_matrix(1.0)
Q = process_noise(1.0, 0.1)


def test_motion_matrices():
    np.testing.assert_allclose(F[:3, 3:], np.eye(3))
    np.testing.assert_allclose(Q[:3, :3], np.eye(3) * 0.1 / 3)
    np.testing.assert_allclose(Q[:3, 3:], np.eye(3) * 0.05)
    np.testing.assert_allclose(Q[3:, 3:], np.eye(3) * 0.1)


def test_ground_truth_is_constant_acceleration():
    x0 = np.array([60.0, 0, 60, -1, 1, -1])
    a = np.array([0.02, -0.02, 0.02])
    path = ground_truth(x0, a, 100, 0.5, batch=2)
    for k in (1, 37, 100):
        t = 0.5 * k
        want = np.concatenate([x0[:3] + x0[3:] * t + 0.5 * a * t**2, x0[3:] + a * t])
        np.testing.assert_allclose(path[:, k], np.broadcast_to(want, (2, 6)), atol=1e-9)


def test_ekf_equals_filterpy(rng):
    x = np.array([60.0, 0, 60, -1, 1, -1])
    kf = ExtendedKalmanFilter(dim_x=6, dim_z=4)
    kf.x = x.copy()
    kf.P = np.eye(6)
    kf.F, kf.Q = F, Q
    ours_x, ours_p = x[None].copy(), np.eye(6)[None]
    truth = x.copy()
    for _ in range(30):
        truth = F @ truth
        r = np.diag(rng.uniform(1e-4, 1e-2, 4))
        z = measure(truth, BS) + rng.multivariate_normal(np.zeros(4), r)
        kf.predict()
        kf.update(
            z,
            lambda s: measurement_jacobian(s, BS),
            lambda s: measure(s, BS),
            R=r,
            residual=lambda a, b: wrap_angles(a - b),
        )
        ours_x = predict_state(ours_x, F)
        ours_p = predict_covariance(ours_p, F, Q)
        ours_x, ours_p = ekf_update(ours_x, ours_p, z[None], r[None], BS)
        np.testing.assert_allclose(ours_x[0], kf.x, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(ours_p[0], kf.P, rtol=1e-7, atol=1e-12)


def test_pcrb_covariance_form_equals_information_form(rng):
    state = np.array([[60.0, 0, 60, -1, 1, -1]])
    pcrb = np.eye(6)[None]
    info = np.eye(6)
    for _ in range(20):
        state = predict_state(state, F)
        jac = measurement_jacobian(state, BS)
        psi = np.diag(rng.uniform(1e-3, 1e-1, 4))[None]
        pcrb = pcrb_step(pcrb, F, Q, jac, psi)
        prior = np.linalg.inv(Q + F @ np.linalg.inv(info) @ F.T)  # eq. PriorFIM
        info = prior + jac[0].T @ np.linalg.inv(psi[0]) @ jac[0]  # eq. DataFIM (Psi^-1)
        np.testing.assert_allclose(pcrb[0], np.linalg.inv(info), rtol=1e-7, atol=1e-10)


def test_batched_tracker_equals_per_env(rng):
    b = 5
    x = np.array([60.0, 0, 60, -1, 1, -1]) + rng.normal(0, 1, (b, 6))
    p = np.broadcast_to(np.eye(6), (b, 6, 6)) * rng.uniform(0.5, 2, (b, 1, 1))
    z = measure(x, BS) + rng.normal(0, 0.01, (b, 4))
    r = np.stack([np.diag(rng.uniform(1e-6, 1e-3, 4)) for _ in range(b)])
    bx, bp = ekf_update(predict_state(x, F), predict_covariance(p, F, Q), z, r, BS)
    for i in range(b):
        sl = slice(i, i + 1)
        sx, sp = ekf_update(
            predict_state(x[sl], F), predict_covariance(p[sl], F, Q), z[sl], r[sl], BS
        )
        np.testing.assert_allclose(bx[i], sx[0])
        np.testing.assert_allclose(bp[i], sp[0])


class _Mrt:
    """Fixed maximum-ratio beams toward the predicted target, all power to it."""

    def beams(self, cfg, obs):
        a = steering_vector(obs.target_estimate[:, 0, :3], np.zeros(3), cfg.mx, cfg.my)
        w = np.zeros((a.shape[0], cfg.n_antennas, cfg.n_uavs + 1), complex)
        w[:, :, -1] = a
        w[:, :, :-1] = 0.05 * a[:, :, None]
        return w


def position_nees(**overrides) -> np.ndarray:
    """Mean position NEES per slot over 200 Monte-Carlo episodes where the truth follows the
    tracker's own NCV model and the initial estimate is drawn from N(zeta_0, M_0)."""
    episodes, slots = 200, 25
    cfg = SystemConfig(
        slots=slots,
        truth_process_noise=True,
        target_acceleration_mps2=(0, 0, 0),
        initial_estimate_error=True,
        fading=False,
        **overrides,
    )
    core = IsacCore(cfg, batch=episodes, seed=11)
    obs = core.reset(11)
    nees = []
    policy = _Mrt()
    for _ in range(slots):
        res = core.step(obs.uav_positions, policy.beams(cfg, obs))
        obs = core.observation()
        err = (res.estimate - res.truth)[:, 0, :3]
        cov = core.covariance[:, 0, :3, :3]
        nees.append(np.einsum("bi,bi->b", err, np.linalg.solve(cov, err[..., None])[..., 0]))
    return np.array(nees).mean(axis=1)


def assert_chi_square_consistent(mean_nees: np.ndarray, episodes: int = 200) -> None:
    lo, hi = stats.chi2.ppf([0.025, 0.975], 3 * episodes) / episodes
    inside = np.mean((mean_nees > lo) & (mean_nees < hi))
    assert inside >= 0.8, (mean_nees, lo, hi)
    n = episodes * mean_nees.size
    lo_all, hi_all = stats.chi2.ppf([0.0005, 0.9995], 3 * n) / n
    assert lo_all < np.mean(mean_nees) < hi_all, (mean_nees, lo_all, hi_all)


def test_ekf_nees_consistent_where_first_order_model_holds():
    """The paper's EKF where its first-order model holds: range and radial-velocity CRBs
    above their second-order linearisation errors (kappa_d = 1e6, kappa_theta = kappa_varphi
    = 1e-5, kappa_v = 1e-3) and a quieter target (sigma^2 = 0.01) that stays clear of the
    azimuth singularity at zenith."""
    m = position_nees(
        kappa_d=1e6, kappa_theta=1e-5, kappa_varphi=1e-5, kappa_v=1e-3, process_noise_intensity=0.01
    )
    assert_chi_square_consistent(m)


def test_iterated_ekf_nees_consistent_under_paper_parameters():
    """With the paper's kappa_d = 1 the range CRB (~1e-9 m^2) is far below the EKF's
    linearisation error; three Gauss-Newton iterations restore consistency (quieter target as
    above)."""
    assert_chi_square_consistent(position_nees(ekf_iterations=3, process_noise_intensity=0.01))
