"""Invalid mission specs are refused before anything launches, naming the field."""

from __future__ import annotations

import pytest

from swarm_isac.config import ConfigError
from swarm_isac.mission.runner import MissionRunner
from swarm_isac.mission.spec import MissionSpec

GOOD = {"policy": "hover-zf", "vehicles": ["kinematic"] * 2, "link": "kinematic"}


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"slots": 0}, "slots"),
        ({"time_scale": 0}, "time_scale"),
        ({"link": "carrier-pigeon"}, "link"),
        ({"vehicles": []}, "vehicles"),
        ({"heartbeat_timeout_s": -1}, "heartbeat_timeout_s"),
        ({"on_vehicle_lost": "panic"}, "on_vehicle_lost"),
        ({"colour": "red"}, "colour"),
    ],
)
def test_bad_fields_are_named(change, field):
    with pytest.raises(ConfigError, match=field):
        MissionSpec.parse({**GOOD, **change})


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"config": {"n_uavs": 3}}, "vehicles"),
        ({"config": {"max_speed_mps": -1}}, "max_speed_mps"),
        ({"geofence_max_m": (10.0, 10.0, 100.0)}, "uav_start_positions_m"),
        ({"geofence_min_m": (0.0, 0.0, 500.0)}, "geofence_min_m"),
        ({"takeoff_altitude_m": 5.0}, "takeoff_altitude_m"),
        (
            {
                "link": "mavsdk",
                "vehicles": ["udpout:127.0.0.1:1", "udpout:127.0.0.1:2"],
                "signing_key": "k",
            },
            "signing_key",
        ),
        ({"link": "mavlink", "vehicles": ["udpout:127.0.0.1:1"] * 2}, "vehicles"),
    ],
)
def test_inconsistent_specs_fail_before_launch(change, field):
    with pytest.raises(ConfigError, match=field):
        MissionRunner(MissionSpec.parse({**GOOD, **change}))


def test_unknown_policy():
    with pytest.raises(ValueError, match="policy"):
        MissionRunner(MissionSpec.parse({**GOOD, "policy": "nope"}))


def test_the_scenario_is_the_base_of_the_config():
    spec = MissionSpec.parse({**GOOD, "scenario": "far-target", "config": {"power_w": 4.0}})
    cfg = spec.check()
    assert (cfg.scenario, cfg.target_start_position_m, cfg.power_w) == (
        "far-target", (200.0, 0.0, 80.0), 4.0)  # fmt: skip
    assert MissionSpec.parse(GOOD).check().target_start_position_m == (60.0, 0.0, 60.0)


@pytest.mark.parametrize(
    ("change", "needle"),
    [
        (
            {"scenario": "nowhere"},
            "scenario: unknown name 'nowhere' (known: any-target, far-target, intruders, "
            "paper, turning-target, two-targets)",
        ),
        ({"config": {"scenario": "far-target"}}, "config.scenario: 'far-target' differs"),
        ({"config": {"scenario": "nowhere"}}, "config.scenario: 'nowhere' differs"),
    ],
)
def test_unknown_or_contradicting_scenarios_are_refused(change, needle):
    with pytest.raises(ConfigError) as err:
        MissionSpec.parse({**GOOD, **change}).check()
    assert needle in str(err.value)
