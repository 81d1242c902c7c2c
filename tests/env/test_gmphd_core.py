"""``tracker: gm-phd`` in the environment core (env.rfs): detections, clutter, the GM-PHD, the
target slots the policies see, and every tracker's GOSPA.

Detectability: at the paper's geometry the sensing SINRs are low (median -0.9 dB at the BS,
8 dB at a UAV), so with the default P_FA 1e-4 a UAV detects a target 0.29 of the slots. The
clutter runs here use P_FA 1e-2 (Swerling 1: P(some sensor detects) about 0.5 for the
paper's target under approach-zf), clutter_rate 2 per sensor and slot.
"""

from __future__ import annotations

import numpy as np
import pytest

from swarm_isac.config import ConfigError, build_config
from swarm_isac.env import IsacCore
from swarm_isac.env.rfs import p_detect_any
from swarm_isac.experiments.rollout import rollout, summarise, write_slots_csv
from swarm_isac.isac.detection import sensor_sinrs
from swarm_isac.policies import make_policy

CUTOFF = 20.0  # the default GOSPA cut-off, m


def play(cfg, batch: int, seed: int):
    """Every slot's result of approach-zf on ``cfg``, and the core."""
    core = IsacCore(cfg, batch=batch, seed=seed)
    policy = make_policy("approach-zf", cfg, seed)
    obs, results = core.observation(), []
    while not results or not results[-1].done:
        action = policy.act(obs)
        results.append(core.step(action.waypoints, action.beams))
        obs = core.observation()
    return results, core


def test_gmphd_in_clutter_confirms_the_target_and_beats_no_tracks():
    cfg = build_config({"tracker": "gm-phd", "detection": "swerling1", "p_fa": 1e-2,
                        "clutter_rate": 2, "slots": 25})  # fmt: skip
    results, core = play(cfg, batch=3, seed=5)
    assert core.detection_rng is not None
    gospa = np.stack([r.tracks.gospa for r in results])  # (T, B)
    no_tracks = np.sqrt(CUTOFF**2 / 2)  # the target missed
    assert gospa[0] == pytest.approx(no_tracks)  # slot 1: nothing confirmed yet
    assert np.isfinite(gospa).all() and gospa[-10:].mean() < 0.2 * no_tracks
    tracked = np.stack([r.tracks.tracked for r in results])  # (T, B, K)
    assert tracked[-5:].all()  # the target held at the end, in every environment
    assert np.mean([r.tracks.false_tracks.mean() for r in results]) < 0.2
    # the slot the policies see ends on its track, within metres
    final = results[-1]
    assert np.linalg.norm(final.estimate[..., :3] - final.truth[..., :3], axis=-1).max() < 3.0
    assert (core.tracker.slot_label >= 0).all()
    pcrb = np.stack([r.pcrb_trace for r in results])
    assert np.isfinite(pcrb).all() and (pcrb > 0).all()


def test_a_target_no_sensor_detects_stays_missed_and_gospa_counts_it():
    """two-targets under approach-zf: the far target (about 110 m out, its echo SINR far under the
    near one's) is detected in about 1 % of the slots at P_FA 1e-2; the near one in about half."""
    cfg = build_config({"scenario": "two-targets", "tracker": "gm-phd", "detection": "swerling1",
                        "p_fa": 1e-2, "clutter_rate": 2, "slots": 25})  # fmt: skip
    results, _ = play(cfg, batch=3, seed=5)
    p_detect = np.stack([p_detect_any(cfg, sensor_sinrs(r.links)) for r in results])  # (T, B, K)
    assert p_detect[..., 1].mean() < 0.05 < 0.3 < p_detect[..., 0].mean()
    tracked = np.stack([r.tracks.tracked for r in results])
    assert tracked[-5:, :, 0].all() and not tracked[:, :, 1].any()
    missed = np.stack([r.tracks.missed for r in results])[-10:]  # m^p: c^p / 2 per target
    np.testing.assert_allclose(missed, CUTOFF**2 / 2)


def test_gmphd_with_every_echo_and_no_clutter_converges_to_the_ekf():
    cfg = build_config({"scenario": "two-targets", "tracker": "gm-phd", "slots": 15})
    results, core = play(cfg, batch=2, seed=1)
    assert core.detection_rng is None  # perfect and no clutter: no stream drawn
    for r in results[2:]:  # born from slot 1's echoes, confirmed at slot 3 (2 of 3)
        assert (r.tracks.missed == 0).all() and (r.tracks.false_tracks == 0).all()
        assert r.tracks.gospa.max() < CUTOFF
    labels = {tuple(core.tracker.slot_label[b]) for b in range(2)}
    assert all(len(set(row)) == 2 for row in labels)  # one label per target slot
    # the EKF starts from zeta_0; a birth knows only the radial velocity, so the far
    # target's track takes some slots to settle (up to 11 m off here), then matches it
    ekf = build_config({"scenario": "two-targets", "pcrb_evaluate_at": "true", "slots": 15})
    reference, _ = play(ekf, batch=2, seed=1)

    def error(rs):
        return np.stack([np.linalg.norm(r.estimate[..., :3] - r.truth[..., :3], axis=-1)
                         for r in rs[-3:]])  # fmt: skip

    assert error(results).max() < max(4.0, 1.5 * error(reference).max())
    # the PCRB is taken at the truth over every detection: the EKF recursion at the truth
    np.testing.assert_allclose(results[-1].pcrb_trace, reference[-1].pcrb_trace, rtol=0.05)


def test_the_gospa_objective_is_the_held_targets_traces_plus_the_missed_and_false_parts():
    """objective: gospa on the clutter run above: rho and the reward score the slot's tracks
    (nothing confirmed in slot 1: only the missed target's c^2 / 2), and the tracker, the
    PCRB and the tracks are those of objective: sum, slot for slot."""
    sets = {"tracker": "gm-phd", "detection": "swerling1", "p_fa": 1e-2, "clutter_rate": 2,
            "slots": 12}  # fmt: skip
    summed, _ = play(build_config(sets), batch=3, seed=5)
    cfg = build_config({**sets, "objective": "gospa"})
    scored, _ = play(cfg, batch=3, seed=5)
    assert scored[0].pcrb_trace == pytest.approx(np.full(3, CUTOFF**2 / 2))
    held = 0
    for a, b in zip(summed, scored, strict=True):
        np.testing.assert_array_equal(a.target_pcrb_trace, b.target_pcrb_trace)
        np.testing.assert_array_equal(a.tracks.gospa, b.tracks.gospa)
        found = b.tracks.matched_label >= 0
        held += found.sum()
        want = np.where(found, b.target_pcrb_trace, 0).sum(-1) + b.tracks.missed + b.tracks.false
        np.testing.assert_allclose(b.pcrb_trace, want, rtol=1e-12)
        comm = a.reward + cfg.lambda_s * a.pcrb_trace  # the communication term, unchanged
        np.testing.assert_allclose(b.reward, comm - cfg.lambda_s * b.pcrb_trace, rtol=1e-9)
    assert held > 0  # some slots score a track's trace


def test_ekf_gospa_is_the_position_error_of_its_k_estimates():
    cfg = build_config({"scenario": "two-targets", "slots": 4})
    results, _ = play(cfg, batch=2, seed=0)
    for r in results:
        error = np.linalg.norm(r.estimate[..., :3] - r.truth[..., :3], axis=-1)  # (B, K)
        assert (error < CUTOFF).all()
        np.testing.assert_allclose(r.tracks.gospa, np.sqrt((error**2).sum(axis=1)), rtol=1e-12)
        assert (r.tracks.missed == 0).all() and (r.tracks.false == 0).all()
        assert r.tracks.tracked.all()


def test_rollout_summary_and_slots_csv_carry_gospa(tmp_path):
    cfg = build_config({"tracker": "gm-phd", "detection": "swerling1", "p_fa": 1e-2,
                        "clutter_rate": 2, "slots": 12})  # fmt: skip
    records = rollout(make_policy("approach-zf", cfg, 0), cfg, 2, 0)
    summary = summarise(records, cfg, "approach-zf", 0)
    assert summary["gospa_cutoff_m"] == CUTOFF and summary["gospa_p"] == 2.0
    assert summary["mean_gospa"] == pytest.approx(records.gospa[..., 0].mean())
    parts = [summary[f"mean_gospa_{p}"] for p in ("localisation", "missed", "false")]
    assert 0 < summary["mean_gospa"] < CUTOFF and parts[1] > 0  # slots 1-2 miss the target
    assert summary["median_first_track_slot"] >= 3  # born at slot 2, confirmed 2 of 3
    write_slots_csv(records, tmp_path / "slots.csv")
    header, *rows = (tmp_path / "slots.csv").read_text().splitlines()
    assert header.split(",")[-6:] == ["gospa_m", "gospa_localisation", "gospa_missed",
                                      "gospa_false", "false_tracks", "label_switches"]  # fmt: skip
    assert float(rows[0].split(",")[-6]) == pytest.approx(records.gospa[0, 0, 0])
    switches = [float(row.split(",")[-1]) for row in rows]
    assert sum(switches) / 2 == summary["label_switches"] == records.label_switches.sum() / 2


@pytest.mark.parametrize(
    ("overrides", "needle"),
    [
        ({"detection": "swerling1"}, "tracker: 'ekf' is told which echo is which target"),
        ({"tracker": "imm", "clutter_rate": 1}, "clutter_rate = 1.0 need tracker = 'gm-phd'"),
        ({"tracker": "gm-phd", "track_reinit": True}, "track_reinit: tracker = 'gm-phd' needs"),
        ({"tracker": "gm-phd", "ekf_iterations": 3}, "ekf_iterations: tracker = 'gm-phd' needs"),
        ({"tracker": "gm-phd", "imm": {"turn_rate_noise_dps": 2.0}}, "imm: set for tracker"),
        ({"gmphd": {"confirm_m": 4}}, "confirm_m: needs confirm_m <= confirm_n = 3"),
        ({"gmphd": {"delete_threshold": 0.6}}, "delete_threshold: needs < confirm_threshold"),
        ({"gmphd": {"gospa_cutoff_m": 0}}, "gmphd.gospa_cutoff_m: Input should be greater"),
        ({"gmphd": {"survival_probability": 1.5}}, "gmphd.survival_probability"),
        ({"objective": "gospa"}, "objective: 'gospa' scores confirmed tracks and needs tracker"),
    ],
)
def test_configurations_that_cannot_work_are_refused(overrides, needle):
    with pytest.raises(ConfigError) as err:
        build_config(overrides)
    assert needle in str(err.value)


def test_cues_are_the_heaviest_unconfirmed_components_one_slot_on():
    """Observation.cues: each environment's heaviest components that no confirmed track
    holds, heaviest first, at F m; zero weight where there are fewer."""
    cfg = build_config({"scenario": "intruders", "clutter_rate": 10, "slots": 30})
    core = IsacCore(cfg, batch=3, seed=4)
    policy = make_policy("search-zf", cfg, 4)
    obs = core.observation()
    assert obs.cues is not None and not obs.cues.weights.any()  # nothing sensed yet
    for _ in range(cfg.slots - 1):
        action = policy.act(obs)
        core.step(action.waypoints, action.beams)
        obs = core.observation()
    cues = obs.cues
    k = cfg.n_targets
    assert all(len(tracks) for tracks in core.tracker.tracks)  # confirmed ones to leave out
    assert cues.states.shape == (3, k, 6) and cues.weights.shape == (3, k)
    for env, tracker in enumerate(core.tracker.trackers):
        mx = tracker.posterior
        free = ~np.isin(mx.labels, core.tracker.tracks[env].labels)
        assert free.sum() >= k  # clutter leaves plenty
        order = np.argsort(-mx.weights[free], kind="stable")[:k]
        np.testing.assert_array_equal(cues.weights[env], mx.weights[free][order])
        np.testing.assert_allclose(cues.states[env], mx.means[free][order] @ core.f.T)
        assert (np.diff(cues.weights[env]) <= 0).all()
    assert IsacCore(build_config({"slots": 2}), batch=1, seed=0).observation().cues is None
