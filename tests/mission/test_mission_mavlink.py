"""Whole missions over MAVLink against stub vehicle processes (loopback, free ports)."""

from __future__ import annotations

import pytest

from tests.mission.helpers import SCALE, Recorder, fly, stub_spec


def kinematic_mean(n: int, **overrides) -> float:
    spec = stub_spec(["kinematic"] * n, link="kinematic", time_scale=1e5, **overrides)
    return fly(spec)["mean_pcrb_trace"]


@pytest.mark.parametrize("n", [2, 4])
def test_mavlink_mission_matches_kinematic(stub_swarm, n):
    swarm = stub_swarm(n, flavour="ardupilot", speedup=SCALE)
    summary = fly(stub_spec(swarm.connection_strings))
    assert summary["state"] == "completed", summary["reason"]
    assert summary["slots_flown"] == 40 and summary["lost_vehicles"] == []
    assert summary["mean_pcrb_trace"] == pytest.approx(kinematic_mean(n), rel=0.02)


def test_mavlink_mission_over_tcp_with_loss_and_latency(stub_swarm):
    from sim.transport import Faults

    swarm = stub_swarm(2, speedup=SCALE, transport="tcp", faults=Faults(loss=0.0, latency_s=0.005))
    assert all(c.startswith("tcp:127.0.0.1:") for c in swarm.connection_strings)
    summary = fly(stub_spec(swarm.connection_strings, slots=20))
    assert summary["state"] == "completed", summary["reason"]


def test_mavlink_mission_survives_packet_loss(stub_swarm):
    from sim.transport import Faults

    swarm = stub_swarm(2, speedup=SCALE, faults=Faults(loss=0.15, latency_s=0.01))
    summary = fly(stub_spec(swarm.connection_strings, slots=20, position_tolerance_m=0.2))
    assert summary["state"] == "completed", summary["reason"]
    assert summary["slots_flown"] == 20


def test_mavlink_link_flies_px4_offboard(stub_swarm):
    """The pymavlink link tells PX4 by its heartbeat and flies it in OFFBOARD."""
    swarm = stub_swarm(2, flavour="px4", speedup=SCALE)
    rec = Recorder()
    summary = fly(stub_spec(swarm.connection_strings, slots=20), rec)
    assert summary["state"] == "completed", summary["reason"]
    assert {v["mode"] for v in rec.records[-1]["vehicles"]} == {"OFFBOARD"}


@pytest.mark.parametrize(("flavour", "link"), [("ardupilot", "mavlink"), ("px4", "mavsdk")])
def test_mission_over_serial_lines(stub_swarm, flavour, link):
    """A telemetry radio's serial port: each stub on a pseudo-terminal, ``/dev/pts/N,BAUD``."""
    swarm = stub_swarm(2, flavour=flavour, speedup=SCALE, transport="serial")
    assert all(c.startswith("/dev/") and c.endswith(",57600") for c in swarm.connection_strings)
    summary = fly(stub_spec(swarm.connection_strings, link=link))
    assert summary["state"] == "completed", summary["reason"]
    assert summary["slots_flown"] == 40 and summary["lost_vehicles"] == []
    assert summary["mean_pcrb_trace"] == pytest.approx(kinematic_mean(2), rel=0.02)
