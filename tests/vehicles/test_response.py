"""The vehicle response model: ideal is the paper's vehicle bit for bit; the fitted ones keep
their limits, are batched, and fly the same path whatever the caller's time step."""

from __future__ import annotations

import numpy as np
import pytest

from swarm_isac.vehicles import Motion, ResponseClock, advance, response_params
from swarm_isac.vehicles.response import step

ARDUCOPTER = response_params("arducopter")


def test_ideal_is_at_the_waypoint_at_once(rng):
    start = Motion.at_rest(rng.normal(size=(4, 3, 3)) * 50)
    waypoints = rng.normal(size=(4, 3, 3)) * 50
    flown = advance(response_params("ideal"), start, waypoints, 1.0)
    np.testing.assert_array_equal(flown.position_m, waypoints)
    assert not flown.velocity_mps.any()


def test_an_unknown_response_names_the_allowed_ones():
    with pytest.raises(ValueError, match="vehicle_response: unknown 'dji', allowed: ideal"):
        response_params("dji")


@pytest.mark.parametrize("name", ["arducopter", "px4"])
def test_a_long_step_keeps_the_speed_acceleration_and_jerk_limits(name):
    p = response_params(name)
    motion, path = Motion.at_rest(np.zeros(3)), []
    for _ in range(int(30.0 / p.step_s)):
        motion = step(p, motion, np.array([120.0, 0.0, 0.0]), np.zeros(3))
        path.append((motion.velocity_mps[0], motion.acceleration_mps2[0]))
    speed, accel = np.array(path).T
    assert speed.max() == pytest.approx(p.speed_h_mps, rel=0.01)
    assert speed.max() <= p.speed_h_mps * (1 + 1e-9)
    assert np.abs(accel).max() <= p.accel_h_mps2 + 1e-9
    assert np.abs(np.diff(accel)).max() <= p.jerk_h_mps3 * p.step_s + 1e-9
    assert motion.position_m[0] == pytest.approx(120.0, abs=0.5)  # stopped near it


def test_climb_and_descent_keep_their_own_limits():
    p = ARDUCOPTER
    up = advance(p, Motion.at_rest(np.zeros(3)), np.array([0.0, 0.0, 40.0]), 8.0)
    down = advance(p, Motion.at_rest(np.array([0.0, 0.0, 40.0])), np.zeros(3), 8.0)
    assert up.velocity_mps[2] == pytest.approx(p.speed_up_mps, rel=0.01)
    assert down.velocity_mps[2] == pytest.approx(-p.speed_down_mps, rel=0.01)


def test_batched_is_each_vehicle_alone(rng):
    start = Motion(rng.normal(size=(5, 2, 3)) * 20, rng.normal(size=(5, 2, 3)),
                   np.zeros((5, 2, 3)))  # fmt: skip
    targets = rng.normal(size=(5, 2, 3)) * 20
    batch = advance(ARDUCOPTER, start, targets, 1.0)
    for b in range(5):
        for n in range(2):
            one = Motion(start.position_m[b, n], start.velocity_mps[b, n], np.zeros(3))
            alone = advance(ARDUCOPTER, one, targets[b, n], 1.0)
            np.testing.assert_allclose(batch.position_m[b, n], alone.position_m, atol=1e-12)


@pytest.mark.parametrize("tick_s", [0.01, 0.05, 0.2, 1.0])
def test_the_clock_flies_the_same_path_at_any_tick(tick_s):
    """The stub ticks on the wall clock times its speed-up; the path must not care."""
    clock, motion = ResponseClock(ARDUCOPTER), Motion.at_rest(np.zeros(3))
    target = np.array([30.0, -10.0, 5.0])
    for _ in range(round(10.0 / tick_s)):
        motion, _, _ = clock.run(motion, tick_s, target)
    reference = advance(ARDUCOPTER, Motion.at_rest(np.zeros(3)), target, 10.0)
    np.testing.assert_allclose(motion.position_m, reference.position_m, atol=1e-9)


def test_a_target_with_velocity_moves_on_for_arducopter_not_for_px4():
    v = np.array([3.0, 0.0, 0.0])
    for name, moves in (("arducopter", True), ("px4", False)):
        p = response_params(name)
        clock = ResponseClock(p)
        _, target, steps = clock.run(Motion.at_rest(np.zeros(3)), 1.0, np.zeros(3), v)
        assert steps == round(1.0 / p.step_s)
        np.testing.assert_allclose(target, v * 1.0 if moves else np.zeros(3), atol=1e-12)
