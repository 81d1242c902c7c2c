"""The stub's body flies the project's vehicle response model, whatever its tick, and the
ground stops it."""

from __future__ import annotations

import numpy as np
import pytest

from sim.motion import MotionLimits, PointMass
from swarm_isac.vehicles import NED_TO_UP, Motion, advance, advance_to_moment, response_params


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


def test_the_stub_reports_where_it_is_between_the_model_steps():
    """Telemetry tells the present: the last step's state moved on for the time since."""
    p = response_params("arducopter")
    body = PointMass(MotionLimits(p.speed_h_mps, p.speed_up_mps, p.speed_down_mps), p)
    target_ned = np.array([60.0, 0.0, -10.0])
    body.step(2.0, target_ned)  # whole steps: the report is the model's state
    np.testing.assert_array_equal(body.reported_position_ned_m, body.position_ned_m)
    stepped, velocity = body.position_ned_m.copy(), body.velocity_ned_mps.copy()
    body.step(0.4 * p.step_s, target_ned)  # within a step: the model has not moved
    np.testing.assert_array_equal(body.position_ned_m, stepped)
    np.testing.assert_allclose(body.reported_position_ned_m, stepped + 0.4 * p.step_s * velocity)
    body.step(0.6 * p.step_s, target_ned)  # the step completes: on the model again
    np.testing.assert_allclose(body.reported_position_ned_m, body.position_ned_m, atol=1e-12)
    assert np.linalg.norm(body.position_ned_m - stepped) > 0.1


@pytest.mark.parametrize(("duration_s", "rest_s"), [(0.55, 0.05), (1.0, 0.0), (2.37, 0.07)])
def test_the_ground_station_predicts_what_the_stub_will_report(duration_s, rest_s):
    """advance_to_moment (the plan-ahead's prediction) puts a vehicle where the stub reports
    it after the same time under the same target, between model steps or not."""
    p = response_params("arducopter")
    body = PointMass(MotionLimits(p.speed_h_mps, p.speed_up_mps, p.speed_down_mps), p)
    target_ned = np.array([40.0, 15.0, -20.0])
    body.step(duration_s, target_ned)
    at = advance_to_moment(p, Motion.at_rest(np.zeros(3)), target_ned * NED_TO_UP, duration_s)
    np.testing.assert_allclose(body.reported_position_ned_m, at.position_m * NED_TO_UP, atol=1e-9)
    whole = advance(p, Motion.at_rest(np.zeros(3)), target_ned * NED_TO_UP, duration_s)
    moved_on = rest_s * np.linalg.norm(whole.velocity_mps)  # after the last whole 0.1 s step
    assert np.linalg.norm(at.position_m - whole.position_m) == pytest.approx(moved_on, abs=1e-12)
