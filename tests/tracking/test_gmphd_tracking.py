"""The GM-PHD tracker's behaviour: two targets in clutter, found, held and let go."""

from __future__ import annotations

import numpy as np
import pytest

from swarm_isac.tracking.gmphd_tracker import GmPhdConfig, GmPhdTracker
from swarm_isac.tracking.measurement import measure
from swarm_isac.tracking.metrics import gospa
from swarm_isac.tracking.motion import process_noise, transition_matrix

BS = np.array([0.0, 0.0, 10.0])
DT = 1.0
SLOTS = 30
P_D, CLUTTER_RATE = 0.9, 5.0
PSI = np.diag([2.0**2, 0.01**2, 0.01**2, 0.5**2])
BOUNDS = np.array([[100.0, 1200.0], [0.3, np.pi / 2], [-np.pi, np.pi], [-25.0, 25.0]])
KAPPA = CLUTTER_RATE / np.prod(np.diff(BOUNDS, axis=1))
CUTOFF_M = 20.0
# target 0 from slot 0 to the end; target 1 appears at slot 5 and leaves after slot 19
STARTS, ENDS = (0, 5), (SLOTS, 20)
STATES0 = np.array([[400.0, 300.0, 120.0, -6.0, 4.0, 0.0], [-300.0, 500.0, 90.0, 7.0, -3.0, 0.5]])


def run(seed: int) -> dict:
    rng = np.random.default_rng(seed)
    f = transition_matrix(DT)
    tracker = GmPhdTracker(
        GmPhdConfig(survival_probability=0.99, clutter_density=KAPPA), f, process_noise(DT, 0.5), BS
    )
    states = STATES0.copy()
    found = [None, None]
    labels = [set(), set()]
    false_tracks, distances, wrong, silent, shown = [], [], [], [], []
    for slot in range(SLOTS):
        alive = np.array([s <= slot < e for s, e in zip(STARTS, ENDS, strict=True)])
        detected = alive & (rng.random(2) < P_D)
        z = measure(states[detected], BS) + rng.multivariate_normal(
            np.zeros(4), PSI, detected.sum()
        )
        lo, hi = BOUNDS.T
        clutter = lo + (hi - lo) * rng.random((rng.poisson(CLUTTER_RATE), 4))
        z = rng.permutation(np.concatenate([z, clutter]))
        tracks = tracker.step(z, np.broadcast_to(PSI, (len(z), 4, 4)), P_D)
        truths = states[alive, :3]
        dist = np.linalg.norm(truths[:, None] - tracks.means[None, :, :3], axis=-1)
        near = dist < CUTOFF_M  # (alive targets, tracks)
        false_tracks.append(int((~near.any(axis=0)).sum()))
        for k, target in enumerate(np.flatnonzero(alive)):
            if near[k].any():
                found[target] = slot if found[target] is None else found[target]
                labels[target] |= set(tracks.labels[near[k]].tolist())
        metric = gospa(truths[None], tracks.means[None, :, :3], CUTOFF_M)
        distances.append(metric.distance[0])
        wrong.append(metric.missed[0] + metric.false[0])  # m^2
        shown.append(set(tracks.labels.tolist()))
        silent.append(np.sqrt(alive.sum() * CUTOFF_M**2 / 2))  # no tracks at all
        states = states @ f.T
    return {
        "found": found,
        "labels": labels,
        "false": np.array(false_tracks),
        "gospa": np.array(distances),
        "no_track": np.array(silent),
        "missed_false": np.array(wrong),
        "shown": shown,
        "confirmed_end": tracker.extractor.confirmed,
    }


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_two_targets_in_clutter_are_found_held_and_let_go(seed):
    out = run(seed)
    delay = [out["found"][k] - STARTS[k] for k in range(2)]
    settled = slice(STARTS[1] + 4, SLOTS)  # both targets had 4 slots to be confirmed
    ratio = out["gospa"][settled].mean() / out["no_track"][settled].mean()
    (left,) = out["labels"][1]  # the label of the target that leaves after slot ENDS[1] - 1
    deleted = next(t for t in range(ENDS[1], SLOTS) if left not in out["shown"][t])
    wrong_share = out["missed_false"][settled].sum() / (out["gospa"][settled] ** 2).sum()
    wrong = np.flatnonzero(out["missed_false"] > 0)
    leaving = range(ENDS[1], deleted)  # the leaver's track is still confirmed there
    wrong_held = [t for t in wrong if t >= settled.start and t not in leaving]
    print(
        f"seed {seed}: confirmation delays {delay} slots; slots with a false track "
        f"{int((out['false'] > 0).sum())}/{SLOTS}; mean GOSPA {out['gospa'][settled].mean():.2f} "
        f"m vs no-track {out['no_track'][settled].mean():.2f} m (ratio {ratio:.2f}, missed+false "
        f"{wrong_share:.0%} of GOSPA^2, slots {wrong.tolist()}); leaver deleted "
        f"{deleted - ENDS[1] + 1} slots after its last; labels {out['labels']}"
    )
    assert all(d is not None and d <= 4 for d in delay)  # confirmed within a few slots
    assert (out["false"] > 0).mean() <= 0.2  # no false confirmed track in most slots
    assert ratio < 0.5  # well below GOSPA with no tracks
    assert len(wrong_held) <= 1  # held, both are tracked: GOSPA is localisation alone
    # each target held under one label; the one that left was deleted within 3 slots
    assert all(len(ls) == 1 for ls in out["labels"])
    assert deleted - ENDS[1] + 1 <= 3
    assert left not in out["confirmed_end"] and out["labels"][0] <= out["confirmed_end"]
