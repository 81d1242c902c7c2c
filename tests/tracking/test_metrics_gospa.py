"""GOSPA (tracking/metrics.py) against Stone Soup's GOSPAMetric, the reference."""

from __future__ import annotations

import datetime

import numpy as np
import pytest

from swarm_isac.tracking.metrics import cutoff_costs, gospa

stonesoup = pytest.importorskip("stonesoup")
from stonesoup.measures import Euclidean  # noqa: E402
from stonesoup.metricgenerator.ospametric import GOSPAMetric  # noqa: E402
from stonesoup.types.state import State  # noqa: E402

NOW = datetime.datetime(2026, 1, 1)


def reference(truths: np.ndarray, estimates: np.ndarray, cutoff: float) -> dict[str, float]:
    """Stone Soup's GOSPA (alpha 2, p 2) of one slot: truths (N, 3), estimates (M, 3).
    Both empty, Stone Soup finds no slot: GOSPA 0 by definition."""
    if len(truths) == len(estimates) == 0:
        return dict.fromkeys(("distance", "localisation", "missed", "false"), 0.0)
    metric = GOSPAMetric(c=cutoff, p=2, measure=Euclidean(mapping=[0, 1, 2]))
    as_states = [
        [State(point[:, None], timestamp=NOW) for point in pts] for pts in (estimates, truths)
    ]
    single, _ = metric.compute_gospa_metric(*as_states)
    return {k: float(v) for k, v in single.value.items()}


def random_cases(rng: np.random.Generator, count: int, cutoff: float):
    """(truths (N, 3), estimates (M, 3)) pairs: empty sets, more truths than estimates and
    the reverse, estimates near their truths and beyond the cut-off."""
    for case in range(count):
        n, m = rng.integers(0, 6, size=2)
        if case % 7 == 0:
            n = 0
        if case % 11 == 0:
            m = 0
        truths = rng.uniform(-100.0, 100.0, size=(n, 3))
        near = truths[: min(n, m)] + rng.normal(
            0.0, cutoff * rng.uniform(0.05, 1.5), (min(n, m), 3)
        )
        far = rng.uniform(-100.0, 100.0, size=(m - min(n, m), 3))
        yield truths, rng.permutation(np.concatenate([near, far]))


@pytest.mark.parametrize("cutoff", [5.0, 20.0])
def test_gospa_equals_stone_soup_with_its_three_parts(cutoff):
    rng = np.random.default_rng(25)
    cases = list(random_cases(rng, 300, cutoff))
    n_max = max(max(len(t), len(e)) for t, e in cases)
    truths, estimates = np.zeros((len(cases), n_max, 3)), np.zeros((len(cases), n_max, 3))
    t_mask, e_mask = np.zeros((len(cases), n_max), bool), np.zeros((len(cases), n_max), bool)
    for row, (t, e) in enumerate(cases):
        truths[row, : len(t)], t_mask[row, : len(t)] = t, True
        estimates[row, : len(e)], e_mask[row, : len(e)] = e, True
    ours = gospa(truths, estimates, cutoff, 2.0, t_mask, e_mask)
    worst = 0.0
    kinds = {"empty": 0, "more truths": 0, "more estimates": 0, "beyond c": 0}
    for row, (t, e) in enumerate(cases):
        ref = reference(t, e, cutoff)
        for name in ("distance", "localisation", "missed", "false"):
            diff = abs(getattr(ours, name)[row] - ref[name])
            worst = max(worst, diff)
            assert diff < 1e-9, (row, name, getattr(ours, name)[row], ref[name])
        kinds["empty"] += min(len(t), len(e)) == 0
        kinds["more truths"] += len(t) > len(e)
        kinds["more estimates"] += len(e) > len(t)
        kinds["beyond c"] += ours.assigned[row] < min(len(t), len(e))
    assert min(kinds.values()) >= 20, kinds  # every kind of case is exercised
    assert ours.localisation.max() > 0 and ours.missed.max() > 0 and ours.false.max() > 0


def test_gospa_parts_by_hand():
    """One truth at the origin; an estimate 3 m off, another beyond c; a second truth
    unmatched: loc 9, missed c^2/2, false c^2/2."""
    truths = np.array([[[0.0, 0.0, 0.0], [50.0, 0.0, 0.0]]])
    estimates = np.array([[[3.0, 0.0, 0.0], [0.0, -80.0, 0.0]]])
    out = gospa(truths, estimates, cutoff=10.0)
    assert out.localisation[0] == pytest.approx(9.0)
    assert out.missed[0] == pytest.approx(50.0) and out.false[0] == pytest.approx(50.0)
    assert out.distance[0] == pytest.approx(np.sqrt(109.0))
    assert out.assigned[0] == 1


def test_no_estimates_cost_half_c_squared_per_truth_and_masks_hide_padding():
    truths = np.array([[[0.0, 0.0, 0.0], [1.0, 2.0, 3.0], [9e9, 9e9, 9e9]]])
    estimates = np.zeros((1, 1, 3))
    out = gospa(truths, estimates, 4.0, truth_mask=[[True, True, False]], estimate_mask=[[False]])
    assert out.distance[0] == pytest.approx(np.sqrt(2 * 16.0 / 2))
    assert out.missed[0] == pytest.approx(16.0) and out.false[0] == 0.0


def test_cutoff_costs_shape_and_cap():
    costs = cutoff_costs(np.zeros((2, 3, 3)), np.full((2, 4, 3), 10.0), cutoff=5.0, p=2.0)
    assert costs.shape == (2, 3, 4)
    np.testing.assert_array_equal(costs, 25.0)
