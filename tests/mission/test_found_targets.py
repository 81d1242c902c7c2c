"""Targets the mission is not told of (issue 25): two stub vehicles, each flown by its own small
script, are found by the GM-PHD (tracker gm-phd, scenario intruders) from its detections
among clutter. The mission listens to them (``--target-vehicle``, repeated) only for the truth
that it is scored against; the tracker's target slots start from the region's edge prior."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
from pymavlink import mavutil

from swarm_isac.config import ConfigError, SystemConfig
from swarm_isac.mission.frames import home_layout_enu_m, origin_offset_geodetic
from swarm_isac.mission.modes import ARDUCOPTER_MODES
from tests.mission.helpers import Recorder, fly, stub_spec
from tests.sim.gcs import Gcs, mavlink

SCALE = 10.0  # as test_target_vehicle.py: the GM-PHD's slot fits a loaded host's 100 ms
SHIFT_ENU_M = np.array([100.0, 0.0, 0.0])  # the targets' homes: 100 m east of the UAVs'
HOVER_ENU_M = np.array([[80.0, 40.0, 40.0], [80.0, -40.0, 40.0]])  # where the scripts hold
POSITION_ONLY = 0x0DF8  # SET_POSITION_TARGET_LOCAL_NED: position, no velocity or yaw


def hold_at(g: Gcs, home_enu_m: np.ndarray, point_enu_m: np.ndarray) -> None:
    """A target's own script: GUIDED, arm, climb, then hold ``point_enu_m`` (mission ENU)."""
    assert g.set_mode(ARDUCOPTER_MODES["GUIDED"]) == mavlink.MAV_RESULT_ACCEPTED
    assert g.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mavlink.MAV_RESULT_ACCEPTED
    takeoff = (mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, point_enu_m[2])
    assert g.command(*takeoff) == mavlink.MAV_RESULT_ACCEPTED
    assert g.wait("LOCAL_POSITION_NED", lambda m: m.z < -point_enu_m[2] + 0.5, 10.0)
    east, north = point_enu_m[:2] - home_enu_m[:2]
    g.target(north, east, -point_enu_m[2], mask=POSITION_ONLY)


def test_a_mission_finds_two_target_vehicles_it_was_not_told_of(stub_swarm):
    uavs = stub_swarm(2, speedup=SCALE, origin_delay_s=0.0)
    shifted = origin_offset_geodetic(SystemConfig().bs_geodetic, SHIFT_ENU_M)
    targets = stub_swarm(2, speedup=SCALE, origin_delay_s=0.0, takeoff_refusal_s=0.0,
                         bs_geodetic=shifted)  # fmt: skip
    homes = home_layout_enu_m(2) + SHIFT_ENU_M
    scripts = [Gcs(c) for c in targets.connection_strings]
    for script, home, point in zip(scripts, homes, HOVER_ENU_M, strict=True):
        hold_at(script, home, point)
    rec = Recorder()
    listener = mavutil.mavlink_connection("udpin:127.0.0.1:0", dialect="ardupilotmega")
    spec = stub_spec(
        uavs.connection_strings, policy="search-zf", scenario="intruders", slots=40,
        time_scale=SCALE, target_vehicles=targets.connection_strings,
        forward=[f"udpout:127.0.0.1:{listener.port.getsockname()[1]}"],
    )  # fmt: skip
    summary: dict = {}
    mission = threading.Thread(target=lambda: summary.update(fly(spec, rec)))
    mission.start()
    adsb = []  # every ADSB_VEHICLE the forward endpoint heard

    def drain() -> None:
        while (msg := listener.recv_match(type="ADSB_VEHICLE", blocking=False)) is not None:
            adsb.append(msg)

    try:
        while mission.is_alive():
            drain()
            time.sleep(0.01)
        drain()
    finally:
        mission.join()
        listener.close()
    assert summary["state"] == "completed", summary["reason"]
    first, last = rec.records[0], rec.records[-10:]
    # the truth is the two vehicles (slots 0 and 1), the intruders' other two slots empty
    truth = np.array([[t["truth"][:3] for t in r["targets"][:2]] for r in last])
    np.testing.assert_allclose(truth, np.broadcast_to(HOVER_ENU_M, truth.shape), atol=1.0)
    assert all([t["in_air"] for t in r["targets"]] == [True, True, False, False] for r in last)
    # not told: slot 1's target slots hold the edge prior, far from either vehicle, no track
    prior = np.array([t["estimate"][:3] for t in first["targets"][:2]])
    assert np.linalg.norm(prior - HOVER_ENU_M, axis=-1).min() > 50.0
    assert first["tracks"] == [] and not any(t["tracked"] for t in first["targets"])
    # found: over the last 10 slots both are tracked, no GOSPA for a missed target
    assert all(t["tracked"] for r in last for t in r["targets"][:2])
    assert all(r["gospa_missed"] == 0.0 for r in last)
    # each vehicle has a confirmed track within 3 m (its label and existence weight) in a
    # target slot of its own, the slot's track_label (which slot: the tracker's choice)
    tracks, slots = last[-1]["tracks"], last[-1]["targets"]
    for point in HOVER_ENU_M:
        [track] = [t for t in tracks if np.linalg.norm(np.array(t["state"][:3]) - point) < 3.0]
        assert 0.5 <= track["existence"] <= 1.0
        assert slots[track["target_slot"]]["track_label"] == track["label"]
        assert slots[track["target_slot"]]["existence"] == track["existence"]
    assert summary["mean_gospa"] is not None and summary["gospa_cutoff_m"] == 20.0
    # on the maps (--forward): the confirmed tracks alone, each under its label; an empty
    # target slot's prior is no intruder
    labels = {t["label"] for r in rec.records for t in r["tracks"]}
    assert {m.callsign for m in adsb} <= {f"TGT{label + 1}" for label in labels}
    assert {f"TGT{t['label'] + 1}" for t in tracks} <= {m.callsign for m in adsb[-20:]}
    for script in scripts:
        script.close()


def test_known_association_takes_one_target_vehicle_and_gm_phd_at_most_k():
    uav = ["udpout:127.0.0.1:14550"]
    four = [f"udpout:127.0.0.1:{14560 + i}" for i in range(4)]
    one = stub_spec(uav, target_vehicles=["udpin:127.0.0.1:14999"])
    assert one.check().n_targets == 1
    two = ["udpin:127.0.0.1:14998", "udpin:127.0.0.1:14999"]
    with pytest.raises(ConfigError, match="target_vehicles: tracker 'ekf' is told"):
        stub_spec(uav, target_vehicles=two).check()
    assert stub_spec(four, scenario="intruders", target_vehicles=two).check().n_targets == 4
    five = [f"udpin:127.0.0.1:{14990 + i}" for i in range(5)]
    with pytest.raises(ConfigError, match="target_vehicles: at most K = 4"):
        stub_spec(four, scenario="intruders", target_vehicles=five).check()
    with pytest.raises(ConfigError, match="target_vehicles: .* is given twice"):
        stub_spec(four, scenario="intruders", target_vehicles=two[:1] * 2).check()
    with pytest.raises(ConfigError, match="target_vehicles: .* is one of the vehicles"):
        stub_spec(four, scenario="intruders", target_vehicles=four[:1]).check()
