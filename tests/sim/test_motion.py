"""The stub's point mass stops on its target, however coarse its time steps."""

from __future__ import annotations

import numpy as np
import pytest

from sim.motion import MotionLimits, PointMass


@pytest.mark.parametrize("dt_s", [0.005, 0.05, 0.2, 1.0])
def test_a_position_target_is_reached_without_overshoot(dt_s):
    body = PointMass(MotionLimits())
    target = np.array([0.0, 0.0, -6.0])
    path = []
    for _ in range(int(20.0 / dt_s)):
        body.step(dt_s, target)
        path.append(body.position_ned_m[2])
    assert min(path) >= -6.0 - 1e-9  # the climb never passes RTL_ALT's 6 m
    assert body.position_ned_m == pytest.approx(target, abs=1e-9)
    assert np.all(body.velocity_ned_mps == 0.0)


def test_braking_keeps_to_the_acceleration_limit():
    limits = MotionLimits(max_speed_h_mps=10.0)
    body = PointMass(limits)
    dt_s, positions = 0.1, [0.0]
    for _ in range(100):
        body.step(dt_s, np.array([20.0, 0.0, 0.0]))
        positions.append(body.position_ned_m[0])
    speeds = np.diff(positions, prepend=0.0) / dt_s  # what each step flew, from rest to rest
    assert np.abs(np.diff(speeds)).max() <= limits.max_accel_mps2 * dt_s + 1e-9
    assert speeds.max() == pytest.approx(limits.max_speed_h_mps)
    assert body.position_ned_m[0] == pytest.approx(20.0, abs=1e-9)
