"""The stub's body flies the project's vehicle response model, whatever its tick, and the
ground stops it."""

from __future__ import annotations

import numpy as np
import pytest

from sim.motion import MotionLimits, PointMass
from swarm_isac.vehicles import NED_TO_UP, Motion, advance, response_params


@pytest.mark.parametrize("dt_s", [0.01, 0.05, 0.2, 1.0])
@pytest.mark.parametrize("name", ["arducopter", "px4"])
def test_the_stub_flies_the_response_model_at_any_tick(dt_s, name):
    p = response_params(name)
    limits = MotionLimits(p.speed_h_mps, p.speed_up_mps, p.speed_down_mps)
    body = PointMass(limits, p)
    target_ned = np.array([25.0, -8.0, -12.0])
    for _ in range(round(6.0 / dt_s)):
        body.step(dt_s, target_ned)
    model = advance(p, Motion.at_rest(np.zeros(3)), target_ned * NED_TO_UP, 6.0)
    np.testing.assert_allclose(body.position_ned_m, model.position_m * NED_TO_UP, atol=1e-9)
    np.testing.assert_allclose(body.velocity_ned_mps, model.velocity_mps * NED_TO_UP, atol=1e-9)


def test_the_stub_follows_the_speed_limits_of_the_moment():
    body = PointMass(MotionLimits(max_speed_h_mps=3.0))
    for _ in range(200):
        body.step(0.05, np.array([100.0, 0.0, 0.0]))
    assert body.velocity_ned_mps[0] == pytest.approx(3.0, rel=1e-6)


def test_the_ground_stops_a_descent_and_a_near_target_is_snapped_onto():
    body = PointMass(MotionLimits())
    body.step(30.0, np.array([0.0, 0.0, 5.0]))  # a target below ground
    assert body.position_ned_m[2] == 0.0 and not body.velocity_ned_mps.any()
    assert body.on_ground
    body.step(60.0, np.array([0.0, 0.0, -6.0]))
    np.testing.assert_array_equal(body.position_ned_m, [0.0, 0.0, -6.0])  # at rest on it
    assert not body.velocity_ned_mps.any()
