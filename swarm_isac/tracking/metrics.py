"""Multi-target metrics: GOSPA (Rahmathullah, Garcia-Fernandez and Svensson, "Generalized
optimal sub-pattern assignment metric", FUSION 2017, arXiv:1601.05585).

Batched over a leading axis of B environments (slots of one environment, or both): each row
holds up to N truths and M estimates, padded, with masks saying which are real. The cost
matrices are computed for the whole batch at once; the optimal assignment is one Hungarian
assignment per row (``scipy.optimize.linear_sum_assignment``), on the real points only.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.optimize import linear_sum_assignment


class Gospa(NamedTuple):
    """GOSPA of B rows, each (B,). ``distance`` in the points' unit (m for positions); the
    three parts in that unit to the power p, summing to distance^p (Stone Soup's split):
    ``localisation`` = sum of d^p over the assigned pairs closer than c, ``missed`` =
    c^p / 2 per truth left unassigned, ``false`` = c^p / 2 per estimate left unassigned.
    ``assigned`` (B,) int: how many pairs closer than c the optimal assignment holds;
    ``matched`` (B, N) int: the estimate each truth is assigned to closer than c (-1: none)."""

    distance: np.ndarray
    localisation: np.ndarray
    missed: np.ndarray
    false: np.ndarray
    assigned: np.ndarray
    matched: np.ndarray


def cutoff_costs(truths: np.ndarray, estimates: np.ndarray, cutoff: float, p: float) -> np.ndarray:
    """The cut-off base distances to the power p, d^(c)(x, y)^p = min(||x - y||, c)^p, of
    every truth (B, N, d) against every estimate (B, M, d): (B, N, M); the GOSPA paper's
    cut-off distance (its Definition 1). A pair at c or more costs what leaving both
    unassigned costs with alpha = 2."""
    diff = truths[:, :, None, :] - estimates[:, None, :, :]
    return np.minimum(np.linalg.norm(diff, axis=-1), cutoff) ** p


def gospa(
    truths: np.ndarray,
    estimates: np.ndarray,
    cutoff: float,
    p: float = 2.0,
    truth_mask: np.ndarray | None = None,
    estimate_mask: np.ndarray | None = None,
) -> Gospa:
    """GOSPA with alpha = 2 in its assignment form (the GOSPA paper's Proposition 1), per
    row.

    d_p^(c,2)(X, Y) = (min over assignments gamma of sum_{(i,j) in gamma} d(x_i, y_j)^p
    + c^p / 2 (|X| + |Y| - 2 |gamma|))^(1/p), the assigned pairs closer than c.
    truths: (B, N, d); estimates: (B, M, d), the same unit (m for positions); cutoff c > 0;
    p >= 1; masks (B, N) and (B, M) bool, True for a real point (default: all real).
    Returns ``Gospa``, each field (B,) but ``matched`` (B, N).
    """
    b, n, m = truths.shape[0], truths.shape[1], estimates.shape[1]
    t_mask = np.ones((b, n), bool) if truth_mask is None else np.asarray(truth_mask, bool)
    e_mask = np.ones((b, m), bool) if estimate_mask is None else np.asarray(estimate_mask, bool)
    costs = cutoff_costs(truths, estimates, cutoff, p)
    dummy = cutoff**p / 2.0
    localisation = np.zeros(b)
    assigned = np.zeros(b, dtype=int)
    matched = np.full((b, n), -1)
    for row in np.flatnonzero(t_mask.any(axis=1) & e_mask.any(axis=1)):
        truth_at, estimate_at = np.flatnonzero(t_mask[row]), np.flatnonzero(e_mask[row])
        cost = costs[row][np.ix_(truth_at, estimate_at)]
        rows, cols = linear_sum_assignment(cost)
        pair_costs = cost[rows, cols]
        real = pair_costs < cutoff**p
        localisation[row] = pair_costs[real].sum()
        assigned[row] = real.sum()
        matched[row, truth_at[rows[real]]] = estimate_at[cols[real]]
    missed = dummy * (t_mask.sum(axis=1) - assigned)
    false = dummy * (e_mask.sum(axis=1) - assigned)
    distance = (localisation + missed + false) ** (1.0 / p)
    return Gospa(distance, localisation, missed, false, assigned, matched)
