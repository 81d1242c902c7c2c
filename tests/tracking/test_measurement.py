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
