"""Targets that come and go (appear_slot, leave_slot), the ``intruders`` family and
scenario, and the sensing model where the association is unknown (tracker gm-phd)."""

from __future__ import annotations

import numpy as np
import pytest

from swarm_isac.config import ConfigError, build_config
from swarm_isac.env import IsacCore
from swarm_isac.env.family import intruder_starts, presence
from swarm_isac.env.seeding import BatchSeeds
from swarm_isac.experiments.rollout import rollout, summarise
from swarm_isac.isac import evaluate_links, normalise_power
from swarm_isac.isac.links import Fading, point_sensing_sinrs
from swarm_isac.policies import make_policy
from swarm_isac.tracking.gmphd_tracker import GmPhdConfig, GmPhdTracker
from swarm_isac.tracking.measurement import measure
from swarm_isac.tracking.motion import process_noise, transition_matrix


def test_presence_reads_first_and_last_slots_and_slot_zero_as_slot_one():
    here = presence(np.array([1, 3]), np.array([100, 4]), batch=2, slots=6)
    assert here.shape == (2, 7, 2)
    assert here[0, :, 0].all()
    assert here[0, :, 1].tolist() == [False, False, False, True, True, False, False]


def test_intruders_are_born_on_the_edge_fly_inward_and_leave_when_out():
    cfg = build_config({"scenario": "intruders"})
    fam, b, k = cfg.intruder_family, 256, cfg.n_targets
    start, appear, leave = intruder_starts(fam, cfg, BatchSeeds(7, b).spawn_per_environment())
    born = appear <= cfg.slots
    counts = born.sum(axis=1)
    assert counts.min() == 1 and counts.max() == k  # at least one, at most the K slots
    assert 1.5 < counts.mean() < 2.6  # Poisson mean 2, clipped to [1, 4]
    assert (appear[born] <= fam.birth_window * cfg.slots).all()
    assert (np.diff(np.where(born, appear, 10**6), axis=1) >= 0).all()  # in order of birth
    dt = cfg.slot_duration_s

    def at(x0, v, t):  # the straight level path at slot t
        return x0 + v * t * dt

    for e, j in zip(*np.nonzero(born), strict=True):
        x0, v = start[e, j, :3], start[e, j, 3:]
        assert np.hypot(*at(x0, v, appear[e, j])[:2]) == pytest.approx(fam.edge_radius_m)
        assert v[2] == 0 and fam.altitude_m[0] <= x0[2] <= fam.altitude_m[1]
        assert fam.speed_mps[0] <= np.linalg.norm(v) <= fam.speed_mps[1]
        assert np.dot(at(x0, v, appear[e, j])[:2], v[:2]) < 0  # heading inward
        assert np.hypot(*at(x0, v, leave[e, j])[:2]) <= fam.edge_radius_m + 1e-9
        if leave[e, j] < cfg.slots:
            assert np.hypot(*at(x0, v, leave[e, j] + 1)[:2]) > fam.edge_radius_m  # gone when out
    # the draw is per environment: environment 3's intruders are the same in a batch of 4
    again = intruder_starts(fam, cfg, BatchSeeds(list(range(4)), 4).spawn_per_environment())
    alone = intruder_starts(fam, cfg, BatchSeeds([3], 1).spawn_per_environment())
    for a, one in zip(again, alone, strict=True):
        np.testing.assert_array_equal(a[3], one[0])


def test_the_tracker_is_told_nothing_of_the_intruders():
    cfg = build_config({"scenario": "intruders", "slots": 3})
    core = IsacCore(cfg, batch=2, seed=0)
    obs = core.observation()
    assert not obs.target_tracked.any()  # no track yet
    ring = np.linalg.norm(obs.target_estimate[..., :2], axis=-1)  # the edge prior
    np.testing.assert_allclose(ring, cfg.intruder_family.edge_radius_m)
    assert np.abs(obs.target_estimate[..., 3:]).max() < 1e-12  # at rest: no truth leaked


def test_a_target_in_the_air_only_from_its_appear_slot_to_its_leave_slot():
    targets = [
        {"start_position_m": [60.0, 0.0, 60.0], "start_velocity_mps": [-1.0, 1.0, -1.0]},
        {"start_position_m": [50.0, 40.0, 70.0], "appear_slot": 6, "leave_slot": 14},
    ]
    cfg = build_config({"targets": targets, "tracker": "gm-phd", "slots": 20})
    core = IsacCore(cfg, batch=2, seed=3)
    policy = make_policy("hover-zf", cfg, 0)
    obs, results = core.observation(), []
    while not results or not results[-1].done:
        action = policy.act(obs)
        results.append(core.step(action.waypoints, action.beams))
        obs = core.observation()
    here = np.stack([r.tracks.present[:, 1] for r in results])  # (T, B)
    assert here.tolist() == [[5 <= t < 14] * 2 for t in range(20)]
    tracked = np.stack([r.tracks.tracked[:, 1] for r in results])
    assert not tracked[~here].any() and tracked[here].any()  # found while in the air only
    rho = np.stack([r.target_pcrb_trace[:, 1] for r in results])
    assert (rho[~here] == 0).all() and (rho[here] > 0).all()  # scored only in the air
    # its PCRB starts again from M_0 at entry: one slot of eq. PCRB from M_0
    assert rho[5].max() < cfg.m0_scale * 6
    # the first target, always in the air, is scored every slot
    assert all(r.tracks.present[:, 0].all() for r in results)


@pytest.mark.parametrize(
    ("overrides", "needle"),
    [
        ({"targets": [{"start_position_m": [60, 0, 60], "appear_slot": 5}]},
         "targets[0]: targets that appear (appear_slot) or leave (leave_slot) need tracker"),
        ({"scenario": "intruders", "tracker": "ekf", "detection": "perfect", "clutter_rate": 0},
         "intruder_family: targets that appear"),
        ({"tracker": "gm-phd", "intruder_family": {}}, "intruder_family: list the K target"),
        ({"targets": [{"start_position_m": [60, 0, 60], "appear_slot": 5, "leave_slot": 4}]},
         "leave_slot: needs leave_slot >= appear_slot = 5, got 4"),
        ({"scenario": "intruders", "target_family": {}}, "intruder_family: draws its own"),
        ({"search_theta_rad": [0.2, 1.7]}, "search_theta_rad: needs 0 <= low < high <= pi/2"),
        ({"intruder_family": {"speed_mps": [0, 2]}}, "intruder_family.speed_mps: needs 0 < low"),
        ({"detection_gain_db": 70}, "detection_gain_db: Input should be less than or equal"),
    ],
)  # fmt: skip
def test_configurations_that_cannot_work_are_refused(overrides, needle):
    with pytest.raises(ConfigError) as err:
        build_config(overrides)
    assert needle in str(err.value)


def random_beams(cfg, rng, batch):
    shape = (batch, cfg.n_antennas, cfg.n_beams)
    beams = rng.standard_normal(shape) + 1j * rng.standard_normal(shape)
    return normalise_power(beams, cfg.power_w)


def test_unknown_association_takes_the_strongest_beam_whatever_its_column():
    cfg = build_config({"scenario": "two-targets", "n_uavs": 2})
    rng = np.random.default_rng(0)
    uavs = np.broadcast_to(cfg.uav_positions0, (3, 2, 3))
    targets = np.broadcast_to(cfg.target_state0[:, :3], (3, 2, 3))
    beams = random_beams(cfg, rng, 3)
    los = Fading.draw(None, 3, 2, 2)
    known = evaluate_links(cfg, uavs, targets, beams, los)
    # point each target beam at its target: with the columns swapped, "unknown" finds them
    steer = evaluate_links(cfg, uavs, targets, beams, los, association="unknown")
    assert steer.sinr_comm.tolist() == known.sinr_comm.tolist()  # communication unchanged
    swapped = beams[..., [0, 1, 3, 2]]
    unknown = evaluate_links(cfg, uavs, targets, swapped, los, association="unknown")
    np.testing.assert_allclose(unknown.sinr_bs_sensing, steer.sinr_bs_sensing, rtol=1e-12)
    np.testing.assert_allclose(unknown.sinr_uav_sensing, steer.sinr_uav_sensing, rtol=1e-12)
    # a hypothesised target anywhere: the same SINRs as the links at the same points
    points = point_sensing_sinrs(cfg, uavs, targets, beams)  # (B, S, P)
    np.testing.assert_allclose(points[:, 0], steer.sinr_bs_sensing, rtol=1e-12)
    np.testing.assert_allclose(np.moveaxis(points[:, 1:], 1, 2), steer.sinr_uav_sensing,
                               rtol=1e-12)  # fmt: skip


def test_a_detection_where_no_sensor_can_detect_starts_no_track():
    bs = np.zeros(3)
    z = measure(np.array([[80.0, 20.0, 60.0, 1.0, 0.0, 0.0]]), bs)
    psi = np.diag([0.01, 1e-6, 1e-6, 0.01])[None]
    for p_d, born in ((lambda m: np.zeros(len(m)), False), (lambda m: np.full(len(m), 0.9), True)):
        tracker = GmPhdTracker(GmPhdConfig(), transition_matrix(1.0), process_noise(1.0, 0.5), bs)
        for _ in range(4):  # the same echo, slot after slot
            tracks = tracker.step(z, psi, p_d)
        assert (len(tracks) > 0) == born


def test_an_intruders_episode_is_scored_by_gospa_over_the_targets_in_the_air():
    cfg = build_config({"scenario": "intruders", "slots": 40})
    records = rollout(make_policy("search-zf", cfg, 0), cfg, 2, 0)
    summary = summarise(records, cfg, "search-zf", 0)
    assert summary["targets_entered"] >= 2 and 0 < summary["mean_gospa"] <= 20 * np.sqrt(2)
    assert summary["position_rmse_m"] is None  # slot k is not target k: GOSPA scores it
    # the missed part (m^p) is c^p / 2 per target in the air that no track is assigned to
    missed = records.gospa[..., 2] / (20.0**2 / 2)
    np.testing.assert_allclose(missed, np.round(missed), atol=1e-9)
    assert (missed <= records.target_present.sum(axis=-1)).all() and missed.max() >= 1
    assert summary["closest_target_approach_m"] > 0
