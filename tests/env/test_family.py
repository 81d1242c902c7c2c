"""The any-target family: each episode's target start drawn from its seed, within the ranges."""

import numpy as np
import pytest

from swarm_isac.config import ConfigError, build_config, load_config
from swarm_isac.env import IsacCore

FAMILY_SEEDS = list(range(400))


@pytest.fixture(scope="module")
def family_core():
    cfg = load_config(scenario="any-target")
    return cfg, IsacCore(cfg, batch=len(FAMILY_SEEDS), seed=FAMILY_SEEDS)


def test_draws_fill_the_ranges_and_keep_the_altitude_bounds(family_core):
    cfg, core = family_core
    fam = cfg.target_family
    start = core.truth_path[:, 0, 0]
    horizontal = np.linalg.norm(start[:, :2], axis=1)
    speed = np.linalg.norm(start[:, 3:], axis=1)
    assert fam.horizontal_distance_m == (30.0, 250.0) and fam.speed_mps == (0.0, 2.0)
    assert horizontal.min() >= 30.0 and horizontal.max() <= 250.0
    assert start[:, 2].min() >= 40.0 and start[:, 2].max() <= 120.0
    assert speed.max() <= 2.0 + 1e-9
    # uniform spreads: each quarter of each range is hit (400 draws, P(miss) ~ 1e-50)
    for values, (lo, hi) in (
        (horizontal, fam.horizontal_distance_m),
        (start[:, 2], fam.altitude_m),
    ):
        counts = np.histogram(values, bins=4, range=(lo, hi))[0]
        assert counts.min() > 60, counts
    azimuth = np.arctan2(start[:, 1], start[:, 0])
    assert np.histogram(azimuth, bins=4, range=(-np.pi, np.pi))[0].min() > 60
    # the whole episode stays within 20-150 m, and some episodes are pressed to the bounds
    z = core.truth_path[:, :, 0, 2]
    assert z.min() >= 20.0 - 1e-6 and z.max() <= 150.0 + 1e-6
    # about half the episodes accelerate: their truth is not a straight line
    curvature = core.truth_path[:, 2, 0, 3:] - core.truth_path[:, 1, 0, 3:]
    accelerated = np.abs(curvature).max(axis=1) > 0
    assert 150 < accelerated.sum() < 250
    assert np.allclose(curvature[accelerated], cfg.target_acceleration_mps2)


def test_the_estimate_starts_at_the_drawn_state(family_core):
    _, core = family_core
    assert np.array_equal(core.estimate, core.truth_path[:, 0])


def test_same_seed_same_geometry_in_any_batch(family_core):
    cfg, core = family_core
    alone = IsacCore(cfg, batch=1, seed=[FAMILY_SEEDS[7]])
    assert np.array_equal(alone.truth_path[0], core.truth_path[7])
    pair = IsacCore(cfg, batch=2, seed=[FAMILY_SEEDS[9], FAMILY_SEEDS[3]])
    assert np.array_equal(pair.truth_path, core.truth_path[[9, 3]])


def test_one_seed_for_the_batch_draws_per_environment():
    cfg = load_config(scenario="any-target")
    a, b = IsacCore(cfg, batch=8, seed=5), IsacCore(cfg, batch=8, seed=5)
    assert np.array_equal(a.truth_path, b.truth_path)
    starts = a.truth_path[:, 0, 0, :3]
    assert len({tuple(row) for row in starts.round(6)}) == 8
    # episode b's geometry under seed S is the same whatever the batch size
    assert np.array_equal(IsacCore(cfg, batch=3, seed=5).truth_path[:, 0], a.truth_path[:3, 0])
    a.reset()  # the next episode of the same seeds draws new geometries
    assert not np.allclose(a.truth_path[:, 0, 0, :3], starts)


def test_simulate_evaluate_mission_and_replay_draw_alike():
    """simulate/evaluate (rollout), a mission (IsacCore, batch 1) and replay under seed S
    start the target at the same place."""
    from swarm_isac.experiments.replay import replay
    from swarm_isac.experiments.rollout import rollout
    from swarm_isac.policies import make_policy

    cfg = load_config(None, ["slots=2"], scenario="any-target")
    records = rollout(make_policy("hover-zf", cfg), cfg, 4, 11)
    mission = IsacCore(cfg, batch=1, seed=11)
    assert np.array_equal(mission.truth_path[0], records.truth[0])
    m, n = cfg.n_antennas, cfg.n_uavs
    slot = {
        "uav_positions": cfg.uav_positions0.tolist(),
        "beams": {"re": np.ones((m, n + 1)).tolist(), "im": np.zeros((m, n + 1)).tolist()},
    }
    data = {"config": {"scenario": "any-target"}, "evaluate_at": "true", "slots": [slot] * 2}
    moved = replay({**data, "geometry_seed": 11})["mean_pcrb_trace"]
    assert moved != replay({**data, "geometry_seed": 12})["mean_pcrb_trace"]
    fixed = {
        "scenario": "paper",
        "target_family": None,
        "target_start_position_m": records.truth[0, 0, 0, :3].tolist(),
        "target_start_velocity_mps": records.truth[0, 0, 0, 3:].tolist(),
        "target_acceleration_mps2": (
            records.truth[0, 2, 0, 3:] - records.truth[0, 1, 0, 3:]
        ).tolist(),
    }
    assert moved == pytest.approx(replay({**data, "config": fixed})["mean_pcrb_trace"], rel=1e-9)


def test_fixed_presets_are_untouched_by_the_family_stream():
    """paper and far-target draw no geometry stream: their episodes stay as they were."""
    cfg = load_config(scenario="paper")
    core = IsacCore(cfg, batch=3, seed=[1, 2, 3])
    assert np.allclose(core.truth_path[:, 0], cfg.target_state0)


def test_ranges_are_keys_and_bad_ones_name_the_field():
    narrow = build_config(
        {"scenario": "any-target", "target_family": {"horizontal_distance_m": [100, 100]}}
    )
    core = IsacCore(narrow, batch=16, seed=0)
    assert np.allclose(np.linalg.norm(core.truth_path[:, 0, 0, :2], axis=1), 100.0)
    with pytest.raises(ConfigError, match=r"target_family.speed_mps: needs 0.0 <= low <= high"):
        build_config({"scenario": "any-target", "target_family": {"speed_mps": [3, 1]}})
    with pytest.raises(ConfigError, match="altitude_m: the start altitudes must lie within"):
        build_config({"scenario": "any-target", "target_family": {"altitude_m": [40, 200]}})


def test_fixing_the_start_on_the_family_is_refused_but_paper_takes_it():
    with pytest.raises(ConfigError, match="target_start_position_m: scenario 'any-target' draws"):
        load_config(scenario="any-target", sets=["target_start_position_m=[150, 80, 80]"])
    fixed = load_config(scenario="paper", sets=["target_start_position_m=[150, 80, 80]"])
    core = IsacCore(fixed, batch=2, seed=0)
    assert np.allclose(core.truth_path[:, 0, 0, :3], [150, 80, 80])


def test_a_saved_family_config_loads_again(tmp_path):
    cfg = load_config(scenario="any-target", sets=["n_uavs=4"])
    path = tmp_path / "config.yaml"
    cfg.save(path)
    assert "target_start_position_m" not in path.read_text()
    assert load_config(path) == cfg
