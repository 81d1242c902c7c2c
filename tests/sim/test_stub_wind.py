"""The stub flies in wind (sim.wind): SITL's SIM_WIND_* parameters push the reported position
off the point the controller flies while the wind is not yet learnt -- a steady wind only as
it sets in, gusts all the time -- by the strength fitted to ArduCopter SITL."""

from __future__ import annotations

import numpy as np
import pytest

from sim.wind import COMPLIANCE_S, Wind
from tests.mission.helpers import SCALE, Recorder, fly, stub_spec


def test_a_steady_wind_pushes_only_while_it_sets_in():
    wind, north = Wind(seed=3), []
    for _ in range(1200):  # 60 s of 50 ms steps, from the south at 10 m/s (eased in: 5 s)
        wind.step(0.05, 10.0, 180.0, 0.0, 5.0, airborne=True)
        north.append(wind.offset_ned_m[0])
    assert 0.1 * 10.0 * COMPLIANCE_S < max(north) < 10.0 * COMPLIANCE_S  # downwind, then
    assert wind.offset_ned_m == pytest.approx([0.0, 0.0, 0.0], abs=1e-4 * COMPLIANCE_S)
    assert wind.learnt_mps == pytest.approx([10.0, 0.0], rel=1e-4)  # it leans into it
    wind.step(0.05, 10.0, 180.0, 0.0, 5.0, airborne=False)
    assert np.all(wind.offset_ned_m == 0.0)  # on the ground


def test_gusts_keep_pushing_in_proportion():
    def spread(turb_mps: float) -> np.ndarray:
        gusty, seen = Wind(seed=4), []
        for _ in range(20000):  # 1000 s
            gusty.step(0.05, 5.0, 90.0, turb_mps, 5.0, airborne=True)
            seen.append(gusty.offset_ned_m[:2].copy())
        return np.array(seen)

    two, four = spread(2.0), spread(4.0)
    assert np.abs(two.mean(axis=0)).max() < 0.1 * COMPLIANCE_S * 2.0  # no steady push
    assert 0.1 < two.std(axis=0).min() / (COMPLIANCE_S * 2.0) < 1.0
    assert four.std(axis=0) == pytest.approx(2.0 * two.std(axis=0), rel=0.1)


def test_a_mission_in_gusts_scores_the_reported_positions(stub_swarm):
    """hover-zf holds the UAVs; in gusts the stubs report themselves off the waypoints, and
    the records (the physics' positions) and the tracking error say so, while still air
    and a learnt steady wind leave them where they were sent."""
    cases = {  # gusts keep it metres off: the climb's position tolerance must allow that
        "calm": ({}, 0.05),
        "steady": ({"SIM_WIND_SPD": 10.0}, 0.05),
        "gusty": ({"SIM_WIND_SPD": 5.0, "SIM_WIND_TURB": 4.0}, 5.0),
    }
    runs = {}
    for name, (params, tolerance_m) in cases.items():
        swarm = stub_swarm(2, speedup=SCALE, origin_delay_s=0.0, params=params)
        rec = Recorder()
        spec = stub_spec(swarm.connection_strings, slots=60, position_tolerance_m=tolerance_m)
        summary = fly(spec, rec)
        assert summary["state"] == "completed", summary["reason"]
        positions = np.array([r["uav_positions"] for r in rec.records[20:]])  # (40, 2, 3)
        errors = np.array([r["tracking_error_m"] for r in rec.records[20:]])
        runs[name] = positions, errors
    calm, steady, gusty = runs["calm"], runs["steady"], runs["gusty"]
    # the wind is learnt by slot 20 (the lead targets leave a few cm of settling, and a
    # report includes the motion since the stub's last 0.1 s model step)
    assert calm[1].max() < 0.05 and steady[1].max() < 0.05
    assert gusty[1].mean() > 0.05 * COMPLIANCE_S * 4.0
    # scored where they reported themselves: where gusts took them, and nowhere else
    # both stopped within 0.05 m of the starts (as reported: the motion of a part step on)
    assert np.abs(steady[0] - calm[0]).max() < 0.15
    assert np.linalg.norm(np.diff(gusty[0], axis=0), axis=-1).mean() > 0.05  # jostled
    assert np.abs(np.diff(calm[0], axis=0)).max() < 1e-2  # held still (lead targets: mm)
