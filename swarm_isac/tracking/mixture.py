"""A labelled Gaussian mixture (one environment's PHD intensity) and its reduction: pruning,
merging and capping (Vo & Ma, "The Gaussian mixture probability hypothesis density filter",
IEEE Trans. SP 54(11), 2006, Table II).

Per environment: the number of components J varies from slot to slot and from environment
to environment, so a mixture is one environment's; the operations are vectorised over its
components. Merging, greedy and sequential, is vectorised over the environments too
(``merge_all``, ``reduce_mixtures``: each step of the merge, one pass over every mixture).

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
MERGE_BLOCK = 64  # merge_all: mixtures whose pairs are bounded in one Gram product
BOUND_DIMS = 3  # merge_all's bound: the leading block of the state (the position)
BORDER = 1e-3  # merge_all: a distance within this share of U is tested with P^+ itself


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


def prune(
    mixture: GaussianMixture, threshold: float, redistribute: bool, pruned: float = 0.0
) -> GaussianMixture:
    """Table II, step 2 (pruning): the components of weight >= ``threshold``; ``pruned``:
    the weight of components already pruned (``gmphd.phd_update``'s prune_threshold),
    shared out with the rest."""
    keep = mixture.weights >= threshold
    kept = mixture.take(keep)
    removed = float(mixture.weights[~keep].sum()) + pruned
    return kept.with_weights(_share(kept.weights, removed, redistribute))


def merge_pair(
    w1: float, m1: np.ndarray, p1: np.ndarray, w2: float, m2: np.ndarray, p2: np.ndarray,
    weight_cap: float,
) -> tuple[float, np.ndarray, np.ndarray]:  # fmt: skip
    """Table II, step 4 for two components (moment matching): w = w1 + w2 (capped at
    ``weight_cap``), m = (w1 m1 + w2 m2) / w, P = (w1 P1 + w2 P2) / w + w1 w2 / w^2
    (m1 - m2)(m1 - m2)^T. m: (n,); P: (n, n); or G pairs at once: w (G,), m (G, n),
    P (G, n, n)."""
    total = w1 + w2
    a1, a2 = w1 / total, w2 / total
    delta = m1 - m2
    c1, c2, c12 = (np.asarray(a)[..., None, None] for a in (a1, a2, a1 * a2))
    cov = c1 * p1 + c2 * p2 + c12 * np.einsum("...i,...j->...ij", delta, delta)
    v1, v2 = np.asarray(a1)[..., None], np.asarray(a2)[..., None]
    return np.minimum(total, weight_cap), v1 * m1 + v2 * m2, cov


def merge(mixture: GaussianMixture, threshold: float, weight_cap: float) -> GaussianMixture:
    """Table II, steps 3-5 (merging), sequential (module docstring): the merged mixture,
    heaviest cluster first, each with its heaviest component's label.

    A component i joins the merge (m, P, w) when (m_i - m)^T P_i^+ (m_i - m) < ``threshold``
    (P_i^+ the pseudo-inverse, as Stone Soup's ``SquaredMahalanobis``). Each remaining
    component is tested once, in order of increasing weight, against the merge as it
    stands when its turn comes (``merge_all`` does it, one mixture among many)."""
    return merge_all([mixture], threshold, weight_cap)[0]


def merge_all(
    mixtures: list[GaussianMixture], threshold: float, weight_cap: float
) -> list[GaussianMixture]:
    """``merge`` of each of B mixtures, all at once: the mixtures padded to the largest J
    (B, J, ...), each one's components in order of increasing weight; each round takes
    every mixture's heaviest remaining component, and each step of a round tests all the
    others of every mixture still merging against its merge so far (one vectorised pass),
    merging the first that passes (the lightest from where the last one was found).

    Most rounds merge nothing: their heaviest has no component within the threshold of its
    own mean. Those are found for every component at once (``_head_passes``), and every
    such round before the next one that merges is done in one step. The first tests come
    from a bounded Gram product (``_head_passes``), a merging round's later ones through
    ``_near``'s bound, and both end in ``_Inverses.passes``: the clusters are the rule's."""
    b = len(mixtures)
    sizes = np.array([len(mx) for mx in mixtures], dtype=int)
    if b == 0 or sizes.max() <= 1:
        return list(mixtures)
    j, n = int(sizes.max()), mixtures[int(np.argmax(sizes))].means.shape[1]
    weights, labels = np.zeros((b, j)), np.zeros((b, j), dtype=np.int64)
    means, covs = np.zeros((b, j, n)), np.broadcast_to(np.eye(n), (b, j, n, n)).copy()
    valid = np.arange(j)[None] < sizes[:, None]  # (B, J): not yet merged into a cluster
    for env, mx in enumerate(mixtures):
        order = np.argsort(mx.weights, kind="stable")  # increasing weight
        size = sizes[env]
        weights[env, :size], means[env, :size] = mx.weights[order], mx.means[order]
        covs[env, :size], labels[env, :size] = mx.covs[order], mx.labels[order]
    inverses = _Inverses(covs)
    traces = np.trace(covs[..., :BOUND_DIMS, :BOUND_DIMS], axis1=-2, axis2=-1)
    at = np.arange(j)
    head = np.zeros((b, j), dtype=bool)  # a cluster's heaviest: the cluster is stored there
    out_w, out_m, out_p = weights.copy(), means.copy(), covs.copy()
    pair_env, pair_head, pair_other = _head_passes(means, inverses, valid, threshold)
    while valid.any():
        # a round whose heaviest finds no component passing against its own mean (its first
        # test) merges nothing: every such round before the next that does is done at once
        live = valid[pair_env, pair_other] & valid[pair_env, pair_head]
        merging = np.zeros((b, j), dtype=bool)
        merging[pair_env[live], pair_head[live]] = True
        top = np.where(merging.any(axis=1), j - 1 - np.argmax(merging[:, ::-1], axis=1), -1)
        alone = valid & (at[None] > top[:, None])
        head |= alone
        valid &= ~alone
        rows = np.flatnonzero(top >= 0)
        if rows.size == 0:
            break
        best = top[rows]  # the heaviest left in each, with a component to merge
        w, m, p = weights[rows, best], means[rows, best], covs[rows, best]
        valid[rows, best] = False
        start, going = np.zeros(rows.size, dtype=int), np.ones(rows.size, dtype=bool)
        while going.any():
            live = np.flatnonzero(going)
            env, s0 = rows[live], int(start[live].min())  # positions before s0: all tested
            hit = _passing(means, inverses, traces, valid, env, s0, m[live], threshold)
            hit &= at[None, s0:] >= start[live, None]
            found = hit.any(axis=1)
            going[live[~found]] = False
            if not found.any():
                break
            k, into, env = s0 + np.argmax(hit, axis=1)[found], live[found], env[found]
            w[into], m[into], p[into] = merge_pair(
                w[into], m[into], p[into], weights[env, k], means[env, k], covs[env, k], weight_cap
            )
            valid[env, k] = False
            start[into] = k + 1
        head[rows, best] = True
        out_w[rows, best], out_m[rows, best], out_p[rows, best] = w, m, p
    merged = []
    for env, mx in enumerate(mixtures):
        keep = np.flatnonzero(head[env])[::-1]  # the clusters, heaviest first
        merged.append(GaussianMixture(out_w[env, keep], out_m[env, keep], out_p[env, keep],
                                      labels[env, keep]) if keep.size else mx)  # fmt: skip
    return merged


class _Inverses:
    """The merge test's d^T P^+ d < U for padded components' covariances P (B, J, n, n).
    P^+ (the pseudo-inverse, Stone Soup's) is P^-1 for a positive-definite P: each
    component's P^-1 (LU, several times cheaper than the SVD of P^+) is computed when a test
    first needs it, and only a distance within ``BORDER`` of U is computed again with P^+
    (the two differ by about cond(P) eps, far less than that), so the decisions are P^+'s."""

    def __init__(self, covs: np.ndarray) -> None:
        self.covs, self.inv = covs, np.empty_like(covs)
        self.have = np.zeros(covs.shape[:2], dtype=bool)

    def ensure(self, env: np.ndarray, index: np.ndarray) -> None:
        """Compute P^-1 of components ``index`` of mixtures ``env`` (both (G,) int) that lack
        it, each once."""
        lacking = ~self.have[env, index]
        if lacking.any():
            j = self.have.shape[1]
            env, index = np.divmod(np.unique(env[lacking] * j + index[lacking]), j)
            self.inv[env, index] = np.linalg.inv(self.covs[env, index])
            self.have[env, index] = True

    def passes(
        self, delta: np.ndarray, env: np.ndarray, index: np.ndarray, threshold: float
    ) -> np.ndarray:
        """delta^T P^+ delta < ``threshold`` for differences ``delta`` (G, n) of components
        ``index`` of mixtures ``env`` (both (G,) int): (G,) bool."""
        self.ensure(env, index)
        dist = np.einsum("ki,kij,kj->k", delta, self.inv[env, index], delta)
        close = np.abs(dist - threshold) <= BORDER * threshold
        if close.any():
            pinv = np.linalg.pinv(self.covs[env[close], index[close]])
            dist[close] = np.einsum("ki,kij,kj->k", delta[close], pinv, delta[close])
        return dist < threshold


def _near(delta: np.ndarray, traces: np.ndarray, threshold: float) -> np.ndarray:
    """Which differences of means ``delta`` (..., n) can pass the merge test of components
    whose position-block traces are ``traces`` (...): a necessary condition, (...) bool. For
    a positive-definite P, d^T P^-1 d >= d_1^T P_11^-1 d_1 (the leading block, the marginal)
    >= |d_1|^2 / lambda_max(P_11) >= |d_1|^2 / trace(P_11)."""
    lead = delta[..., :BOUND_DIMS]
    return np.einsum("...i,...i->...", lead, lead) < threshold * traces


def _head_passes(
    means: np.ndarray, inverses: _Inverses, valid: np.ndarray, threshold: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every pair of components (h, i), i lighter than h, of padded mixtures (B, J, ...) in
    order of increasing weight, where i passes ``merge``'s test against h's own mean: three
    (P,) int arrays, the mixture, h and i.

    First the position marginal, a necessary condition: d_1^T A_i d_1 <= d^T P_i^-1 d with
    A_i = (P_i,11)^-1, the 3 x 3 position block's inverse. Per block of mixtures, every
    pair's d_1^T A_i d_1 (d_1 = c_h - c_i, the positions taken about their mixture's centre)
    comes from one Gram product: [c_h c_h^T (its upper triangle), c_h, 1] . [A_i (off the
    diagonal twice), -2 A_i c_i, c_i^T A_i c_i]. Its terms sum in size to at most
    max|A_i| (|c_h|_1 + |c_i|_1)^2, and the product's rounding to 10 eps of that; only the
    pairs under U (1 + ``BORDER``: P^-1 is not P^+) plus 1e-12 of that bound (taken with
    the mixture's largest |c_h|_1) are tested exactly (``_Inverses.passes``)."""
    found: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    dims = min(BOUND_DIMS, means.shape[-1])
    upper = np.triu_indices(dims)
    twice = np.where(upper[0] == upper[1], 1.0, 2.0)
    for start in range(0, means.shape[0], MERGE_BLOCK):
        block = slice(start, start + MERGE_BLOCK)
        ok = valid[block]
        lead = inverses.covs[block, :, :dims, :dims]
        a = np.linalg.inv(np.where(ok[..., None, None], lead, np.eye(dims)))  # (b, J, 3, 3)
        pos = np.where(ok[..., None], means[block, :, :dims], 0.0)
        centre = pos.sum(axis=1) / np.maximum(ok.sum(axis=1), 1)[:, None]
        c = np.where(ok[..., None], pos - centre[:, None], 0.0)  # (b, J, 3) m
        ac = (a @ c[..., None])[..., 0]  # A_i c_i
        own = np.einsum("bjn,bjn->bj", c, ac)[..., None]  # c_i^T A_i c_i
        head = np.concatenate([c[..., upper[0]] * c[..., upper[1]], c, np.ones_like(own)], -1)
        other = np.concatenate([a[..., upper[0], upper[1]] * twice, -2.0 * ac, own], -1)
        dist = head @ np.swapaxes(other, -1, -2)  # (b, J_h, J_i)
        l1 = np.abs(c).sum(axis=-1)  # |c|_1, (b, J)
        spread = l1.max(axis=1, keepdims=True) + l1
        slack = 1e-12 * np.abs(a).max(axis=(-2, -1)) * spread * spread + 1e-12  # (b, J_i)
        env, h, i = np.nonzero(dist < (threshold * (1.0 + BORDER) + slack)[:, None, :])
        keep = (i < h) & ok[env, h] & ok[env, i]
        env, h, i = env[keep] + start, h[keep], i[keep]
        exact = inverses.passes(means[env, i] - means[env, h], env, i, threshold)
        found.append((env[exact], h[exact], i[exact]))
    return tuple(np.concatenate(parts) for parts in zip(*found, strict=True))


def _passing(
    means: np.ndarray, inverses: _Inverses, traces: np.ndarray, valid: np.ndarray,
    env: np.ndarray, s0: int, m: np.ndarray, threshold: float,
) -> np.ndarray:  # fmt: skip
    """Which remaining components at positions s0.. of mixtures ``env`` (G,) pass the merge
    test against their merge's mean ``m`` (G, n): (G, J - s0) bool (``merge``'s rule; only
    those within ``_near``'s bound are tested exactly)."""
    delta = means[env, s0:] - m[:, None]  # (G, J - s0, n)
    hit = valid[env, s0:] & _near(delta, traces[env, s0:], threshold)
    g, c = np.nonzero(hit)
    near = delta[g, c]
    hit[g, c] = inverses.passes(near, env[g], s0 + c, threshold)
    return hit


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
    mixture: GaussianMixture, reduction: MixtureReduction, labels: LabelSource,
    pruned: float = 0.0,
) -> GaussianMixture:  # fmt: skip
    """Table II: prune, merge (and make the labels unique), cap. ``pruned``: see ``prune``."""
    return reduce_mixtures([mixture], reduction, [labels], [pruned])[0]


def reduce_mixtures(
    mixtures: list[GaussianMixture], reduction: MixtureReduction, labels: list[LabelSource],
    pruned: list[float],
) -> list[GaussianMixture]:  # fmt: skip
    """``reduce_mixture`` of each of B mixtures (each with its own label source and pruned
    weight), merged all at once (``merge_all``)."""
    redistribute = reduction.redistribute_removed_weight
    kept = [prune(mx, reduction.prune_threshold, redistribute, gone) if len(mx) else mx
            for mx, gone in zip(mixtures, pruned, strict=True)]  # fmt: skip
    merged = merge_all(kept, reduction.merge_threshold, reduction.merged_weight_cap)
    return [cap(relabel_duplicates(mx, source) if len(mx) > 1 else mx, reduction.max_components,
                redistribute) for mx, source in zip(merged, labels, strict=True)]  # fmt: skip
