"""The target truth models of ``target_motion`` (swarm_isac.tracking.truth)."""

import numpy as np
import pytest

from swarm_isac.config import ConfigError, build_config
from swarm_isac.config.motion import (
    ConstantAcceleration,
    CoordinatedTurn,
    Singer,
    Turn,
    WaypointPath,
)
from swarm_isac.env import IsacCore
from swarm_isac.env.seeding import BatchSeeds
from swarm_isac.tracking import ground_truth
from swarm_isac.tracking.motion import turn_step
from swarm_isac.tracking.truth import truth_path

START = np.array([[60.0, 0.0, 60.0, 3.0, 4.0, -0.5]])


def test_constant_acceleration_is_the_papers_truth_bit_for_bit():
    a = np.array([[0.02, -0.02, 0.02]])
    ours = truth_path(ConstantAcceleration(), START, a, 100, 1.0)
    assert np.array_equal(ours, ground_truth(START, a, 100, 1.0))


def test_default_motion_leaves_the_papers_episode_unchanged(cfg):
    core = IsacCore(cfg, batch=2, seed=3)
    want = ground_truth(
        cfg.target_state0[0], np.asarray(cfg.target_acceleration_mps2), cfg.slots, 1.0, 2
    )
    assert isinstance(cfg.target_motion, ConstantAcceleration)
    assert np.array_equal(core.truth_path[:, :, 0], want)


def test_coordinated_turn_turns_at_its_rate_in_its_slots_only():
    motion = CoordinatedTurn(turns=[Turn(start_slot=10, stop_slot=40, rate_dps=3.0)])
    path = truth_path(motion, START, np.zeros((1, 3)), 60, 1.0)[0]
    speed = np.linalg.norm(path[:, 3:5], axis=1)
    np.testing.assert_allclose(speed, 5.0, rtol=1e-12)  # a coordinated turn keeps the speed
    np.testing.assert_allclose(path[:, 5], -0.5)  # and the climb rate
    heading = np.unwrap(np.arctan2(path[:, 4], path[:, 3]))
    np.testing.assert_allclose(np.diff(heading)[10:40], np.deg2rad(3.0), atol=1e-12)
    np.testing.assert_allclose(np.diff(heading)[:10], 0.0, atol=1e-12)
    np.testing.assert_allclose(np.diff(heading)[40:], 0.0, atol=1e-12)
    # during the turn the target stays on a circle of radius v / omega
    radius = 5.0 / np.deg2rad(3.0)
    centre = path[10, :2] + radius * np.array([-0.8, 0.6])  # left of the heading (3, 4)/5
    np.testing.assert_allclose(np.linalg.norm(path[10:41, :2] - centre, axis=1), radius, rtol=1e-9)


def test_turn_step_is_continuous_at_zero_rate():
    state = START.repeat(3, axis=0)
    straight = turn_step(state, np.zeros(3), 1.0)
    np.testing.assert_allclose(straight[:, :3], state[:, :3] + state[:, 3:], atol=1e-12)
    for rate in (1e-6, 1e-4 - 1e-9, 1e-4 + 1e-9):
        nearly = turn_step(state, np.full(3, rate), 1.0)
        np.testing.assert_allclose(nearly, straight, atol=10 * rate)


def test_singer_accelerations_are_gauss_markov_with_the_configured_statistics():
    motion = Singer(time_constant_s=4.0, acceleration_sigma_mps2=0.5)
    rng = BatchSeeds(7, 4000).spawn_per_environment()
    path = truth_path(motion, START.repeat(4000, axis=0), None, 40, 1.0, motion_rng=rng)
    acc = np.diff(path[:, :, 3:], axis=1)  # the acceleration held over each slot, (B, T, 3)
    assert abs(acc.std() - 0.5) < 0.02
    lag1 = np.mean(acc[:, 1:] * acc[:, :-1]) / np.mean(acc**2)
    assert abs(lag1 - np.exp(-1.0 / 4.0)) < 0.02
    # positions integrate the held acceleration exactly
    np.testing.assert_allclose(
        path[:, 1:, :3], path[:, :-1, :3] + path[:, :-1, 3:] + 0.5 * acc, atol=1e-9
    )


def test_singer_in_the_core_draws_per_environment():
    cfg = build_config(None, {"target_motion": {"model": "singer"}})
    one = IsacCore(cfg, batch=3, seed=[5, 6, 7]).truth_path
    alone = IsacCore(cfg, batch=1, seed=[6]).truth_path
    assert np.array_equal(one[1], alone[0]) and not np.array_equal(one[0], one[1])


def test_waypoint_path_flies_each_leg_at_its_speed_and_holds_at_the_end():
    points = [(60.0, 10.0, 60.0), (60.0, 10.0, 70.0), (50.0, 10.0, 70.0)]
    motion = WaypointPath(waypoints_m=points, speed_mps=3.0)
    path = truth_path(motion, START, None, 20, 1.0)[0]
    # 30 m of path at 3 m a slot: the corners are turned within a slot, on the path
    np.testing.assert_allclose(path[3, :3], (60.0, 9.0, 60.0), atol=1e-9)
    np.testing.assert_allclose(path[4, :3], (60.0, 10.0, 62.0), atol=1e-9)
    np.testing.assert_allclose(path[7, :3], (59.0, 10.0, 70.0), atol=1e-9)
    np.testing.assert_allclose(path[10:, :3], np.broadcast_to(points[-1], (11, 3)), atol=1e-9)
    np.testing.assert_allclose(path[10:, 3:], 0.0)
    np.testing.assert_allclose(np.linalg.norm(path[1:10, 3:], axis=1), 3.0)
    np.testing.assert_allclose(path[4, 3:], (0.0, 0.0, 3.0))  # the velocity of the leg it is on


@pytest.mark.parametrize(
    ("sets", "needle"),
    [
        ({"target_motion": {"model": "spiral"}}, "target_motion"),
        (
            {
                "target_motion": {
                    "model": "coordinated_turn",
                    "turns": [{"start_slot": 5, "stop_slot": 3, "rate_dps": 3}],
                }
            },
            "stop_slot: must be > start_slot = 5",
        ),
        (
            {
                "target_motion": {
                    "model": "coordinated_turn",
                    "turns": [
                        {"start_slot": 0, "stop_slot": 10, "rate_dps": 3},
                        {"start_slot": 5, "stop_slot": 20, "rate_dps": -3},
                    ],
                }
            },
            "turns: each turn must start at or after",
        ),
        (
            {
                "target_motion": {
                    "model": "coordinated_turn",
                    "turns": [{"start_slot": 0, "stop_slot": 10, "rate_dps": 300}],
                }
            },
            "rate_dps",
        ),
        ({"target_motion": {"model": "waypoints", "waypoints_m": []}}, "waypoints_m"),
        ({"target_motion": {"model": "singer", "time_constant_s": 0}}, "time_constant_s"),
        (
            {"target_motion": {"model": "singer"}, "truth_process_noise": True},
            "truth_process_noise: adds NCV noise to the paper's constant_acceleration",
        ),
    ],
)
def test_bad_motion_is_refused_naming_the_field(sets, needle):
    with pytest.raises(ConfigError, match=needle):
        build_config(None, sets)
