"""Missions on stub vehicles over MAVLink keep clear of what they must not touch: an intruder
flying straight at the UAVs (the target standoff), and a no-fly zone standing between the
UAVs and their target."""

from __future__ import annotations

import numpy as np
import pytest

from swarm_isac.config.zones import closest_zone_m
from swarm_isac.env.core import REACH_MARGIN_M
from tests.mission.helpers import Recorder, fly, stub_spec

KEEP_SCALE = 10.0  # a 100 ms slot: the ground station's work with the response model fits


def test_an_intruder_flying_at_the_uavs_never_comes_inside_the_standoff(stub_swarm):
    swarm = stub_swarm(2, speedup=KEEP_SCALE, origin_delay_s=0.0)
    spec = stub_spec(
        swarm.connection_strings, slots=50, time_scale=KEEP_SCALE, position_tolerance_m=1.0,
        targets=[{"start_position_m": [110.0, 0.0, 70.0], "start_velocity_mps": [-3.0, 0, 0]}],
    )  # fmt: skip
    rec = Recorder()
    summary = fly(spec, rec)
    assert summary["state"] == "completed", summary["reason"]
    assert summary["min_target_standoff_m"] == 20.0
    # never inside the standoff, less what the filter cannot know: how far a UAV and the
    # target close while the ground station is late (its latest read of the positions after
    # a slot's end, and its slot latency, here in mission time: at x10 a 20 ms stall of a
    # loaded host is 0.2 s). The vehicles' departures from the response model are the
    # filter's own margin (REACH_MARGIN_M). Unloaded the approach was 21.4-22.3 m; under two
    # busy loops 19.2-22.6, with up to 0.25 s late reads
    cfg = spec.check()
    late_s = max(r["time_s"] - r["slot"] * cfg.slot_duration_s for r in rec.records)
    late_s += summary["slot_latency_ms_p99"] * 1e-3 * KEEP_SCALE
    closing_mps = cfg.max_speed_mps + 3.0  # a UAV at top speed, the target at its 3 m/s
    assert summary["closest_target_approach_m"] >= 20.0 - closing_mps * max(late_s, 0.0)
    truth = np.array([r["target_truth"][:3] for r in rec.records])
    assert truth[-1, 0] < 0.0  # it flew on through where the UAVs started (x = 30 m)


def test_uavs_fly_round_a_no_fly_zone_on_their_way_to_the_target(stub_swarm):
    """approach-zf heads straight for the target, through a mast 20 m across; mpc-zf round
    zones is tested offline (tests/env/test_zones.py): at this time scale its slot is longer
    than the wall-clock slot."""
    zones = [{"name": "mast", "centre_m": [75.0, 0.0], "radius_m": 10.0}]
    swarm = stub_swarm(2, speedup=KEEP_SCALE, origin_delay_s=0.0)
    spec = stub_spec(
        swarm.connection_strings, policy="approach-zf", slots=45, time_scale=KEEP_SCALE,
        position_tolerance_m=1.0, config={"no_fly_zones": zones},
        targets=[{"start_position_m": [150.0, 0.0, 70.0], "start_velocity_mps": [0, 0, 0]}],
    )  # fmt: skip
    rec = Recorder()
    summary = fly(spec, rec)
    assert summary["state"] == "completed", summary["reason"]
    cfg = spec.check()
    positions = np.array([r["uav_positions"] for r in rec.records])
    closest = summary["closest_no_fly_zone_m"]
    assert closest == pytest.approx(closest_zone_m(cfg.no_fly_zones, positions))
    # never inside; and as far out as the filter keeps them (zone_clearance_m), less what it
    # cannot know: the vehicles' acceleration (REACH_MARGIN_M, as for the standoff) and how
    # far they fly at top speed while the ground station works (its slot latency, here in
    # mission time)
    late_s = summary["slot_latency_ms_p99"] * 1e-3 * KEEP_SCALE
    assert closest > 0.0
    assert closest >= cfg.zone_clearance_m - REACH_MARGIN_M - cfg.max_speed_mps * late_s
    # past the mast's far side (x = 85 m), on to the target's standoff (x = 130 m); how far
    # past depends on how fast the ground station ran, so no more is asked. 45 slots: after
    # 30, a loaded host's late slots once left a UAV at 84.5 m
    mast = zones[0]
    assert positions[-1, :, 0].min() > mast["centre_m"][0] + mast["radius_m"]
