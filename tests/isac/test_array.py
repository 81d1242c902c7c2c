import numpy as np

from swarm_isac.isac import array_gains, normalise_power, steering_vector
from swarm_isac.isac.array import point_array_gains

BS = np.zeros(3)


def test_steering_norm_is_m(rng):
    points = rng.uniform(-100, 100, (5, 7, 3)) + np.array([0, 0, 150])
    a = steering_vector(points, BS, 8, 8)
    assert a.shape == (5, 7, 64)
    np.testing.assert_allclose(np.linalg.norm(a, axis=-1) ** 2, 64.0)


def test_broadside_point_gives_all_ones():
    a = steering_vector(np.array([[0.0, 0.0, 80.0]]), BS, 8, 8)
    np.testing.assert_allclose(a, np.ones((1, 64)))


def test_mirrored_points_give_conjugate_vectors():
    p = np.array([[30.0, 20.0, 70.0]])
    mirrored = np.array([[-30.0, -20.0, 70.0]])
    np.testing.assert_allclose(
        steering_vector(mirrored, BS, 8, 8), steering_vector(p, BS, 8, 8).conj(), atol=1e-12
    )


def test_kronecker_layout_and_phase_sign():
    p = np.array([[30.0, 10.0, 70.0]])
    d = np.linalg.norm(p)
    psi, phi = 30.0 / d, 10.0 / d
    a = steering_vector(p, BS, 4, 3)[0].reshape(4, 3)
    for mx in range(4):
        for my in range(3):
            assert np.isclose(a[mx, my], np.exp(1j * np.pi * (mx * psi + my * phi)))


def test_matched_beam_gain_is_sqrt_m_times_power():
    p = np.array([[[30.0, 10.0, 70.0]]])
    a = steering_vector(p, BS, 8, 8)
    w = normalise_power(np.swapaxes(a, -1, -2), 5.0)  # one beam, (1, 64, 1)
    gain = array_gains(a, w)
    np.testing.assert_allclose(np.abs(gain) ** 2, 64 * 5.0)


def test_point_gains_factor_by_factor_equal_the_steering_vectors(rng):
    """A non-square array (the factors' order matters) under random beams."""
    points = rng.uniform(-300, 300, (3, 11, 3)) + np.array([0, 0, 350])
    beams = rng.standard_normal((3, 24, 5)) + 1j * rng.standard_normal((3, 24, 5))
    expected = array_gains(steering_vector(points, BS, 6, 4), beams)
    got = point_array_gains(points, BS, beams, 6, 4)
    assert got.shape == (3, 11, 5)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12 * np.abs(expected).max())


def test_normalise_power_sets_frobenius_norm(rng):
    w = rng.standard_normal((3, 64, 4)) + 1j * rng.standard_normal((3, 64, 4))
    out = normalise_power(w, 5.0)
    np.testing.assert_allclose(np.linalg.norm(out, axis=(1, 2)) ** 2, 5.0)
    np.testing.assert_allclose(out / out[:, :1, :1], w / w[:, :1, :1])  # direction kept
