"""Forwarding for other ground stations: the target form, its checks, and a pymavlink
listener on 127.0.0.1 watching a real stub mission."""

from __future__ import annotations

import threading
import time
from collections import Counter

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from swarm_isac.cli import main
from swarm_isac.config import ConfigError
from swarm_isac.mission.links.forward import parse_forward
from swarm_isac.mission.runner import MissionRunner
from swarm_isac.mission.spec import MissionSpec
from tests.mission.helpers import SCALE, Recorder, stub_spec


@pytest.mark.parametrize(
    ("text", "parsed"),
    [
        ("udpout:127.0.0.1:14550", ("127.0.0.1", 14550)),
        ("udpout:qgc.local:1", ("qgc.local", 1)),
        ("udpout:[::1]:65535", ("::1", 65535)),
    ],
)
def test_forward_targets_parse(text, parsed):
    assert parse_forward(text) == parsed


@pytest.mark.parametrize(
    "text",
    ["udp:127.0.0.1:14550", "udpin:0.0.0.0:14550", "udpout:127.0.0.1", "udpout:h:0",
     "udpout:h:65536", "tcp:h:5760", "udpout::14550", "udpout:h:14550 "],
)  # fmt: skip
def test_other_forms_are_refused_with_the_accepted_one(text):
    with pytest.raises(ValueError, match=r"accepted form: udpout:HOST:PORT"):
        parse_forward(text)


def test_cli_bad_forward_exits_2_naming_the_flag_and_the_form(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["mission", "--vehicle", "udpout:127.0.0.1:9", "--forward", "udp:127.0.0.1:1"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "argument --forward" in err and "udpout:HOST:PORT" in err


@pytest.mark.parametrize(
    ("change", "needle"),
    [
        ({"link": "kinematic", "vehicles": ["k"]}, "link 'kinematic' has no MAVLink"),
        ({"forward": ["udpout:127.0.0.1:9"]}, "udpout:127.0.0.1:9 is also a vehicle"),
        ({"forward": ["udpout:h:1", "udpout:h:1"]}, "only once"),
        ({"link": "mavsdk", "vehicles": ["udpin://0.0.0.0:1"]}, "pymavlink form"),
        ({"forward": ["udpout:h:1"] * 9}, "at most 8"),
        ({"forward": ["udpin:h:1"]}, "forward.0: 'udpin:h:1' is not a forward target"),
    ],
)
def test_spec_checks_forward(change, needle):
    data = {"policy": "hover-zf", "vehicles": ["udpout:127.0.0.1:9"],
            "forward": ["udpout:127.0.0.1:14550"], **change}  # fmt: skip
    with pytest.raises(ConfigError, match=needle):
        MissionSpec.parse(data).check()


def listen() -> mavutil.mavudp:
    return mavutil.mavlink_connection("udpin:127.0.0.1:0", dialect="ardupilotmega")


@pytest.mark.parametrize(("flavour", "link"), [("ardupilot", "mavlink"), ("px4", "mavsdk")])
def test_a_listener_watches_every_vehicle_during_a_mission(stub_swarm, flavour, link):
    """Two listeners get every vehicle's heartbeats and positions and the ground station's
    heartbeat, none of its addressed commands; what a listener sends reaches no vehicle."""
    swarm = stub_swarm(2, flavour=flavour, speedup=SCALE)
    listeners = [listen(), listen()]
    ports = [conn.port.getsockname()[1] for conn in listeners]
    forward = [f"udpout:127.0.0.1:{port}" for port in ports]
    rec = Recorder()
    spec = stub_spec(swarm.connection_strings, link=link, slots=30, forward=forward)
    result: dict = {}
    mission = threading.Thread(target=lambda: result.update(MissionRunner(spec, rec).run()))
    mission.start()
    seen: list[Counter] = [Counter(), Counter()]
    commanded = 0  # slots at which the listeners sent NAV_LAND
    try:
        while mission.is_alive():
            for conn, counts in zip(listeners, seen, strict=True):
                while (msg := conn.recv_match(blocking=False)) is not None:
                    counts[(msg.get_srcSystem(), msg.get_type())] += 1
            if len(rec.records) > commanded:  # another ground station tries to take over
                commanded = len(rec.records)
                for conn in listeners:
                    conn.mav.command_long_send(0, 0, mavlink2.MAV_CMD_NAV_LAND, 0, *[0] * 7)
            time.sleep(0.01)
    finally:
        mission.join()
        for conn in listeners:
            conn.close()
    assert result["state"] == "completed", result["reason"]
    assert commanded >= 20
    position = "GLOBAL_POSITION_INT" if link == "mavlink" else "LOCAL_POSITION_NED"
    for counts in seen:
        for sysid in (1, 2):
            assert counts[(sysid, "HEARTBEAT")] >= 2, counts
            assert counts[(sysid, position)] >= 10, counts
        gcs = {kind for (sysid, kind) in counts if sysid not in (1, 2)}
        assert "HEARTBEAT" in gcs, counts  # broadcast, as mavlink-router routes it
        assert not gcs & {"COMMAND_LONG", "SET_POSITION_TARGET_LOCAL_NED"}, gcs  # addressed
    landing = [(r["slot"], v["id"], v["mode"]) for r in rec.records for v in r["vehicles"]
               if "LAND" in v["mode"]]  # fmt: skip
    assert landing == [], landing  # the listeners' NAV_LAND never reached a vehicle
