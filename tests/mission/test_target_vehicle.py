"""A target that is itself a MAVLink vehicle: a stub flown by its own small script (a second
ground station), listened to by the mission and never commanded."""

from __future__ import annotations

import numpy as np
import pytest

from swarm_isac.config import ConfigError
from swarm_isac.mission.frames import home_layout_enu_m
from swarm_isac.mission.modes import ARDUCOPTER_MODES
from tests.mission.helpers import SCALE, Recorder, fly, stub_spec
from tests.sim.gcs import Gcs, mavlink

# 10, not SCALE: a 100 ms slot holds the ground station's own work (hover-zf with the vehicle
# response model, ~15 ms) even on a loaded 2-core host (at 25 the EKF lost the target there:
# late slots fly the target further than the 1 s of mission time it predicts)
TARGET_SCALE = 10.0
VELOCITY_ONLY = 0x0DC7  # SET_POSITION_TARGET_LOCAL_NED: ignore position, accel, yaw
WEST_MPS, HEIGHT_M = 2.0, 60.0  # away from the BS: never over it (the azimuth's pole)


def climb(g: Gcs) -> None:
    """The target's own script, part 1: GUIDED, arm, climb to HEIGHT_M above its home."""
    assert g.set_mode(ARDUCOPTER_MODES["GUIDED"]) == mavlink.MAV_RESULT_ACCEPTED
    assert g.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mavlink.MAV_RESULT_ACCEPTED
    takeoff = (mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, HEIGHT_M)
    assert g.command(*takeoff) == mavlink.MAV_RESULT_ACCEPTED
    assert g.wait("LOCAL_POSITION_NED", lambda m: m.z < -HEIGHT_M + 0.2, 10.0) is not None


def head_west(g: Gcs) -> None:
    """Part 2, once the mission tracks: due west at WEST_MPS."""
    g.target(0.0, 0.0, 0.0, mask=VELOCITY_ONLY, vel=(0.0, -WEST_MPS, 0.0))


def test_the_target_vehicle_is_the_truth_and_is_never_commanded(stub_swarm):
    uavs = stub_swarm(2, speedup=TARGET_SCALE, origin_delay_s=0.0)
    target = stub_swarm(1, speedup=TARGET_SCALE, origin_delay_s=0.0, takeoff_refusal_s=0.0)
    script = Gcs(target.connection_strings[0])
    climb(script)
    rec = Recorder(lambda record: record["slot"] == 1 and head_west(script))
    spec = stub_spec(
        uavs.connection_strings, slots=40, target_vehicles=target.connection_strings,
        time_scale=TARGET_SCALE,
    )  # fmt: skip
    summary = fly(spec, rec)
    assert summary["state"] == "completed", summary["reason"]
    truth = np.array([r["target_truth"] for r in rec.records])  # (40, 6) mission ENU
    estimate = np.array([r["target_estimate"] for r in rec.records])
    home = home_layout_enu_m(1)[0]
    # the stub's own flight through the geodesy: 60 m above its home (on the ground), west
    assert truth[:, 2] == pytest.approx(HEIGHT_M, abs=0.05)
    assert truth[:, 1] == pytest.approx(home[1], abs=0.05)
    assert truth[0, 0] == pytest.approx(home[0], abs=0.05)  # hovering over home at slot 1
    assert truth[5:, 3:] == pytest.approx(np.tile([-WEST_MPS, 0.0, 0.0], (35, 1)), abs=0.02)
    # its speed over the slots' own mission times (a slot late on a loaded host is longer)
    times = np.array([r["time_s"] for r in rec.records])
    west_mps = -np.diff(truth[5:, 0]) / np.diff(times[5:])
    assert west_mps.mean() == pytest.approx(WEST_MPS, rel=0.1)
    # the EKF follows that truth (not the paper's model target, which starts elsewhere)
    assert np.linalg.norm(estimate[-10:, :3] - truth[-10:, :3], axis=-1).max() < 3.0
    # never commanded: still GUIDED, armed and flying its script's velocity, not our targets
    script.drain()
    hb = script.wait("HEARTBEAT", timeout=2.0)
    assert hb.custom_mode == ARDUCOPTER_MODES["GUIDED"] and hb.base_mode & 128
    now = script.wait("LOCAL_POSITION_NED", timeout=1.0)
    assert now.vy == pytest.approx(-WEST_MPS, abs=0.01) and now.z < -HEIGHT_M + 0.1
    script.close()


def test_a_silent_target_vehicle_fails_the_mission(stub_swarm):
    uavs = stub_swarm(2, speedup=SCALE, origin_delay_s=0.0)
    target = stub_swarm(1, speedup=SCALE, origin_delay_s=0.0)
    killed = []

    def kill_at_5(record):
        if record["slot"] == 5 and not killed:
            target.kill(0)
            killed.append(5)

    spec = stub_spec(uavs.connection_strings, slots=400, target_vehicles=target.connection_strings)
    summary = fly(spec, Recorder(kill_at_5))
    assert summary["state"] == "failed" and 5 < summary["slots_flown"] < 400
    assert "target vehicle" in summary["reason"] and "silent" in summary["reason"]


def test_the_target_cannot_be_one_of_the_uavs():
    spec = stub_spec(["udpout:127.0.0.1:14550"], target_vehicles=["udpout:127.0.0.1:14550"])
    with pytest.raises(ConfigError, match="target_vehicles: .* is one of the vehicles"):
        spec.check()
