import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from swarm_isac.env.safety import SafetyLimits, safe_waypoints

LIMITS = SafetyLimits(5.0, 5.0, 10.0, (-200.0, -200.0, 10.0), (200.0, 200.0, 150.0))


def feasible_start(seed: int, n: int) -> np.ndarray:
    """n positions in the box, pairwise >= 5 m apart (a grid with jitter)."""
    rng = np.random.default_rng(seed)
    grid = np.stack(np.meshgrid(np.arange(4), np.arange(4), np.arange(2), indexing="ij"), -1)
    cells = grid.reshape(-1, 3)[rng.permutation(32)[:n]]
    return cells * np.array([7.0, 7.0, 7.0]) + np.array([0, 0, 20.0]) + rng.uniform(-1, 1, (n, 3))


@settings(max_examples=200, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    n=st.integers(1, 8),
    moves=arrays(np.float64, (8, 3), elements=st.floats(-60, 60)),
)
def test_flown_waypoints_respect_every_limit(seed, n, moves):
    prev = feasible_start(seed, n)[None]
    cand = prev + moves[:n][None]
    out = safe_waypoints(prev, cand, LIMITS)
    assert np.all(np.linalg.norm(out - prev, axis=-1) <= LIMITS.max_step_m + 1e-9)
    assert np.all(out[..., 2] >= LIMITS.altitude_floor_m - 1e-9)
    assert np.all(out >= np.array(LIMITS.box_min_m) - 1e-9)
    assert np.all(out <= np.array(LIMITS.box_max_m) + 1e-9)
    if n > 1:
        d = np.linalg.norm(out[0][:, None] - out[0][None], axis=-1)
        assert d[np.triu_indices(n, 1)].min() >= LIMITS.min_separation_m - 1e-6


def test_feasible_candidates_pass_unchanged():
    prev = np.array([[[0.0, 0, 50], [20, 0, 50]]])
    cand = prev + np.array([1.0, 2.0, -1.0])
    np.testing.assert_allclose(safe_waypoints(prev, cand, LIMITS), cand)


def test_converging_uavs_are_stopped_apart():
    prev = np.array([[[0.0, 0, 50], [8, 0, 50]]])
    cand = np.array([[[4.0, 0, 50], [4, 0, 50]]])  # both aim at the same point
    out = safe_waypoints(prev, cand, LIMITS)
    assert np.linalg.norm(out[0, 0] - out[0, 1]) >= 5.0 - 1e-6


def test_a_pair_exactly_at_the_minimum_does_not_close_in():
    """Hypothesis found it: UAVs spaced exactly Delta d_min apart (|dp|^2 - d_min^2 rounds
    below 0), one flying at its neighbour, came 2.4 m inside the minimum."""
    rng = np.random.default_rng(0)
    for sep in rng.uniform(0.5, 8.0, 300):
        prev = np.stack([np.arange(4) * sep, np.zeros(4), np.full(4, 30.0)], axis=-1)[None]
        cand = prev.copy()
        cand[0, 2, 0] += 2.4  # UAV 2 at UAV 3
        flown = safe_waypoints(prev, cand, SafetyLimits(2.4, sep, 10.0))
        d = np.linalg.norm(flown[:, :, None] - flown[:, None], axis=-1)[0]
        assert d[np.triu_indices(4, 1)].min() >= sep * (1 - 1e-9), sep
