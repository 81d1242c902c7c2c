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
Per environment, like the mixture.
"""

from __future__ import annotations

from collections import deque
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


def label_weights(mixture: GaussianMixture) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The distinct labels (L,), each one's summed weight (L,) and the index (L,) of its
    heaviest component in ``mixture``."""
    labels, inverse = np.unique(mixture.labels, return_inverse=True)
    weights = np.bincount(inverse, weights=mixture.weights, minlength=labels.size)
    order = np.lexsort((-mixture.weights, inverse))  # by label, heaviest first
    first = np.r_[True, inverse[order][1:] != inverse[order][:-1]][: order.size]
    return labels, weights, order[first]


class TrackExtractor:
    """One environment's track book: per label the last ``confirm_n`` slots' confirmation
    tests, and per confirmed label its slots in a row under the deletion threshold."""

    def __init__(self, rules: ExtractionRules = ExtractionRules()) -> None:
        self.rules = rules
        self.history: dict[int, deque[bool]] = {}
        self.low_run: dict[int, int] = {}  # confirmed label -> slots in a row under threshold

    @property
    def confirmed(self) -> set[int]:
        return set(self.low_run)

    def step(self, mixture: GaussianMixture) -> ExtractedTracks:
        """Update the book with this slot's reduced mixture; the confirmed tracks."""
        rules = self.rules
        labels, weights, heaviest = label_weights(mixture)
        weight_of = dict(zip(labels.tolist(), weights.tolist(), strict=True))
        for label in set(self.history) | set(weight_of):
            seen = self.history.setdefault(label, deque(maxlen=rules.confirm_n))
            seen.append(weight_of.get(label, 0.0) >= rules.confirm_threshold)
            if not any(seen) and label not in weight_of:
                del self.history[label]  # gone for confirm_n slots
        for label in list(self.low_run):
            low = weight_of.get(label, 0.0) < rules.delete_threshold
            self.low_run[label] = self.low_run[label] + 1 if low else 0
            if self.low_run[label] >= rules.delete_slots:
                del self.low_run[label]
                self.history.pop(label, None)
        for label, seen in self.history.items():
            if label not in self.low_run and sum(seen) >= rules.confirm_m and label in weight_of:
                self.low_run[label] = 0
        keep = np.array([label in self.low_run for label in labels.tolist()], dtype=bool)
        index = heaviest[keep]
        return ExtractedTracks(labels[keep], mixture.means[index], mixture.covs[index],
                               weights[keep])  # fmt: skip
