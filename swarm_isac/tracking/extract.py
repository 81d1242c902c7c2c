"""Labelled track extraction from a GM-PHD mixture: confirmation and deletion by label.

A label's weight each slot is the weight of the component that carries it (the reduced
mixture's labels are unique, ``mixture.relabel_duplicates``; were two to share one, their
weights add and the heaviest gives the state), 0 where no component carries it; with
``merged_weight_cap`` 1 it is at most 1 after a merge, and reads as the track's existence
weight. Rules (M-of-N confirmation, as Clark, Panta and Vo's GM-PHD tracker reads labels):
- a label is confirmed once its weight has reached ``confirm_threshold`` in ``confirm_m``
  of its last ``confirm_n`` slots;
- a confirmed label is deleted once its weight has stayed under ``delete_threshold`` for
  ``delete_slots`` slots in a row (a label no component carries any more weighs 0). A
  deleted label may be confirmed again by the same rule.
``TrackBook`` keeps the books of B environments in one table; ``TrackExtractor`` is one's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm_isac.tracking.mixture import GaussianMixture


@dataclass(frozen=True)
class ExtractedTracks:
    """T confirmed tracks of one slot: labels (T,) int64; means (T, n) m and m/s;
    covs (T, n, n); weights (T,) their label's weight (existence weight)."""

    labels: np.ndarray
    means: np.ndarray
    covs: np.ndarray
    weights: np.ndarray

    def __len__(self) -> int:
        return self.labels.shape[0]


@dataclass(frozen=True)
class ExtractionRules:
    """The confirmation and deletion rules (module docstring). The deletion threshold sits
    under (1 - p_D) p_S, where one missed detection leaves a held track's weight: with the
    defaults and p_D = 0.9 a track goes after three misses in a row, not two."""

    confirm_threshold: float = 0.5
    confirm_m: int = 2
    confirm_n: int = 3
    delete_threshold: float = 0.05
    delete_slots: int = 2


def label_weights(
    labels: np.ndarray, weights: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Of components with ``labels`` (J,) and ``weights`` (J,): the distinct labels (L,),
    each one's summed weight (L,) and the index (L,) of its heaviest component."""
    distinct, inverse = np.unique(labels, return_inverse=True)
    summed = np.bincount(inverse, weights=weights, minlength=distinct.size)
    order = np.lexsort((-weights, inverse))  # by label, heaviest first
    first = np.r_[True, inverse[order][1:] != inverse[order][:-1]][: order.size]
    return distinct, summed, order[first]


class TrackExtractor:
    """One environment's track book: ``TrackBook`` of one."""

    def __init__(self, rules: ExtractionRules = ExtractionRules()) -> None:
        self.book = TrackBook(rules)

    @property
    def confirmed(self) -> set[int]:
        return self.book.confirmed(0)

    def step(self, mixture: GaussianMixture) -> ExtractedTracks:
        """Update the book with this slot's reduced mixture; the confirmed tracks."""
        return self.book.step([mixture])[0]


LABEL_SPAN = 1 << 40  # TrackBook: a row's key is environment * LABEL_SPAN + label


class TrackBook:
    """The track books of B environments (module docstring) in one table: a row per
    (environment, label) that has a confirmation history or is confirmed, sorted by
    environment then label; per row the last ``confirm_n`` slots' confirmation tests (older
    first; False before the label's first slot, which counts as a deque's missing entry)
    and, confirmed, its slots in a row under the deletion threshold."""

    def __init__(self, rules: ExtractionRules) -> None:
        self.rules = rules
        self.key = np.zeros(0, dtype=np.int64)
        self.seen = np.zeros((0, rules.confirm_n), dtype=bool)
        self.has_history = np.zeros(0, dtype=bool)
        self.is_confirmed = np.zeros(0, dtype=bool)
        self.low_run = np.zeros(0, dtype=np.int64)

    def confirmed(self, env: int) -> set[int]:
        """Environment ``env``'s confirmed labels."""
        rows = self.is_confirmed & (self.key // LABEL_SPAN == env)
        return set((self.key[rows] % LABEL_SPAN).tolist())

    def step(self, mixtures: list[GaussianMixture]) -> list[ExtractedTracks]:
        """Update every book with its environment's reduced mixture (B of them); each
        environment's confirmed tracks, in increasing label order."""
        r = self.rules
        sizes = np.array([len(mx) for mx in mixtures], dtype=np.int64)
        env_of = np.repeat(np.arange(len(mixtures)), sizes)
        labels = env_of * LABEL_SPAN + np.concatenate([mx.labels for mx in mixtures])
        now, weight_now, heaviest = label_weights(
            labels, np.concatenate([mx.weights for mx in mixtures])
        )
        keys = np.union1d(self.key, now)
        old, at = np.searchsorted(keys, self.key), np.searchsorted(keys, now)
        present = np.zeros(keys.size, dtype=bool)
        present[at] = True
        weight = np.zeros(keys.size)
        weight[at] = weight_now
        seen = np.zeros((keys.size, r.confirm_n), dtype=bool)
        seen[old] = self.seen
        has, confirmed = np.zeros_like(present), np.zeros_like(present)
        has[old], confirmed[old] = self.has_history, self.is_confirmed
        low_run = np.zeros(keys.size, dtype=np.int64)
        low_run[old] = self.low_run
        # every label with a history or a component: this slot's test; a history with no
        # test passed in confirm_n slots, of a label no component carries, is dropped
        tested = has | present
        seen[tested] = np.concatenate(
            [seen[tested, 1:], (weight[tested] >= r.confirm_threshold)[:, None]], axis=1
        )
        has = tested & (seen.any(axis=1) | present)
        # the labels confirmed before this slot: deleted after delete_slots low slots
        low_run = np.where(confirmed, np.where(weight < r.delete_threshold, low_run + 1, 0), 0)
        deleted = confirmed & (low_run >= r.delete_slots)
        confirmed &= ~deleted
        has &= ~deleted
        confirmed |= has & present & (seen.sum(axis=1) >= r.confirm_m)
        low_run = np.where(confirmed, low_run, 0)
        keep = has | confirmed
        seen[~has] = False
        self.key, self.seen, self.has_history = keys[keep], seen[keep], has[keep]
        self.is_confirmed, self.low_run = confirmed[keep], low_run[keep]
        shown = confirmed[at]  # of this slot's labels (sorted by environment, label)
        envs, labels_shown = np.divmod(now[shown], LABEL_SPAN)
        weights_shown = weight_now[shown]
        index = heaviest[shown] - (np.cumsum(sizes) - sizes)[envs]  # within its mixture
        ends = np.cumsum(np.bincount(envs, minlength=len(mixtures)))
        out = []
        for env, mx in enumerate(mixtures):
            rows = slice(ends[env - 1] if env else 0, ends[env])
            pick = index[rows]
            out.append(ExtractedTracks(labels_shown[rows], mx.means[pick], mx.covs[pick],
                                       weights_shown[rows]))  # fmt: skip
        return out
