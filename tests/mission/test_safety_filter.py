"""Property tests: no command leaving the mission's safety filter breaks a limit."""

from __future__ import annotations

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from swarm_isac.env.safety import SafetyLimits, safe_waypoints
from swarm_isac.mission.runner import MissionRunner
from swarm_isac.mission.spec import MissionSpec

LIMITS = SafetyLimits(5.0, 5.0, 10.0, (-100.0, -100.0, 0.0), (100.0, 100.0, 120.0))


def _pairwise_min(p: np.ndarray) -> float:
    d = np.linalg.norm(p[:, None] - p[None], axis=-1)
    return float(d[np.triu_indices(len(p), 1)].min())


@settings(max_examples=300, deadline=None)
@given(
    st.integers(2, 6).flatmap(
        lambda n: st.tuples(
            arrays(float, (n, 3), elements=st.floats(-99.0, 99.0)),
            arrays(float, (n, 3), elements=st.floats(-1e4, 1e4)),
        )
    )
)
def test_filtered_commands_respect_every_limit(case):
    prev, cand = case
    prev[:, 2] = np.abs(prev[:, 2]) + 10.0  # above the floor, below the ceiling
    assume(_pairwise_min(prev) >= LIMITS.min_separation_m)
    out = safe_waypoints(prev[None], cand[None], LIMITS)[0]
    tol = 1e-6
    assert np.all(np.linalg.norm(out - prev, axis=-1) <= LIMITS.max_step_m + tol)
    assert _pairwise_min(out) >= LIMITS.min_separation_m - tol
    assert np.all(out[:, 2] >= LIMITS.altitude_floor_m - tol)
    assert np.all(out >= np.array(LIMITS.box_min_m) - tol)
    assert np.all(out <= np.array(LIMITS.box_max_m) + tol)


def test_the_runner_filters_with_the_mission_geofence():
    spec = MissionSpec(
        policy="random",
        vehicles=["kinematic"] * 2,
        link="kinematic",
        geofence_min_m=(-50.0, -60.0, 0.0),
        geofence_max_m=(70.0, 80.0, 90.0),
        config={"max_speed_mps": 3.0, "min_separation_m": 7.0, "altitude_floor_m": 12.0},
    )
    limits = MissionRunner(spec).limits
    assert limits == SafetyLimits(3.0, 7.0, 12.0, (-50.0, -60.0, 0.0), (70.0, 80.0, 90.0))
    zoned = spec.model_copy(
        update={"config": {**spec.config, "no_fly_zones": [{"centre_m": [0, 0], "radius_m": 5}]}}
    )
    limits = MissionRunner(zoned).limits
    assert len(limits.zones) == 1 and limits.zones[0].radius_m == 5.0
    assert limits.zone_clearance_m == 1.5 and limits.box_max_m == (70.0, 80.0, 90.0)
