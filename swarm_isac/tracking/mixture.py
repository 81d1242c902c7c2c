"""A labelled Gaussian mixture (one environment's PHD intensity) and its reduction: pruning,
merging and capping (Vo & Ma, "The Gaussian mixture probability hypothesis density filter",
IEEE Trans. SP 54(11), 2006, Table II).

Per environment: the number of components J varies from slot to slot and from environment
to environment, and merging is greedy, so a mixture is one environment's; the operations
are vectorised over its components.

The reduction follows Stone Soup's ``GaussianMixtureReducer`` (the project's test reference)
where it departs from Table II, each departure a named option of ``MixtureReduction``:
- ``redistribute_removed_weight``: the weight pruned (and the weight capped away) is shared
  evenly among the remaining components (Table II discards it);
- ``merged_weight_cap``: a merge's weight is capped (at 1: a component is at most one
  target; Table II: no cap, ``math.inf``);
- merging is sequential: the heaviest remaining component absorbs, one at a time in order
  of increasing weight, each component within the Mahalanobis threshold of the merge so far
  (Table II tests every component against the heaviest alone). With two components merged
  per cluster the two agree.
Labels: a merge keeps the heaviest's label; where two components still share a label after
merging, the heaviest keeps it and the others get fresh ones.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

UNLABELLED = -1  # a birth component's label until the filter gives it one


@dataclass(frozen=True)
class GaussianMixture:
    """J weighted Gaussian components of an n-dimensional state (SI: m, m/s).

    weights: (J,) expected number of targets each component carries; means: (J, n);
    covs: (J, n, n); labels: (J,) int64, a track identity (``UNLABELLED`` for births not
    yet labelled)."""

    weights: np.ndarray
    means: np.ndarray
    covs: np.ndarray
    labels: np.ndarray

    @classmethod
    def empty(cls, state_dim: int = 6) -> GaussianMixture:
        """A mixture of no components of ``state_dim`` dimensions."""
        return cls(np.zeros(0), np.zeros((0, state_dim)), np.zeros((0, state_dim, state_dim)),
                   np.zeros(0, dtype=np.int64))  # fmt: skip

    def __len__(self) -> int:
        return self.weights.shape[0]

    def take(self, index: np.ndarray) -> GaussianMixture:
        """The components at ``index`` (int array or (J,) bool mask), in that order."""
        return GaussianMixture(self.weights[index], self.means[index], self.covs[index],
                               self.labels[index])  # fmt: skip

    def with_weights(self, weights: np.ndarray) -> GaussianMixture:
        """The same components with ``weights`` (J,)."""
        return GaussianMixture(weights, self.means, self.covs, self.labels)

    @staticmethod
    def concatenate(*mixtures: GaussianMixture) -> GaussianMixture:
        """The union of ``mixtures``' components, in order."""
        return GaussianMixture(*(np.concatenate([getattr(mx, name) for mx in mixtures])
                                 for name in ("weights", "means", "covs", "labels")))  # fmt: skip


class LabelSource:
    """Fresh track labels 0, 1, 2, ... (one source per environment)."""

    def __init__(self) -> None:
        self._counter = itertools.count()

    def fresh(self, count: int) -> np.ndarray:
        """``count`` new labels, (count,) int64."""
        return np.fromiter(self._counter, dtype=np.int64, count=count)

    def label(self, mixture: GaussianMixture) -> GaussianMixture:
        """``mixture`` with a fresh label on each ``UNLABELLED`` component."""
        unlabelled = mixture.labels == UNLABELLED
        labels = mixture.labels.copy()
        labels[unlabelled] = self.fresh(int(unlabelled.sum()))
        return GaussianMixture(mixture.weights, mixture.means, mixture.covs, labels)


@dataclass(frozen=True)
class MixtureReduction:
    """Vo & Ma's Table II parameters and Stone Soup's options (module docstring).

    prune_threshold: T, components lighter than it are dropped; merge_threshold: U, the
    squared Mahalanobis distance under which two components merge; max_components: J_max."""

    prune_threshold: float = 1e-5
    merge_threshold: float = 4.0
    max_components: int = 100
    redistribute_removed_weight: bool = True
    merged_weight_cap: float = 1.0


def _share(weights: np.ndarray, removed: float, redistribute: bool) -> np.ndarray:
    """``weights`` (J,) with ``removed`` shared evenly among them when ``redistribute``."""
    return weights + removed / weights.shape[0] if redistribute and weights.size else weights


def prune(mixture: GaussianMixture, threshold: float, redistribute: bool) -> GaussianMixture:
    """Table II, step 2 (pruning): the components of weight >= ``threshold``."""
    keep = mixture.weights >= threshold
    kept = mixture.take(keep)
    removed = float(mixture.weights[~keep].sum())
    return kept.with_weights(_share(kept.weights, removed, redistribute))


def merge_pair(
    w1: float, m1: np.ndarray, p1: np.ndarray, w2: float, m2: np.ndarray, p2: np.ndarray,
    weight_cap: float,
) -> tuple[float, np.ndarray, np.ndarray]:  # fmt: skip
    """Table II, step 4 for two components (moment matching): w = w1 + w2 (capped at
    ``weight_cap``), m = (w1 m1 + w2 m2) / w, P = (w1 P1 + w2 P2) / w + w1 w2 / w^2
    (m1 - m2)(m1 - m2)^T. m: (n,); P: (n, n)."""
    total = w1 + w2
    a1, a2 = w1 / total, w2 / total
    delta = m1 - m2
    cov = a1 * p1 + a2 * p2 + a1 * a2 * np.outer(delta, delta)
    return min(total, weight_cap), a1 * m1 + a2 * m2, cov


def merge(mixture: GaussianMixture, threshold: float, weight_cap: float) -> GaussianMixture:
    """Table II, steps 3-5 (merging), sequential (module docstring): the merged mixture,
    heaviest cluster first, each with its heaviest component's label.

    A component i joins the merge (m, P, w) when (m_i - m)^T P_i^+ (m_i - m) < ``threshold``
    (P_i^+ the pseudo-inverse, as Stone Soup's ``SquaredMahalanobis``). Each remaining
    component is tested once, against the merge as it stands when its turn comes; between
    two merges the tests are one vectorised pass."""
    inv_covs = np.linalg.pinv(mixture.covs)
    order = list(np.argsort(mixture.weights, kind="stable"))  # increasing weight
    out: list[tuple[float, np.ndarray, np.ndarray, int]] = []
    while order:
        best = order.pop()
        w, m, p = mixture.weights[best], mixture.means[best], mixture.covs[best]
        rest = np.asarray(order, dtype=int)
        merged = np.zeros(rest.size, dtype=bool)
        start = 0
        while start < rest.size:
            delta = mixture.means[rest[start:]] - m
            dist = np.einsum("ki,kij,kj->k", delta, inv_covs[rest[start:]], delta)
            hits = np.flatnonzero(dist < threshold)
            if hits.size == 0:
                break
            k = start + hits[0]
            w, m, p = merge_pair(w, m, p, mixture.weights[rest[k]], mixture.means[rest[k]],
                                 mixture.covs[rest[k]], weight_cap)  # fmt: skip
            merged[k] = True
            start = k + 1
        order = list(rest[~merged])
        out.append((w, m, p, int(mixture.labels[best])))
    if not out:
        return mixture
    weights, means, covs, labels = zip(*out, strict=True)
    return GaussianMixture(np.array(weights), np.stack(means), np.stack(covs),
                           np.array(labels, dtype=np.int64))  # fmt: skip


def relabel_duplicates(mixture: GaussianMixture, labels: LabelSource) -> GaussianMixture:
    """Where components share a label, the heaviest keeps it and the others get fresh labels
    (from ``labels``), in order of decreasing weight."""
    order = np.argsort(-mixture.weights, kind="stable")
    _, first = np.unique(mixture.labels[order], return_index=True)
    duplicate = np.ones(len(mixture), dtype=bool)
    duplicate[first] = False
    if not duplicate.any():
        return mixture
    new = mixture.labels.copy()
    new[order[duplicate]] = labels.fresh(int(duplicate.sum()))
    return GaussianMixture(mixture.weights, mixture.means, mixture.covs, new)


def cap(mixture: GaussianMixture, max_components: int, redistribute: bool) -> GaussianMixture:
    """Table II, step 6: the ``max_components`` heaviest components, heaviest first."""
    if len(mixture) <= max_components:
        return mixture
    order = np.argsort(-mixture.weights, kind="stable")
    kept = mixture.take(order[:max_components])
    removed = float(mixture.weights[order[max_components:]].sum())
    return kept.with_weights(_share(kept.weights, removed, redistribute))


def reduce_mixture(
    mixture: GaussianMixture, reduction: MixtureReduction, labels: LabelSource
) -> GaussianMixture:
    """Table II: prune, merge (and make the labels unique), cap."""
    redistribute = reduction.redistribute_removed_weight
    if len(mixture) == 0:
        return mixture
    mixture = prune(mixture, reduction.prune_threshold, redistribute)
    if len(mixture) > 1:
        mixture = merge(mixture, reduction.merge_threshold, reduction.merged_weight_cap)
        mixture = relabel_duplicates(mixture, labels)
    return cap(mixture, reduction.max_components, redistribute)
