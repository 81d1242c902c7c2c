"""The core's trackers (``tracking.tracker``): the divergence test and the restart of a lost
track from its measurement (``track_reinit``)."""

import numpy as np

from swarm_isac.config import build_config
from swarm_isac.env import IsacCore, safety_limits
from swarm_isac.env.core import fly_filter
from swarm_isac.policies import make_policy
from swarm_isac.tracking import measure
from swarm_isac.tracking.tracker import NIS_BOUND, NIS_SLOTS, Tracker, lost_tracks

from .test_zenith import ZENITH_PASS


def _test_slot(run, nis, estimate=None, covariance=None, range_m=100.0):
    n = len(nis)
    estimate = np.zeros((n, 6)) if estimate is None else estimate
    covariance = np.broadcast_to(np.eye(6), (n, 6, 6)) if covariance is None else covariance
    return lost_tracks(run, np.asarray(nis, float), estimate, covariance, np.full(n, range_m))


def test_a_track_is_lost_after_nis_slots_in_a_row_over_the_bound():
    high, low = 2.0 * NIS_BOUND, 0.5 * NIS_BOUND
    run = np.zeros(3, int)
    history = []
    for nis in ([high, high, low], [high, low, high], [high, high, high]):
        lost, run = _test_slot(run, nis)
        history.append(lost)
    assert NIS_SLOTS == 3
    np.testing.assert_array_equal(history[-1], [True, False, False])
    assert not np.any(history[:-1])
    np.testing.assert_array_equal(run, [0, 1, 2])  # the lost one counts afresh


def test_a_track_is_lost_at_once_when_not_finite_or_wider_than_the_range():
    estimate = np.zeros((3, 6))
    estimate[0, 2] = np.nan
    covariance = np.broadcast_to(np.eye(6), (3, 6, 6)).copy()
    covariance[1, :3, :3] *= 50.0**2  # sigma 87 m, measured range 80 m
    lost, _ = _test_slot(np.zeros(3, int), [1.0, 1.0, 1.0], estimate, covariance, 80.0)
    np.testing.assert_array_equal(lost, [True, True, False])


def fly(cfg, episodes=8, seed=3):
    """hover-zf's episodes: position errors (E, T) m and the restarts (E, T) bool."""
    core = IsacCore(cfg, batch=episodes, seed=seed)
    policy, obs, limits = make_policy("hover-zf", cfg, 0), core.observation(), safety_limits(cfg)
    policy.reset(seed)
    errors, restarts = [], []
    for _ in range(cfg.slots):
        action = policy.act(obs)
        res = core.step(fly_filter(cfg, obs, action.waypoints, limits), action.beams)
        obs = core.observation()
        errors.append(np.linalg.norm(res.estimate - res.truth, axis=-1)[:, 0])
        restarts.append(res.track_reinitialised[:, 0])
        assert res.track_reinitialised.shape == (episodes, cfg.n_targets)
    return np.array(errors).T, np.array(restarts).T


def test_a_lost_track_restarts_from_the_measurement_and_says_so():
    # the unguarded zenith pass: the paper's EKF loses the target (5.97e6 m by slot 30);
    # restarted, the track stays within ~200 m. It cannot come back to metres: hover-zf
    # steers its beam at the lost prediction, so the measurement it restarts from is poor
    # too (a search would have to find the target again)
    keys = {**ZENITH_PASS, "target_start_position_m": [-30.0, 0.0, 60.0], "pole_guard_sigmas": 0}
    with np.errstate(all="ignore"):
        lost_errors, lost_restarts = fly(build_config(keys))
        errors, restarts = fly(build_config({**keys, "track_reinit": True}))
    assert np.nanmax(lost_errors) > 1e5 and not lost_restarts.any()
    assert 0 < restarts.sum() <= 4
    assert np.isfinite(errors).all() and errors.max() < 300.0
    # episodes never restarted are the same as without the option, bit for bit
    clean = ~restarts.any(axis=1)
    assert clean.any()
    np.testing.assert_array_equal(errors[clean], lost_errors[clean])
    # restarted ones were the same until their first restart
    ep, slot = np.argwhere(restarts)[0]
    np.testing.assert_array_equal(errors[ep, :slot], lost_errors[ep, :slot])


def test_the_imm_restarts_the_lost_rows_only(rng):
    cfg = build_config({"tracker": "imm", "track_reinit": True})
    start = np.array([[60.0, 0.0, 60.0, -1.0, 1.0, -1.0]] * 3)
    tracker = Tracker(cfg, np.zeros(3), start, np.broadcast_to(np.eye(6), (3, 6, 6)).copy())
    tracker.predict()
    truth = start + np.array([0.3, -0.2, 0.1, 0, 0, 0])
    y = measure(truth, np.zeros(3))
    psi = np.broadcast_to(np.diag([1e-6, 1e-6, 1e-6, 1e-6]), (3, 4, 4)).copy()
    tracker.update(y, psi)
    before = tracker.imm_state
    tracker.reinitialised = np.array([False, True, False])
    tracker.restart(y, psi)
    after = tracker.imm_state
    for kept in (0, 2):
        assert np.array_equal(after.x[kept], before.x[kept])
        assert np.array_equal(after.mu[kept], before.mu[kept])
    np.testing.assert_allclose(after.x[1, :, :3], np.broadcast_to(truth[1, :3], (2, 3)))
    np.testing.assert_array_equal(after.mu[1], cfg.imm.initial_probabilities)
    np.testing.assert_allclose(tracker.estimate[1, :3], truth[1, :3])
    assert np.array_equal(tracker.estimate[0], before.combined()[0][0])


def test_the_restart_never_fires_on_the_papers_case():
    paper_errors, _ = fly(build_config({"slots": 40}), episodes=4, seed=11)
    errors, restarts = fly(build_config({"slots": 40, "track_reinit": True}), 4, 11)
    assert not restarts.any()
    np.testing.assert_array_equal(errors, paper_errors)
