"""The GM-PHD components one by one: update (per-component p_D), mixture reduction, births,
track extraction."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from swarm_isac.tracking.birth import edge_birth, measurement_birth
from swarm_isac.tracking.extract import ExtractionRules, TrackBook, TrackExtractor
from swarm_isac.tracking.gmphd import (
    GATE,
    gaussian_log_likelihood,
    phd_predict,
    phd_update,
    phd_update_all,
)
from swarm_isac.tracking.measurement import measure, measurement_jacobian, wrap_angles
from swarm_isac.tracking.mixture import (
    UNLABELLED,
    GaussianMixture,
    LabelSource,
    MixtureReduction,
    cap,
    merge,
    merge_all,
    merge_pair,
    prune,
    reduce_mixture,
    reduce_mixtures,
    relabel_duplicates,
)
from swarm_isac.tracking.motion import process_noise, transition_matrix

BS = np.array([0.0, 0.0, 10.0])
PSI = np.diag([1.0, 1e-4, 1e-4, 0.25])


def two_components() -> GaussianMixture:
    means = np.array([[300.0, 200.0, 100.0, 1.0, 2.0, 0.0], [400.0, -100.0, 80.0, 0.0, 3.0, 1.0]])
    covs = np.stack([np.diag([4.0, 4.0, 4.0, 1.0, 1.0, 1.0]), np.diag([9.0] * 3 + [2.0] * 3)])
    return GaussianMixture(np.array([0.8, 0.6]), means, covs, np.array([3, 7]))


def test_update_weights_follow_proposition_2_with_a_p_d_per_component():
    """The weights by hand: missed (1 - p_D,j) w_j; detected p_D,j w_j q_j(z) / (kappa +
    sum_l p_D,l w_l q_l(z)), q from scipy on the linearised innovation."""
    prior = two_components()
    p_d = np.array([0.9, 0.4])
    kappa = 1e-7
    truth = prior.means + np.array([1.0, -1.0, 0.5, 0.0, 0.0, 0.0])
    z = np.concatenate([measure(truth, BS), [[500.0, 1.0, 0.2, 3.0]]])  # two echoes, clutter
    post, explained = phd_update(prior, z, np.broadcast_to(PSI, (3, 4, 4)), BS, p_d, kappa)
    assert len(post) == 2 * 3 + 2
    np.testing.assert_allclose(post.weights[-2:], (1 - p_d) * prior.weights)
    np.testing.assert_array_equal(post.labels, np.tile(prior.labels, 4))
    q = np.empty((2, 3))
    for j in range(2):
        h = measurement_jacobian(prior.means[j], BS)
        s = h @ prior.covs[j] @ h.T + PSI
        for k in range(3):
            r = wrap_angles(z[k] - measure(prior.means[j], BS))
            q[j, k] = multivariate_normal.pdf(r, np.zeros(4), s)
    num = (p_d * prior.weights)[:, None] * q
    expected = num / (kappa + num.sum(axis=0))
    np.testing.assert_allclose(post.weights[:6].reshape(3, 2).T, expected, rtol=1e-10, atol=1e-300)
    np.testing.assert_allclose(explained, expected.sum(axis=0), rtol=1e-10)
    assert explained[0] > 0.99 and explained[1] > 0.99 and explained[2] < 1e-6
    # the detected copy of component j moved towards its echo, the missed copy did not
    prior_error = np.linalg.norm(prior.means[0, :3] - truth[0, :3])
    assert np.linalg.norm(post.means[0, :3] - truth[0, :3]) < 0.8 * prior_error
    np.testing.assert_array_equal(post.means[-2:], prior.means)


def test_scalar_and_constant_per_component_p_d_agree_and_no_measurements_leave_missed():
    prior = two_components()
    z = measure(prior.means, BS)
    psi = np.broadcast_to(PSI, (2, 4, 4))
    a, _ = phd_update(prior, z, psi, BS, 0.7, 1e-6)
    b, _ = phd_update(prior, z, psi, BS, np.full(2, 0.7), 1e-6)
    np.testing.assert_array_equal(a.weights, b.weights)
    none, explained = phd_update(prior, np.zeros((0, 4)), np.zeros((0, 4, 4)), BS, 0.7, 1e-6)
    np.testing.assert_allclose(none.weights, 0.3 * prior.weights)
    assert explained.shape == (0,)


def test_log_likelihood_survives_a_tiny_range_variance():
    """With the CRB's ~1e-9 m^2 range variance the density is ~1e4 per metre: finite logs."""
    s = np.diag([1e-9, 1e-8, 1e-8, 1e-6])
    r = np.array([1e-3, 0.0, 0.0, 0.0])  # 30 sigma off: a density that underflows
    log_q = gaussian_log_likelihood(r, s)
    assert np.isfinite(log_q) and log_q < -400
    assert gaussian_log_likelihood(np.zeros(4), s) == pytest.approx(
        multivariate_normal.logpdf(np.zeros(4), np.zeros(4), s)
    )


def test_predict_scales_by_p_s_and_propagates_with_f_q():
    prior = two_components()
    f, q = transition_matrix(0.5), process_noise(0.5, 0.1)
    pred = phd_predict(prior, f, q, 0.95)
    np.testing.assert_allclose(pred.weights, 0.95 * prior.weights)
    np.testing.assert_allclose(pred.means[:, :3], prior.means[:, :3] + 0.5 * prior.means[:, 3:])
    np.testing.assert_allclose(pred.covs[0], f @ prior.covs[0] @ f.T + q)
    np.testing.assert_array_equal(pred.labels, prior.labels)


def test_merge_pair_matches_moments_and_caps_the_weight():
    m1, m2 = np.array([0.0, 0.0]), np.array([2.0, 0.0])
    p1, p2 = np.eye(2), 2.0 * np.eye(2)
    w, m, p = merge_pair(0.75, m1, p1, 0.25, m2, p2, weight_cap=np.inf)
    assert w == 1.0
    np.testing.assert_allclose(m, [0.5, 0.0])
    # E[x x^T] - m m^T of the two-component mixture
    second = 0.75 * (p1 + np.outer(m1, m1)) + 0.25 * (p2 + np.outer(m2, m2))
    np.testing.assert_allclose(p, second - np.outer(m, m))
    assert merge_pair(0.75, m1, p1, 0.5, m2, p2, weight_cap=1.0)[0] == 1.0


def cluster_mixture() -> GaussianMixture:
    """Two clusters in 1-D-like 2-D states and one light outlier."""
    means = np.array([[0.0, 0.0], [0.5, 0.0], [100.0, 0.0], [100.3, 0.0], [50.0, 0.0]])
    return GaussianMixture(
        np.array([0.5, 0.3, 0.45, 0.2, 1e-7]),
        means,
        np.broadcast_to(np.eye(2), (5, 2, 2)).copy(),
        np.array([1, 2, 3, 3, 4]),
    )


def test_prune_merge_cap_vo_ma_options_keep_the_weight():
    """Table II's own choices (no redistribution, no cap): merging conserves the weight,
    pruning and capping drop what they remove."""
    mx = cluster_mixture()
    pruned = prune(mx, 1e-5, redistribute=False)
    assert len(pruned) == 4 and pruned.weights.sum() == pytest.approx(1.45)
    merged = merge(pruned, 4.0, weight_cap=np.inf)
    assert len(merged) == 2
    np.testing.assert_allclose(merged.weights, [0.8, 0.65])  # heaviest cluster first
    np.testing.assert_array_equal(merged.labels, [1, 3])  # the heaviest's label
    np.testing.assert_allclose(merged.means[0], [0.3 * 0.5 / 0.8, 0.0])
    capped = cap(merged, 1, redistribute=False)
    assert len(capped) == 1 and capped.weights[0] == pytest.approx(0.8)


def test_stone_soup_options_redistribute_and_cap():
    mx = cluster_mixture()
    pruned = prune(mx, 1e-5, redistribute=True)
    assert pruned.weights.sum() == pytest.approx(mx.weights.sum())
    red = reduce_mixture(mx, MixtureReduction(1e-5, 4.0, 1), LabelSource())
    assert len(red) == 1 and red.weights[0] == pytest.approx(0.8 + 0.65 + 1e-7)


def test_duplicate_labels_keep_the_heaviest():
    mx = GaussianMixture(
        np.array([0.2, 0.9, 0.4]), np.zeros((3, 2)), np.zeros((3, 2, 2)), np.array([5, 5, 5])
    )
    source = LabelSource()
    source.fresh(10)
    out = relabel_duplicates(mx, source)
    np.testing.assert_array_equal(out.labels, [11, 5, 10])


def test_labels_for_births_only():
    mx = GaussianMixture(
        np.ones(3), np.zeros((3, 2)), np.zeros((3, 2, 2)), np.array([UNLABELLED, 4, UNLABELLED])
    )
    np.testing.assert_array_equal(LabelSource().label(mx).labels, [0, 4, 1])


def test_edge_birth_flies_inward_from_the_ring():
    births = edge_birth(np.array([10.0, 20.0, 0.0]), 500.0, 120.0, 8, 15.0, 0.01, 20.0, 5.0)
    assert len(births) == 8 and (births.labels == UNLABELLED).all()
    offset = births.means[:, :2] - [10.0, 20.0]
    np.testing.assert_allclose(np.linalg.norm(offset, axis=1), 500.0)
    np.testing.assert_allclose(births.means[:, 2], 120.0)
    inward = -np.einsum("ki,ki->k", offset, births.means[:, 3:5]) / 500.0
    np.testing.assert_allclose(inward, 15.0)
    np.testing.assert_allclose(births.covs[0].diagonal(), [400.0] * 3 + [25.0] * 3)


def test_measurement_birth_inverts_h_and_discounts_explained_echoes():
    truth = np.array([[300.0, 200.0, 100.0, 1.0, 2.0, 0.5], [-200.0, 400.0, 60.0, 0, 0, 0]])
    z = measure(truth, BS)
    births = measurement_birth(
        z, np.broadcast_to(PSI, (2, 4, 4)), BS, 0.1, 50.0, explained=np.array([0.99, 0.0])
    )
    np.testing.assert_allclose(births.means[:, :3], truth[:, :3])
    np.testing.assert_allclose(measure(births.means, BS), z, atol=1e-9)  # radial v kept
    np.testing.assert_allclose(births.weights, [0.1 * 0.01, 0.1])


def labelled(weights: dict[int, float]) -> GaussianMixture:
    k = len(weights)
    means = np.arange(k, dtype=float)[:, None] * np.ones((k, 6))
    return GaussianMixture(
        np.array(list(weights.values()), float),
        means,
        np.broadcast_to(np.eye(6), (k, 6, 6)).copy(),
        np.array(list(weights.keys()), dtype=np.int64),
    )


def test_extractor_confirms_m_of_n_and_deletes_after_low_slots():
    ex = TrackExtractor(ExtractionRules(0.5, 2, 3, 0.1, 2))
    assert len(ex.step(labelled({1: 0.8, 2: 0.3}))) == 0  # one slot over: not yet
    assert len(ex.step(labelled({1: 0.3, 2: 0.3}))) == 0
    out = ex.step(labelled({1: 0.9, 2: 0.6}))  # 2 of 3 for label 1
    np.testing.assert_array_equal(out.labels, [1])
    assert out.weights[0] == pytest.approx(0.9) and out.means.shape == (1, 6)
    out = ex.step(labelled({1: 0.05, 2: 0.7}))  # 1 low once: kept; 2 confirmed
    np.testing.assert_array_equal(out.labels, [1, 2])
    out = ex.step(labelled({2: 0.7}))  # 1 gone: low twice in a row -> deleted
    np.testing.assert_array_equal(out.labels, [2])
    assert ex.confirmed == {2}


class RuleBook:
    """The extraction rules as extract's docstring states them, one label at a time."""

    def __init__(self, rules: ExtractionRules) -> None:
        self.rules, self.history, self.low_run = rules, {}, {}

    def step(self, weights: dict[int, float]) -> list[int]:
        r = self.rules
        for label in set(self.history) | set(weights):
            seen = self.history.setdefault(label, [])
            seen[:] = [*seen, weights.get(label, 0.0) >= r.confirm_threshold][-r.confirm_n :]
            if not any(seen) and label not in weights:
                del self.history[label]
        for label in list(self.low_run):
            low = weights.get(label, 0.0) < r.delete_threshold
            self.low_run[label] = self.low_run[label] + 1 if low else 0
            if self.low_run[label] >= r.delete_slots:
                del self.low_run[label]
                self.history.pop(label, None)
        for label, seen in self.history.items():
            if label not in self.low_run and sum(seen) >= r.confirm_m and label in weights:
                self.low_run[label] = 0
        return sorted(label for label in weights if label in self.low_run)


def test_a_batch_of_track_books_follows_the_rules_label_by_label():
    """TrackBook keeps B environments' books in one table; each environment's confirmed
    tracks are those of the rules applied label by label, slot after slot (labels that
    come, fade, go, come back, and share numbers across environments)."""
    rules = ExtractionRules(0.5, 2, 3, 0.1, 2)
    rng = np.random.default_rng(4)
    book, references = TrackBook(rules), [RuleBook(rules) for _ in range(3)]
    confirmed_somewhere = deleted_somewhere = 0
    for _ in range(40):
        mixtures, expected = [], []
        for reference in references:
            labels = rng.choice(12, size=rng.integers(0, 8), replace=False)
            drawn = rng.choice([0.02, 0.3, 0.7, 0.95], labels.size).tolist()
            weights = dict(zip(labels.tolist(), drawn, strict=True))
            mixtures.append(labelled(weights) if weights else GaussianMixture.empty(6))
            before = set(reference.low_run)
            expected.append(reference.step(weights))
            deleted_somewhere += len(before - set(reference.low_run))
        for out, want, mx in zip(book.step(mixtures), expected, mixtures, strict=True):
            np.testing.assert_array_equal(out.labels, want)
            at = [int(np.flatnonzero(mx.labels == label)[0]) for label in want]
            np.testing.assert_array_equal(out.means, mx.means[at])
            np.testing.assert_array_equal(out.weights, mx.weights[at])
            confirmed_somewhere += len(want)
    assert [book.confirmed(env) for env in range(3)] == [set(r.low_run) for r in references]
    assert confirmed_somewhere > 40 and deleted_somewhere > 5


def random_mixture(rng: np.random.Generator, j: int) -> GaussianMixture:
    """j components in a few tight clusters (so that merges happen), random weights."""
    centres = rng.normal(0.0, 30.0, (3, 6))
    means = centres[rng.integers(0, 3, j)] + rng.normal(0.0, 1.0, (j, 6))
    a = rng.normal(0.0, 1.0, (j, 6, 6))
    covs = a @ np.swapaxes(a, -1, -2) + np.eye(6)
    return GaussianMixture(rng.uniform(1e-4, 0.9, j), means, covs, np.arange(j) + 100 * j)


def test_merging_a_batch_equals_merging_each_mixture_alone():
    """merge_all pads B mixtures of different sizes (0, 1, many) and merges them at once:
    each comes out as it does alone, cluster for cluster."""
    rng = np.random.default_rng(7)
    batch = [random_mixture(rng, j) for j in (0, 1, 12, 40, 5, 40)]
    together = merge_all(batch, 4.0, 1.0)
    for mx, out in zip(batch, together, strict=True):
        alone = merge(mx, 4.0, 1.0)
        assert len(out) == len(alone) <= len(mx)
        for name in ("weights", "means", "covs", "labels"):
            np.testing.assert_allclose(getattr(out, name), getattr(alone, name), rtol=1e-12)
    assert sum(len(mx) - len(out) for mx, out in zip(batch, together, strict=True)) > 10


def sequential_merge(mx: GaussianMixture, threshold: float, cap: float):
    """The merge rule as merge's docstring states it, one component at a time with P^+."""
    left = list(np.argsort(mx.weights, kind="stable"))  # increasing weight
    clusters = []
    while left:
        h = left.pop()
        w, m, p = mx.weights[h], mx.means[h], mx.covs[h]
        for i in list(left):
            d = mx.means[i] - m
            if d @ np.linalg.pinv(mx.covs[i]) @ d < threshold:
                w, m, p = merge_pair(w, m, p, mx.weights[i], mx.means[i], mx.covs[i], cap)
                left.remove(i)
        clusters.append((w, m, p, mx.labels[h]))
    return clusters


def test_merging_follows_the_rule_one_component_at_a_time():
    """merge_all does at once every round whose heaviest finds nothing within its own mean's
    threshold, and bounds the pairs before testing them; the clusters are still those of
    the rule applied one component at a time, chains included (a component that passes
    only against a merge's moved mean, and a lone heaviest absorbed by a heavier one)."""
    rng = np.random.default_rng(11)
    batch = [random_mixture(rng, j) for j in (60, 3, 25)]
    spread = batch[0].means * [8.0, 8.0, 8.0, 1, 1, 1]  # most components alone
    batch.append(GaussianMixture(batch[0].weights, spread, batch[0].covs, batch[0].labels))
    merged_somewhere = 0
    for mx, out in zip(batch, merge_all(batch, 4.0, 1.0), strict=True):
        expected = sequential_merge(mx, 4.0, 1.0)
        assert len(out) == len(expected)
        merged_somewhere += len(mx) - len(out)
        for k, (w, m, p, label) in enumerate(expected):
            assert out.labels[k] == label
            np.testing.assert_allclose(out.weights[k], w, rtol=1e-12)
            np.testing.assert_allclose(out.means[k], m, rtol=1e-12, atol=1e-9)
            np.testing.assert_allclose(out.covs[k], p, rtol=1e-12, atol=1e-9)
    assert merged_somewhere > 20 and len(merge_all(batch[3:], 4.0, 1.0)[0]) > 30


def test_updating_a_batch_equals_updating_each_environment_alone():
    """phd_update_all pads B environments of different J, Z and distinct Psi (none, one,
    many; an environment with no measurements, one with no components) into blocks: each
    comes out as it does alone, component for component, pruned or not."""
    rng = np.random.default_rng(5)
    priors, sets, p_ds = [], [], []
    for j, z in ((12, 7), (3, 0), (0, 4), (25, 11), (1, 1), (40, 3)):
        prior = random_mixture(rng, j)
        prior = GaussianMixture(prior.weights, prior.means + [200.0, 100.0, 80.0, 0, 0, 0],
                                prior.covs, prior.labels)  # fmt: skip
        truth = prior.means[: min(j, z)] if j else np.zeros((0, 6))
        clutter = rng.uniform([50.0, 0.5, -3.0, -5.0], [300.0, 1.5, 3.0, 5.0], (z - len(truth), 4))
        meas = np.concatenate([measure(truth, BS) if len(truth) else np.zeros((0, 4)), clutter])
        psi = np.broadcast_to(PSI, (z, 4, 4)).copy()
        psi[: len(truth)] *= rng.uniform(0.5, 2.0, (len(truth), 1, 1))  # detections: their own
        priors.append(prior)
        sets.append((meas, psi))
        p_ds.append(rng.uniform(0.3, 0.95, j))
    for threshold in (0.0, 1e-5, 1.5):  # 1.5: no detection is formed
        together = phd_update_all(priors, [m for m, _ in sets], [p for _, p in sets], BS, p_ds,
                                  1e-6, threshold)  # fmt: skip
        for prior, (meas, psi), p_d, (out, explained) in zip(priors, sets, p_ds, together,
                                                             strict=True):  # fmt: skip
            alone, alone_explained = phd_update(prior, meas, psi, BS, p_d, 1e-6, threshold)
            assert len(out) == len(alone) and explained.shape == alone_explained.shape
            np.testing.assert_allclose(explained, alone_explained, rtol=1e-12)
            for name in ("weights", "means", "covs", "labels"):
                np.testing.assert_allclose(getattr(out, name), getattr(alone, name), rtol=1e-12,
                                           atol=1e-300)  # fmt: skip
        formed = len(together[3][0]) - len(priors[3])  # detections beside the missed copies
        assert formed == 0 if threshold > 1 else formed > 0


def test_an_update_that_forms_only_what_the_pruning_keeps_reduces_the_same():
    """phd_update with prune_threshold T leaves out the pairs under T; with their weight
    (explained less the detected kept) the reduction gives what the full update gives."""
    rng = np.random.default_rng(3)
    prior = random_mixture(rng, 30)
    prior = GaussianMixture(prior.weights, prior.means + [200.0, 100.0, 80.0, 0, 0, 0],
                            prior.covs, prior.labels)  # fmt: skip
    z = measure(prior.means[:6], BS) + rng.normal(0.0, 0.01, (6, 4))
    psi = np.broadcast_to(PSI, (6, 4, 4))
    reduction = MixtureReduction(1e-5, 4.0, 100)
    full, explained = phd_update(prior, z, psi, BS, 0.9, 1e-6)
    lean, explained_lean = phd_update(prior, z, psi, BS, 0.9, 1e-6, reduction.prune_threshold)
    np.testing.assert_allclose(explained, explained_lean, rtol=1e-12)  # the gate's pairs
    assert len(lean) < len(full)
    pruned = explained.sum() - lean.weights[: len(lean) - len(prior)].sum()
    [a], [b] = (reduce_mixtures([mx], reduction, [LabelSource()], [gone])
                for mx, gone in ((full, 0.0), (lean, pruned)))  # fmt: skip
    for name in ("weights", "means", "covs", "labels"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-9, atol=1e-12)


def test_the_gate_leaves_out_only_pairs_that_weigh_nothing():
    """With clutter all over the components' ranges and a tight range variance, the gated
    update (prune_threshold > 0) forms every pair of the full one (threshold 0, no gate)
    that weighs at least the threshold, with the same weights and states, and nothing else;
    each measurement's explained share is the full one's."""
    rng = np.random.default_rng(11)
    prior = random_mixture(rng, 40)
    prior = GaussianMixture(prior.weights, prior.means + [200.0, 100.0, 80.0, 0, 0, 0],
                            prior.covs, prior.labels)  # fmt: skip
    echoes = measure(prior.means[::5], BS) + rng.normal(0.0, 0.05, (8, 4))
    # clutter in the components' directions (where the range residual alone decides), at
    # any range, and some of it anywhere
    clutter = measure(prior.means[rng.integers(0, 40, 40)], BS)
    clutter[:, 0] += rng.uniform(-60.0, 60.0, 40)
    clutter[::4, 1:] += rng.normal(0.0, [0.05, 0.05, 1.0], (10, 3))
    z = np.concatenate([echoes, clutter])
    psi = np.broadcast_to(np.diag([1e-2, 1e-5, 1e-5, 0.05]), (z.shape[0], 4, 4))
    p_d, kappa, threshold = rng.uniform(0.2, 0.95, 40), 1e-5, 1e-5
    full, explained = phd_update(prior, z, psi, BS, p_d, kappa)
    gated, explained_gated = phd_update(prior, z, psi, BS, p_d, kappa, threshold)
    # each pair left out weighs under GATE: explained loses less than J GATE
    np.testing.assert_allclose(explained_gated, explained, rtol=1e-12, atol=len(prior) * GATE)
    detected = len(full) - len(prior)
    heavy = np.flatnonzero(full.weights[:detected] >= threshold)
    assert 0 < heavy.size < detected / 4
    assert len(gated) == heavy.size + len(prior)
    for name in ("weights", "means", "covs", "labels"):
        np.testing.assert_allclose(getattr(gated, name)[: heavy.size],
                                   getattr(full, name)[heavy], rtol=1e-12)  # fmt: skip


def test_the_gate_is_sharp_where_the_range_residual_alone_decides():
    """One component of isotropic position covariance and echoes in its very direction and
    radial velocity at ranges from it to 60 m off: there the range residual's bound is the
    likelihood itself. Every pair down to GATE kappa counts, to the last one."""
    means = np.array([[300.0, 200.0, 100.0, 1.0, 2.0, 0.0]])
    prior = GaussianMixture(np.array([0.8]), means, np.diag([4.0] * 3 + [1.0] * 3)[None],
                            np.array([1]))  # fmt: skip
    z = np.repeat(measure(means, BS), 200, axis=0)
    z[:, 0] += np.linspace(0.0, 60.0, 200)
    psi = np.broadcast_to(PSI, (200, 4, 4))
    full, explained = phd_update(prior, z, psi, BS, 0.9, 1e-6)
    gated, explained_gated = phd_update(prior, z, psi, BS, 0.9, 1e-6, 1e-5)
    weights = full.weights[:-1]
    assert weights.min() < 1e-30 and (weights > 1e-14).sum() > (weights > 1e-5).sum() + 10
    np.testing.assert_allclose(explained_gated, explained, rtol=1e-12, atol=GATE)
    np.testing.assert_allclose(gated.weights[:-1], weights[weights >= 1e-5], rtol=1e-12)
