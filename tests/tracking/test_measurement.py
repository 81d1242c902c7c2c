import numpy as np
import pytest

from swarm_isac.tracking import measure, measurement_jacobian, wrap_angles

BS = np.array([0.0, 0.0, 0.0])


@pytest.mark.parametrize("bs", [BS, np.array([5.0, -3.0, 2.0])])
def test_jacobian_matches_central_differences(bs, rng):
    for _ in range(20):
        state = np.concatenate(
            [rng.uniform(-80, 80, 2), rng.uniform(20, 90, 1), rng.uniform(-3, 3, 3)]
        )
        jac = measurement_jacobian(state, bs)
        num = np.empty((4, 6))
        for j in range(6):
            h = 1e-6 * max(1.0, abs(state[j]))
            e = np.zeros(6)
            e[j] = h
            num[:, j] = wrap_angles(measure(state + e, bs) - measure(state - e, bs)) / (2 * h)
        np.testing.assert_allclose(jac, num, rtol=1e-5, atol=1e-8)


def test_measure_known_point():
    state = np.array([60.0, 0.0, 60.0, -1.0, 1.0, -1.0])
    d, theta, varphi, v = measure(state, BS)
    assert d == pytest.approx(np.sqrt(7200))
    assert theta == pytest.approx(np.pi / 4)
    assert varphi == pytest.approx(0.0)
    assert v == pytest.approx((-60 - 60) / np.sqrt(7200))


def test_azimuth_uses_atan2_in_every_quadrant():
    for x, y in [(1, 1), (-1, 1), (-1, -1), (1, -1)]:
        varphi = measure(np.array([x, y, 1.0, 0, 0, 0]), BS)[2]
        assert varphi == pytest.approx(np.arctan2(y, x))


def test_wrap_angles_to_half_open_interval():
    res = np.array([[0.0, 2 * np.pi + 0.1, -np.pi - 0.1, 5.0], [0, np.pi, -np.pi, 0]])
    out = wrap_angles(res)
    np.testing.assert_allclose(out[0], [0.0, 0.1, np.pi - 0.1, 5.0])
    np.testing.assert_allclose(out[1, 1:3], [np.pi, np.pi])


def test_wrap_angles_gives_the_bits_of_the_mod_everywhere():
    """Taking mod only outside [0, 2 pi) changes no bit of pi - mod(pi - r, 2 pi): on the
    interval's edges, at +-0, +-pi, +-2 pi and their neighbours, and far out."""
    edges = [0.0, -0.0, np.pi, -np.pi, 2 * np.pi, -2 * np.pi, 3 * np.pi, 1e-300, -1e-300, 1e6]
    near = [np.nextafter(e, d) for e in edges for d in (-np.inf, np.inf)]
    rng = np.random.default_rng(2)
    angles = np.concatenate([edges, near, rng.uniform(-7.0, 7.0, 4000)])
    res = np.zeros((angles.size, 4))
    res[:, 1], res[:, 2], res[:, 0] = angles, angles[::-1], rng.normal(size=angles.size)
    expected = res.copy()
    expected[:, 1:3] = np.pi - np.mod(np.pi - res[:, 1:3], 2.0 * np.pi)
    out = wrap_angles(res)
    assert out.tobytes() == expected.tobytes()
    wrapped = out[len(edges) + len(near) :, 1]  # the uniform draws
    assert np.all((wrapped > -np.pi) & (wrapped <= np.pi)) and np.ptp(wrapped) > 6.0
