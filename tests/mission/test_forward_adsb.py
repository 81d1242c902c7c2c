"""The tracker on every listener's map: ADSB_VEHICLE out through the forwarder -- the
encoder against hand-computed fields, who sends it, and a pymavlink listener on 127.0.0.1
watching a real stub mission's reports track the target's truth."""

from __future__ import annotations

import math
import socket
import threading
import time
from types import SimpleNamespace

import numpy as np
import pymap3d
import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from swarm_isac.mission.links.forward import (
    ADSB_ICAO_BASE,
    Forwarder,
    TargetReports,
    adsb_fields,
    frame_source,
)
from swarm_isac.mission.runner import MissionRunner
from tests.mission.helpers import SCALE, Recorder, stub_spec

VALID = (
    mavlink2.ADSB_FLAGS_VALID_COORDS
    | mavlink2.ADSB_FLAGS_VALID_ALTITUDE
    | mavlink2.ADSB_FLAGS_VALID_VELOCITY
    | mavlink2.ADSB_FLAGS_VERTICAL_VELOCITY_VALID
    | mavlink2.ADSB_FLAGS_VALID_CALLSIGN
)
HEADING = mavlink2.ADSB_FLAGS_VALID_HEADING


def test_fields_match_hand_computed_values():
    geodetic = [[47.3977419, 8.5455938, 488.25], [-33.5, 151.25, -2.0], [0.0, 0.0, 0.0],
                [1.0, 2.0, 3.0], [1.0, 2.0, 3.0]]  # fmt: skip
    velocity = [[3.0, 4.0, -1.5], [-2.0, 0.0, 0.004], [0.0, -1.0, 400.0],
                [-0.001, 1.0, 0.0], [0.05, 0.0, 0.0]]  # fmt: skip
    got = adsb_fields(np.array(geodetic), np.array(velocity))
    assert [f["ICAO_address"] for f in got] == [0x003E00, 0x003E01, 0x003E02, 0x003E03, 0x003E04]
    assert [f["callsign"] for f in got] == [b"TGT1", b"TGT2", b"TGT3", b"TGT4", b"TGT5"]
    first = got[0]
    assert (first["lat"], first["lon"], first["altitude"]) == (473977419, 85455938, 488250)
    assert (first["heading"], first["hor_velocity"], first["ver_velocity"]) == (3687, 500, -150)
    assert (got[1]["lat"], got[1]["lon"], got[1]["altitude"]) == (-335000000, 1512500000, -2000)
    assert [f["heading"] for f in got] == [3687, 27000, 18000, 35994, 0]  # 36.87, W, S, -0.057
    assert [f["hor_velocity"] for f in got] == [500, 200, 100, 100, 5]
    assert [f["ver_velocity"] for f in got] == [-150, 0, 32767, 0, 0]  # 400 m/s: clipped
    assert [f["flags"] for f in got] == [VALID | HEADING] * 4 + [VALID]  # 5 cm/s: no heading
    for f in got:
        assert f["altitude_type"] == mavlink2.ADSB_ALTITUDE_TYPE_GEOMETRIC
        assert f["emitter_type"] == mavlink2.ADSB_EMITTER_TYPE_UAV
        assert (f["squawk"], f["tslc"]) == (0, 0)
        assert not f["flags"] & (mavlink2.ADSB_FLAGS_VALID_SQUAWK | mavlink2.ADSB_FLAGS_SIMULATED)


def test_a_diverged_track_is_left_out_and_the_others_keep_their_callsigns():
    got = adsb_fields(np.array([[np.nan, 0, 0], [1.0, 2.0, 3.0]]), np.zeros((2, 3)))
    assert [(f["callsign"], f["ICAO_address"]) for f in got] == [(b"TGT2", ADSB_ICAO_BASE + 1)]


def test_frame_source_reads_both_protocol_versions():
    v2 = mavlink2.MAVLink(None, srcSystem=7, srcComponent=1)
    v1 = mavlink2.MAVLink(None, srcSystem=9, srcComponent=190)
    heartbeat = mavlink2.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3)
    assert frame_source(heartbeat.pack(v2)) == (7, 1)
    assert frame_source(heartbeat.pack(v1, force_mavlink1=True)) == (9, 190)
    assert frame_source(b"\x00\x01garbage") is None


def receiver() -> tuple[socket.socket, str]:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.settimeout(1.0)
    return sock, f"udpout:127.0.0.1:{sock.getsockname()[1]}"


def frame(system: int, component: int) -> bytes:
    mav = mavlink2.MAVLink(None, srcSystem=system, srcComponent=component)
    return mavlink2.MAVLink_heartbeat_message(2, 3, 0, 0, 0, 3).pack(mav)


def test_reports_go_out_from_each_vehicle_system_heard_recently():
    """Only autopilots (component 1) of systems other than the GCS count as vehicles heard;
    each gets its own ADS-B component sender with its own sequence; a stale one none."""
    sock, target = receiver()
    forwarder = Forwarder([target], users=1)
    try:
        for system, component in [(3, 1), (2, 1), (255, 190), (51, 68), (4, 191)]:
            forwarder.send(frame(system, component))  # vehicles, the GCS, a radio, a companion
        for _ in range(5):
            sock.recv(512)
        assert forwarder.heard_systems() == [2, 3]
        links = [
            SimpleNamespace(tap=None),
            SimpleNamespace(tap=SimpleNamespace(forwarder=forwarder)),
        ]
        reports = TargetReports((47.0, 8.0, 500.0), (0.0, 0.0, 10.0))
        state = np.array([[0.0, 0.0, 10.0, 0.0, 2.0, 0.0]])  # at the BS, flying north
        assert reports.send(links, state) == 2
        assert reports.send(links, state) == 2
        parser = mavlink2.MAVLink(None)
        got = [parser.parse_char(sock.recv(512)) for _ in range(4)]
        assert [(m.get_srcSystem(), m.get_srcComponent(), m.get_seq()) for m in got] == [
            (2, 156, 0), (3, 156, 0), (2, 156, 1), (3, 156, 1)]  # fmt: skip
        assert {(m.lat, m.lon, m.altitude, m.heading, m.callsign) for m in got} == {
            (470000000, 80000000, 500000, 0, "TGT1")}  # fmt: skip
        time.sleep(0.05)
        assert forwarder.heard_systems(within_s=0.01) == []
        assert reports.send([SimpleNamespace(tap=None)], state) == 0  # no forwarder, no reports
    finally:
        forwarder.close()
        sock.close()


def to_mission(msg, cfg) -> np.ndarray:
    """An ADSB_VEHICLE's position -> (3,) mission ENU m (pymap3d, independently of frames)."""
    enu = pymap3d.geodetic2enu(
        msg.lat * 1e-7, msg.lon * 1e-7, msg.altitude * 1e-3, *cfg.bs_geodetic
    )
    return np.array(enu) + np.asarray(cfg.bs_position_m)


def resolution_m(lat_deg: float) -> np.ndarray:
    """(3,) m east, north, up of one unit of the message's lon, lat (1e-7 deg) and altitude
    (1 mm): about 1 cm, the size of this tracker's own errors."""
    north = math.radians(1e-7) * 6_378_137.0
    return np.array([north * math.cos(math.radians(lat_deg)), north, 1e-3])


@pytest.mark.parametrize(("flavour", "link"), [("ardupilot", "mavlink"), ("px4", "mavsdk")])
def test_a_listener_sees_the_target_track_its_truth(stub_swarm, flavour, link):
    """One ADSB_VEHICLE per tracked slot from each vehicle's system: TGT1, on the estimate
    to the message's resolution, each axis within a few sigma of the truth (the record's
    covariance, its marginals: the full 3-D form is far tighter than its ~1 cm axes)."""
    swarm = stub_swarm(2, flavour=flavour, speedup=SCALE)
    listener = mavutil.mavlink_connection("udpin:127.0.0.1:0", dialect="ardupilotmega")
    rec = Recorder()
    forward = [f"udpout:127.0.0.1:{listener.port.getsockname()[1]}"]
    spec = stub_spec(swarm.connection_strings, link=link, slots=15, forward=forward)
    runner = MissionRunner(spec, rec)
    result: dict = {}
    mission = threading.Thread(target=lambda: result.update(runner.run()))
    mission.start()
    reports: dict[int, list] = {}  # source system -> its ADSB_VEHICLE messages, in order
    try:
        while mission.is_alive():
            while (msg := listener.recv_match(type="ADSB_VEHICLE", blocking=False)) is not None:
                reports.setdefault(msg.get_srcSystem(), []).append(msg)
            time.sleep(0.01)
        while (msg := listener.recv_match(type="ADSB_VEHICLE", blocking=False)) is not None:
            reports.setdefault(msg.get_srcSystem(), []).append(msg)
    finally:
        mission.join()
        listener.close()
    assert result["state"] == "completed", result["reason"]
    assert len(rec.records) == 15
    assert sorted(reports) == [1, 2]  # the vehicles' systems, not the GCS's 255
    errors_m, sigmas = [], []
    for msgs in reports.values():
        assert len(msgs) == len(rec.records)  # one per tracked slot (K = 1 target)
        for msg, record in zip(msgs, rec.records, strict=True):
            assert msg.get_srcComponent() == mavlink2.MAV_COMP_ID_ADSB
            assert (msg.callsign, msg.ICAO_address, msg.emitter_type) == ("TGT1", 0x003E00, 14)
            target = record["targets"][0]
            estimate, truth = np.array(target["estimate"]), np.array(target["truth"])
            position = to_mission(msg, runner.cfg)
            assert np.abs(position - estimate[:3]).max() < 0.02  # degE7 ~1 cm, mm
            # each axis against its sigma: the tracker's variance and the rounding's (q^2/12)
            variance = np.diag(target["covariance"])[:3] + resolution_m(msg.lat * 1e-7) ** 2 / 12
            error = position - truth[:3]
            sigmas.append(float(np.max(np.abs(error) / np.sqrt(variance))))
            errors_m.append(float(np.linalg.norm(error)))
            ve, vn, vu = estimate[3:6]
            assert msg.hor_velocity == pytest.approx(100 * math.hypot(ve, vn), abs=0.51)
            assert msg.ver_velocity == pytest.approx(100 * vu, abs=0.51)
            if msg.flags & HEADING:
                course = math.radians(msg.heading / 100)
                assert ve == pytest.approx(math.hypot(ve, vn) * math.sin(course), abs=1e-3)
                assert vn == pytest.approx(math.hypot(ve, vn) * math.cos(course), abs=1e-3)
    print(f"ADSB vs truth: max {max(errors_m):.3f} m, max {max(sigmas):.2f} sigma (an axis)")
    assert max(sigmas) < 5.0, (max(errors_m), max(sigmas))  # within the tracker's error
