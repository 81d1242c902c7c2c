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


@pytest.mark.parametrize(
    ("given", "url"),
    [
        ("udpout:127.0.0.1:14550", "udpout://127.0.0.1:14550"),
        ("udpin:0.0.0.0:14540", "udpin://0.0.0.0:14540"),
        ("tcp:10.0.0.2:5760", "tcpout://10.0.0.2:5760"),
        ("/dev/ttyUSB0,57600", "serial:///dev/ttyUSB0:57600"),
        ("/dev/ttyACM0", "serial:///dev/ttyACM0:57600"),
        ("serial:///dev/ttyS1:921600", "serial:///dev/ttyS1:921600"),
    ],
)
def test_connection_strings_translate_to_mavsdk_urls(given, url):
    from swarm_isac.mission.links.mavsdk_link import mavsdk_url

    assert mavsdk_url(given) == url
