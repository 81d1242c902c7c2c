"""Label switches: a target whose GOSPA-assigned track changes label counts one switch; a
target left without a track (or found again under its old label) counts none."""

from __future__ import annotations

import numpy as np

from swarm_isac.config import SystemConfig
from swarm_isac.env.rfs import track_metrics

TRUTH = np.array([[[0.0, 0.0, 50.0], [100.0, 0.0, 50.0]]])  # (1, K = 2, 3) m
HERE = np.ones((1, 2), dtype=bool)


def step(estimates: list, labels: list | None, last: np.ndarray):
    """One slot's matched labels (K,) and switches, and the labels last matched after it."""
    labels = None if labels is None else np.array([labels])
    scored = track_metrics(SystemConfig(), TRUTH, np.array([estimates], float), None, HERE,
                           labels, last)  # fmt: skip
    kept = np.where(scored.matched_label >= 0, scored.matched_label, last)
    return scored.matched_label[0].tolist(), int(scored.label_switches[0]), kept


def test_a_track_that_changes_label_on_its_target_is_one_switch():
    last = np.full((1, 2), -1)
    matched, switches, last = step([[1, 0, 50], [101, 0, 50]], [5, 7], last)
    assert (matched, switches) == ([5, 7], 0)  # first tracks: nothing to switch from
    matched, switches, last = step([[300, 0, 50], [100.5, 0, 50]], [11, 9], last)
    assert (matched, switches) == ([-1, 9], 1)  # target 0 unassigned; target 1: 7 -> 9
    matched, switches, last = step([[0.5, 0, 50], [100, 1, 50]], [5, 9], last)
    assert (matched, switches) == ([5, 9], 0)  # target 0 found again under its label 5
    assert last.tolist() == [[5, 9]]


def test_crossed_estimates_of_a_known_association_tracker_switch_both():
    """ekf/imm: estimate k is label k; estimates swapped onto each other's target: two."""
    _, switches, last = step([[0, 0, 50], [100, 0, 50]], None, np.full((1, 2), -1))
    assert switches == 0 and last.tolist() == [[0, 1]]
    matched, switches, _ = step([[100, 0, 50], [0, 0, 50]], None, last)
    assert (matched, switches) == ([1, 0], 2)
