"""Action decoders: Kronecker reconstruction, QR, power, speed and separation (properties)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from swarm_isac.env.decoders import (
    BeamDecoder,
    decode_waypoints,
    kronecker_beams,
    qr_beams,
    speed_mapping,
)
from swarm_isac.env.safety import SafetyLimits

finite = st.floats(-5, 5, allow_nan=False, width=32)


@settings(max_examples=40, deadline=None)
@given(
    mx=st.integers(1, 5),
    my=st.integers(1, 5),
    n_beams=st.integers(1, 4),
    rank=st.integers(1, 3),
    data=st.data(),
)
def test_kronecker_shape_and_rank(mx, my, n_beams, rank, data):
    raw = data.draw(arrays(float, (2, 2 * (mx + my) * n_beams * rank), elements=finite))
    w = kronecker_beams(raw, mx, my, n_beams, rank)
    assert w.shape == (2, mx * my, n_beams)
    # each beam reshaped to (Mx, My) is sum_k u_k v_k^T: rank at most r
    for j in range(n_beams):
        mat = w[0, :, j].reshape(mx, my)
        assert np.linalg.matrix_rank(mat, tol=1e-8) <= rank


def test_kronecker_matches_np_kron():
    rng = np.random.default_rng(0)
    mx, my, n_beams, rank = 3, 4, 2, 2
    raw = rng.standard_normal((1, 2 * (mx + my) * n_beams * rank))
    z = raw.reshape(2, n_beams, rank, mx + my)
    z = z[0] + 1j * z[1]
    expected = [sum(np.kron(z[j, k, :mx], z[j, k, mx:]) for k in range(rank)) for j in range(2)]
    np.testing.assert_allclose(kronecker_beams(raw, mx, my, n_beams, rank)[0].T, expected)


@settings(max_examples=40, deadline=None)
@given(m=st.integers(3, 16), data=st.data())
def test_qr_columns_orthogonal_with_powers(m, data):
    k = data.draw(st.integers(1, 3))
    re = data.draw(arrays(float, (2, m, k), elements=st.floats(0.1, 3)))
    im = data.draw(arrays(float, (2, m, k), elements=finite))
    w = re + 1j * im
    out = qr_beams(w)
    gram = out.conj().transpose(0, 2, 1) @ out
    off = gram - np.eye(k) * np.diagonal(gram, axis1=1, axis2=2)[:, None, :]
    assert np.abs(off).max() <= 1e-8 * np.abs(gram).max()
    r = np.linalg.qr(w)[1]
    np.testing.assert_allclose(
        np.linalg.norm(out, axis=1), np.abs(np.diagonal(r, axis1=1, axis2=2)), rtol=1e-9
    )


@settings(max_examples=40, deadline=None)
@given(
    kron=st.booleans(),
    qr=st.booleans(),
    power=st.floats(0.1, 50),
    scale=st.floats(1e-3, 1e3),
    seed=st.integers(0, 2**32 - 1),
)
def test_beam_power_exactly_p(kron, qr, power, scale, seed):
    """Any actor output (a continuous draw, so W != 0 almost surely) gives ||W||_F^2 = P."""
    dec = BeamDecoder(4, 2, 3, kron, qr, 2, power)
    raw = scale * np.random.default_rng(seed).standard_normal((3, dec.action_dim))
    w = dec(raw)
    assert w.shape == (3, 8, 3)
    np.testing.assert_allclose(np.linalg.norm(w, axis=(1, 2)) ** 2, power, rtol=1e-9)


@settings(max_examples=60, deadline=None)
@given(
    n=st.integers(1, 5),
    max_step=st.floats(0.5, 10),
    sep=st.floats(0.0, 8.0),
    data=st.data(),
)
def test_waypoints_respect_speed_separation_floor(n, max_step, sep, data):
    limits = SafetyLimits(max_step, sep, 10.0)
    # a safe start: UAVs on a line, spaced by at least sep
    spacing = max(sep, 0.1) * data.draw(st.floats(1.0, 3.0))
    prev = np.stack([np.arange(n) * spacing, np.zeros(n), np.full(n, 30.0)], axis=-1)[None]
    raw = data.draw(arrays(float, (1, n, 3), elements=st.floats(-20, 20)))
    nxt = decode_waypoints(prev, raw, limits)
    step = np.linalg.norm(nxt - prev, axis=-1)
    assert np.all(step <= max_step * (1 + 1e-9))
    assert np.all(nxt[..., 2] >= 10.0)
    if n > 1:
        d = np.linalg.norm(nxt[:, :, None] - nxt[:, None], axis=-1)[0]
        assert d[np.triu_indices(n, 1)].min() >= sep * (1 - 1e-6)


@given(arrays(float, (4, 2, 3), elements=finite), st.floats(0.1, 10))
def test_speed_mapping_inside_ball_and_linear_inside(raw, max_step):
    out = speed_mapping(raw, max_step)
    norm = np.linalg.norm(raw, axis=-1)
    assert np.all(np.linalg.norm(out, axis=-1) <= max_step * (1 + 1e-12))
    inside = norm <= 1
    np.testing.assert_allclose(out[inside], max_step * raw[inside])
