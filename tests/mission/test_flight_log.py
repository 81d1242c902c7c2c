"""Flight logs (.tlog): the record format, and pymavlink's log reader replaying the logs of
real missions against stub vehicles over UDP."""

from __future__ import annotations

import struct
from collections import Counter

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from swarm_isac.mission.links.tlog import TlogWriter, find_tlogs
from swarm_isac.mission.runner import MissionRunner
from tests.mission.helpers import SCALE, stub_spec

GCS = 255


def replay(path) -> list:
    """Every message pymavlink's log reader finds in the tlog at ``path``, in file order."""
    log = mavutil.mavlink_connection(str(path))
    messages = []
    try:
        while (msg := log.recv_match()) is not None:
            assert msg.get_type() != "BAD_DATA", msg
            messages.append(msg)
    finally:
        log.close()
    return messages


def heartbeat_frame(sysid: int, seq: int) -> bytes:
    mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=1)
    mav.seq = seq
    msg = mav.heartbeat_encode(
        mavlink2.MAV_TYPE_QUADROTOR,
        mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA,
        0,
        4,
        mavlink2.MAV_STATE_STANDBY,
    )
    return bytes(msg.pack(mav))


def test_records_are_a_big_endian_microsecond_stamp_then_the_frame(tmp_path):
    clock = iter([1_700_000_000.000001, 1_700_000_000.5, 1_699_999_999.0])  # a step back
    frames = [heartbeat_frame(1, seq) for seq in range(3)]
    writer = TlogWriter(tmp_path / "vehicle-0.tlog", clock=lambda: next(clock))
    for frame in frames:
        writer.write(frame)
    writer.close()
    writer.close()  # idempotent
    data = (tmp_path / "vehicle-0.tlog").read_bytes()
    stamps, offset = [], 0
    for frame in frames:
        (usec,) = struct.unpack(">Q", data[offset : offset + 8])
        assert data[offset + 8 : offset + 8 + len(frame)] == frame
        stamps.append(usec)
        offset += 8 + len(frame)
    assert offset == len(data)
    # low two bits clear (MAVProxy's link number); never earlier than the previous record
    assert stamps == [1_700_000_000_000_000, 1_700_000_000_500_000, 1_700_000_000_500_000]
    assert [m.get_seq() for m in replay(tmp_path / "vehicle-0.tlog")] == [0, 1, 2]


def check_replay(path, sysid: int, position_types: set[str]) -> list:
    """The log holds the vehicle's heartbeats and positions and the ground station's frames,
    with non-decreasing timestamps; returns the vehicle's messages."""
    messages = replay(path)
    stamps = [m._timestamp for m in messages]
    assert stamps == sorted(stamps) and stamps[0] > 1.6e9  # Unix epoch seconds
    vehicle = [m for m in messages if m.get_srcSystem() == sysid]
    kinds = Counter(m.get_type() for m in vehicle)
    assert kinds["HEARTBEAT"] >= 2, kinds
    assert all(kinds[t] >= 10 for t in position_types), kinds
    sent = Counter(m.get_type() for m in messages if m.get_srcSystem() not in (sysid, 0))
    assert sent["HEARTBEAT"] >= 1 and sent["SET_POSITION_TARGET_LOCAL_NED"] >= 1, sent
    return vehicle


def test_mavlink_mission_logs_every_vehicle_and_replays_in_order(stub_swarm, tmp_path):
    swarm = stub_swarm(2, flavour="ardupilot", speedup=SCALE)
    (tmp_path / "vehicle-7.tlog").write_bytes(b"stale")  # a reused output folder
    spec = stub_spec(swarm.connection_strings, slots=20)
    summary = MissionRunner(spec, log_dir=tmp_path).run()
    assert summary["state"] == "completed", summary["reason"]
    assert sorted(find_tlogs(tmp_path)) == [0, 1]
    for i, path in find_tlogs(tmp_path).items():
        vehicle = check_replay(path, i + 1, {"GLOBAL_POSITION_INT", "LOCAL_POSITION_NED"})
        heights = [-m.z for m in vehicle if m.get_type() == "LOCAL_POSITION_NED"]
        assert max(heights) > 5.0  # the log covers the flight ...
        beats = [m for m in vehicle if m.get_type() == "HEARTBEAT"]
        armed = [bool(m.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED) for m in beats]
        assert True in armed and armed[-1] is False  # ... until the vehicle landed
        commands = [m for m in replay(path) if m.get_type() == "COMMAND_LONG"]
        assert mavlink2.MAV_CMD_COMPONENT_ARM_DISARM in {m.command for m in commands}


def test_mavsdk_mission_logs_through_its_raw_bridge(stub_swarm, tmp_path):
    """MAVSDK's own bytes are invisible, so with a log the link carries them itself."""
    swarm = stub_swarm(2, flavour="px4", speedup=SCALE)
    spec = stub_spec(swarm.connection_strings, link="mavsdk", slots=20)
    summary = MissionRunner(spec, log_dir=tmp_path).run()
    assert summary["state"] == "completed", summary["reason"]
    assert sorted(find_tlogs(tmp_path)) == [0, 1]
    for i, path in find_tlogs(tmp_path).items():
        check_replay(path, i + 1, {"LOCAL_POSITION_NED"})


@pytest.mark.parametrize("vehicles", [["udpout:127.0.0.1:9"], ["serial:///dev/null:57600"]])
def test_links_without_visible_bytes_write_no_log(tmp_path, vehicles):
    """kinematic (no MAVLink), or a mavsdk vehicle given as a MAVSDK URL: no tlog at all."""
    from swarm_isac.mission.links.tap import make_taps

    (tmp_path / "vehicle-0.tlog").write_bytes(b"stale")
    kinematic = stub_spec(["k"], link="kinematic", slots=2, time_scale=1e5)
    assert MissionRunner(kinematic, log_dir=tmp_path).run()["state"] == "completed"
    assert find_tlogs(tmp_path) == {}
    mavsdk = stub_spec(vehicles, link="mavsdk")
    taps = make_taps(mavsdk, tmp_path)
    assert (taps == [None]) == ("://" in vehicles[0])
    for tap in taps:
        if tap is not None:
            tap.close()


def test_the_mission_command_writes_the_logs_next_to_telemetry_csv(stub_swarm, tmp_path, capsys):
    from swarm_isac.cli import main

    swarm = stub_swarm(2, speedup=SCALE)
    vehicles = [arg for conn in swarm.connection_strings for arg in ("--vehicle", conn)]
    argv = ["mission", *vehicles, "--policy", "hover-zf", "--slots", "5", "--time-scale",
            str(SCALE), "--out", str(tmp_path), "--forward", "udpout:127.0.0.1:9"]  # fmt: skip
    assert main(argv) == 0
    names = ["config.yaml", "summary.json", "telemetry.csv", "vehicle-0.tlog", "vehicle-1.tlog"]
    assert sorted(p.name for p in tmp_path.iterdir()) == names
    assert str(tmp_path / "vehicle-1.tlog") in capsys.readouterr().out
    for i, path in find_tlogs(tmp_path).items():
        assert {m.get_srcSystem() for m in replay(path)} >= {i + 1, GCS}
