import numpy as np
import pytest

from swarm_isac.env import IsacCore
from swarm_isac.experiments.beams import (
    normalised_gain,
    peak_direction,
    pointing_error,
    power_split,
    slot_measures,
    target_leakage,
)
from swarm_isac.isac import normalise_power, steering_vector

BS = np.zeros(3)
MX = MY = 8


def mrt(points: np.ndarray) -> np.ndarray:
    """Maximum-ratio beams (B, M) toward points (B, 3), unit norm."""
    return steering_vector(points, BS, MX, MY) / np.sqrt(MX * MY)


POINTS = np.array([[60.0, 0.0, 60.0], [0.0, 0.0, 80.0], [30.0, -20.0, 70.0], [-50, 40, 30]])


def test_mrt_beam_has_zero_pointing_error_and_0_db_gain():
    err = pointing_error(mrt(POINTS), POINTS, BS, MX, MY)
    assert np.all(err["error_dc"] < 1e-4)
    assert np.all(err["error_deg"] < 0.05)
    np.testing.assert_allclose(normalised_gain(mrt(POINTS), POINTS, BS, MX, MY), 1.0)
    # the gain does not depend on the beam's scale
    np.testing.assert_allclose(normalised_gain(3j * mrt(POINTS), POINTS, BS, MX, MY), 1.0)


def test_beam_steered_elsewhere_has_the_expected_error():
    target = np.array([[60.0, 0.0, 60.0]])  # 45 deg off boresight: psi = sin 45 deg, phi = 0
    # steered to 55 deg in the same (x-z) plane: 10 deg off, sin 55 - sin 45 in psi
    elevated = np.radians(55.0)
    steered = np.array([[np.sin(elevated), 0.0, np.cos(elevated)]])
    err = pointing_error(mrt(steered), target, BS, MX, MY)
    assert err["error_deg"][0] == pytest.approx(10.0, abs=0.01)
    assert err["error_dc"][0] == pytest.approx(np.sin(elevated) - np.sin(np.pi / 4), abs=1e-4)
    assert err["error_psi_dc"][0] == pytest.approx(err["error_dc"][0], abs=1e-9)
    assert err["error_phi_dc"][0] == pytest.approx(0.0, abs=1e-4)

    # steered to direction cosines (0.3, 0.1), the point at (0.3/1.044, 0)
    beam = mrt(np.array([[0.3, 0.1, np.sqrt(0.9)]]))
    psi, phi = peak_direction(beam, MX, MY)
    assert psi[0] == pytest.approx(0.3, abs=1e-4) and phi[0] == pytest.approx(0.1, abs=1e-4)
    err = pointing_error(beam, np.array([[0.3, 0.0, 1.0]]), BS, MX, MY)
    expected = np.hypot(0.3 - 0.3 / np.hypot(0.3, 1.0), 0.1)
    assert err["error_dc"][0] == pytest.approx(expected, abs=1e-4)
    assert err["error_boresight_deg"][0] == pytest.approx(np.degrees(np.arcsin(expected)), abs=0.01)

    # steered onto the first null of the 8-element x axis (psi + 2/8): no gain at the point
    null = np.array([[np.sin(np.pi / 4) + 0.25, 0.0]])
    null = np.concatenate([null, np.sqrt(1 - (null**2).sum(-1, keepdims=True))], -1)
    assert normalised_gain(mrt(null), target, BS, MX, MY)[0] == pytest.approx(0.0, abs=1e-12)


def test_power_split_sums_to_one(rng):
    w = rng.standard_normal((5, 64, 3)) + 1j * rng.standard_normal((5, 64, 3))
    share = power_split(normalise_power(w, 5.0))
    assert share.shape == (5, 3)
    np.testing.assert_allclose(share.sum(axis=-1), 1.0)
    np.testing.assert_allclose(share, power_split(w))
    np.testing.assert_array_equal(power_split(np.zeros((1, 64, 3), complex)), 0.0)


def test_leakage_of_a_beam_orthogonal_to_the_target_is_zero():
    target = POINTS[:1]
    a = steering_vector(target, BS, MX, MY)[0]
    other = mrt(POINTS[2:3])[0]
    nulled = other - a * (a.conj() @ other) / (a.conj() @ a)  # projected off a(target)
    w = np.stack([nulled, mrt(POINTS[2:3])[0], mrt(target)[0]], axis=-1)[None]
    leak = target_leakage(w, target, BS, MX, MY)
    assert leak[0, 0] == pytest.approx(0.0, abs=1e-20)
    assert 0 < leak[0, 1] < 1


def test_slot_measures_of_hover_zf_on_the_paper_system(cfg):
    from swarm_isac.policies import load

    core = IsacCore(cfg, batch=2, seed=[0, 1])
    obs = core.observation()
    action = load("hover-zf", cfg).act(obs)
    out = slot_measures(
        core.step(action.waypoints, action.beams), obs.target_estimate[:, 0, :3], cfg
    )
    assert np.all(out["pointing_error_dc"] < 1e-4)  # the MRT target beam
    np.testing.assert_allclose(out["target_gain_db"], 0.0, atol=1e-9)
    np.testing.assert_allclose(out["power_share"].sum(-1), 1.0)
    assert out["leakage_db"].shape == (2, cfg.n_uavs) and np.all(out["leakage_db"] < -20)
