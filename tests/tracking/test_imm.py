"""The batched IMM (swarm_isac.tracking.imm) against filterpy's IMMEstimator, its Jacobian
against finite differences, and what it buys on a turning target."""

import numpy as np
import pytest
from filterpy.kalman import ExtendedKalmanFilter, IMMEstimator

from swarm_isac.config import SystemConfig
from swarm_isac.experiments.trackers import CASES, measure_case
from swarm_isac.tracking import ekf_update, measure, measurement_jacobian, wrap_angles
from swarm_isac.tracking.imm import ImmModels, imm_predict, imm_start, imm_update, turn_jacobian
from swarm_isac.tracking.motion import turn_step

BS = np.zeros(3)


def models(**imm) -> ImmModels:
    return ImmModels.from_config(SystemConfig(tracker="imm", imm=imm))


class ModelEkf(ExtendedKalmanFilter):
    """filterpy's EKF with a (possibly nonlinear) motion f and its Jacobian, and the ISAC
    measurement: what IMMEstimator drives with predict() and update(z)."""

    def __init__(self, step, jacobian, q, x, p):
        super().__init__(dim_x=7, dim_z=4)
        self.step, self.jacobian, self.Q = step, jacobian, q
        self.x, self.P = x.copy(), p.copy()

    def predict_x(self, u=0):
        self.F = self.jacobian(self.x)
        self.x = self.step(self.x)

    def update(self, z):
        super().update(
            z,
            lambda s: measurement_jacobian(s, BS),
            lambda s: measure(s, BS),
            residual=lambda a, b: wrap_angles(a - b),
        )


def ct_step(x, dt=1.0):
    return np.concatenate([turn_step(x[:6], x[6], dt), x[6:]])


def test_imm_equals_filterpy_immestimator(rng):
    m = models(transition_matrix=[[0.9, 0.1], [0.2, 0.8]], initial_probabilities=[0.7, 0.3])
    x6 = np.array([60.0, 0, 60, 3, 1, -0.5])
    p6 = np.diag([1.0, 1.0, 1.0, 0.5, 0.5, 0.5])
    ours = imm_start(m, x6[None], p6[None])
    x7, p7 = ours.x[0, 0], ours.p[0, 0]
    cv = ModelEkf(lambda x: m.cv_f @ x, lambda x: m.cv_f, m.cv_q, x7, p7)
    ct = ModelEkf(ct_step, lambda x: turn_jacobian(x, 1.0), m.ct_q, x7, p7)
    ref = IMMEstimator([cv, ct], [0.7, 0.3], m.transition)
    truth, turn_weight = x6.copy(), []
    for t in range(40):
        truth = turn_step(truth, np.deg2rad(4.0) if 10 <= t < 30 else 0.0, 1.0)
        r = np.diag(rng.uniform(1e-4, 1e-2, 4))
        z = measure(truth, BS) + rng.multivariate_normal(np.zeros(4), r)
        cv.R = ct.R = r
        ref.predict()
        ref.update(z)
        ours, _ = imm_update(imm_predict(m, ours), z[None], r[None], BS)
        np.testing.assert_allclose(ours.mu[0], ref.mu, rtol=1e-7, atol=1e-12)
        for j, kf in enumerate(ref.filters):
            np.testing.assert_allclose(ours.x[0, j], kf.x, rtol=1e-9, atol=1e-9)
            np.testing.assert_allclose(ours.p[0, j], kf.P, rtol=1e-7, atol=1e-12)
        x, p = ours.combined()
        np.testing.assert_allclose(x[0], ref.x[:6], rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(p[0], ref.P[:6, :6], rtol=1e-7, atol=1e-12)
        turn_weight.append(ref.mu[1])
    assert max(turn_weight[10:30]) > 0.5 > max(turn_weight[:10])  # it saw the turn


def test_turn_jacobian_matches_finite_differences():
    for omega in (0.0, 1e-5, 0.05, -0.3):
        x = np.array([10.0, -20.0, 50.0, 4.0, -2.0, 0.3, omega])
        jac = turn_jacobian(x, 1.0)
        h = 1e-6
        numeric = np.stack(
            [(ct_step(x + h * e) - ct_step(x - h * e)) / (2 * h) for e in np.eye(7)], axis=1
        )
        np.testing.assert_allclose(jac, numeric, atol=1e-6)


def test_imm_held_in_its_cv_model_is_the_papers_ekf(rng):
    """With no switching and all weight on constant velocity, the IMM is the CV EKF."""
    m = models(transition_matrix=[[1.0, 0.0], [0.0, 1.0]], initial_probabilities=[1.0, 0.0])
    x6 = np.array([[60.0, 0, 60, -1, 1, -1]])
    p6 = np.eye(6)[None]
    ours = imm_start(m, x6, p6)
    x, p = x6, p6
    for _ in range(20):
        z = measure(x, BS) + rng.normal(0, 1e-2, (1, 4))
        r = np.diag(rng.uniform(1e-4, 1e-2, 4))[None]
        ours, _ = imm_update(imm_predict(m, ours), z, r, BS)
        x, p = ekf_update(
            x @ m.cv_f[:6, :6].T, m.cv_f[:6, :6] @ p @ m.cv_f[:6, :6].T + m.cv_q[:6, :6], z, r, BS
        )
        got_x, got_p = ours.combined()
        np.testing.assert_allclose(got_x, x, rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(got_p, p, rtol=1e-8, atol=1e-14)


def test_imm_probabilities_survive_likelihoods_that_underflow():
    """Psi's range variance is ~1e-9 m^2: a model off by decimetres has a log-likelihood of
    -1e7, whose exp() is 0 for every model. The modes are reweighed in the log domain and
    stay a distribution, favouring the nearer model."""
    m = models()
    truth = np.array([60.0, 0, 60, 4, 0, 0])
    prior = imm_predict(m, imm_start(m, truth[None], np.eye(6)[None] * 1e-8))
    x = prior.x.copy()
    x[0, 0, 0] += 0.5  # CV 0.5 m off in range, CT 0.3 m
    x[0, 1, 0] += 0.3
    prior = type(prior)(x, np.broadcast_to(np.eye(7) * 1e-8, prior.p.shape), prior.mu)
    psi = np.diag([1e-9, 1e-7, 1e-7, 1e-7])[None]
    post, loglik = imm_update(prior, measure(truth, BS)[None], psi, BS)
    assert np.all(loglik < -1e4)  # exp(loglik) == 0 for both
    assert np.all(np.isfinite(post.mu)) and post.mu.sum() == pytest.approx(1.0)
    assert post.mu[0, 1] > 0.999


@pytest.fixture(scope="module")
def turning():
    case = next(c for c in CASES if c.name == "turning")
    return {t: measure_case(case, t, "approach-zf", 20, 10000) for t in ("ekf", "iekf", "imm-iekf")}


def test_on_a_turning_target_the_imm_beats_the_cv_ekf(turning):
    """The issue's target: a 3 deg/s turn for 30 slots. The measured margin is ~44 %
    (0.10 m against 0.18 m); the test asks for 25 %."""
    assert turning["imm-iekf"]["position_rmse_m"] < 0.75 * turning["ekf"]["position_rmse_m"]
    assert turning["imm-iekf"]["position_rmse_m"] < 0.75 * turning["iekf"]["position_rmse_m"]


def test_on_a_turning_target_the_imm_is_consistent_and_the_cv_ekf_is_not(turning):
    """Position NEES: 3 on average and 95 % of slots under chi2_3(0.95) for a consistent
    tracker (measured: IMM 3.0 and 94 %; CV IEKF 11.5 and 54 %). The bounds leave room for
    approach-zf's closed loop to fly other paths on another CPU."""
    imm, cv = turning["imm-iekf"], turning["iekf"]
    assert 2.0 < imm["position_nees_mean"] < 5.0 and imm["share_nees_under_bound"] > 0.85
    assert cv["position_nees_mean"] > 6.0 and cv["share_nees_under_bound"] < 0.8
    # the PCRB the policies optimise is the CV model's in both: tracked alike
    assert imm["mean_pcrb_trace"] == pytest.approx(cv["mean_pcrb_trace"], rel=0.05)
