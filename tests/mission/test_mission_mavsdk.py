"""A mission over MAVSDK (native 4.x binding) against the PX4-flavour stub."""

from __future__ import annotations

import pytest

from tests.mission.helpers import SCALE, Recorder, fly, stub_spec


def test_mavsdk_mission_against_px4_stubs(stub_swarm):
    swarm = stub_swarm(2, flavour="px4", speedup=SCALE)
    rec = Recorder()
    summary = fly(stub_spec(swarm.connection_strings, link="mavsdk", slots=30), rec)
    assert summary["state"] == "completed", summary["reason"]
    assert summary["slots_flown"] == 30
    assert {v["mode"] for v in rec.records[-1]["vehicles"]} == {"OFFBOARD"}
    ref = fly(stub_spec(["kinematic"] * 2, link="kinematic", slots=30, time_scale=1e5))
    assert summary["mean_pcrb_trace"] == pytest.approx(ref["mean_pcrb_trace"], rel=0.02)
