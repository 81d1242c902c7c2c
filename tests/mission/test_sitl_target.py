"""Opt-in: the target is a third ArduCopter SITL copter, flown by a small script of its own
(marker ``sitl``; ``ARDUPILOT_SITL_BIN`` as tests/mission/test_sitl.py).

The script takes copter 3 (standing 30 m west of the others) up to 60 m on its SERIAL0 and,
once the mission tracks, flies it west at 2 m/s; ``swarm-isac mission --target-vehicle
tcp:...:SERIAL1`` listens to it while two copters track it. The test checks that the slot
records' target truth is copter 3's own flight (60 m up, heading west at 2 m/s), that the EKF
follows it, and that copter 3 is still in GUIDED, flying the script's velocity, when the
mission has ended.
"""

from __future__ import annotations

import os
import threading
import time

import numpy as np

from tests.mission.ardupilot_sitl import BOOT_S, MISSION_S, SITL_MARKS, Copter, free_instances
from tests.mission.sitl_helpers import MissionCli, completed_outputs
from tests.sim.gcs import drain

pytestmark = SITL_MARKS
UAV_HOMES = ((-35.363215937, 149.165009957, 584.0), (-35.363306062, 149.165009957, 584.0))
TARGET_HOME = (-35.363261, 149.16468, 584.0)  # about 30 m west of the UAVs' line
SLOTS, HEIGHT_M, WEST_MPS = 40, 60.0, 2.0


def _fly_target(copter: Copter):
    """The target's script on its SERIAL0: GUIDED, arm (retried until its EKF is ready),
    take off to HEIGHT_M, then west at WEST_MPS. Returns the open connection."""
    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink import mavutil

    mav = mavutil.mavlink
    conn = mavutil.mavlink_connection(copter.connection, source_system=253)
    assert conn.wait_heartbeat(timeout=30) is not None
    conn.mav.request_data_stream_send(conn.target_system, 1, mav.MAV_DATA_STREAM_ALL, 4, 1)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        conn.mav.command_long_send(conn.target_system, 1, 176, 0, 1, 4, 0, 0, 0, 0, 0)  # GUIDED
        conn.mav.command_long_send(conn.target_system, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)  # arm
        time.sleep(1.0)
        conn.mav.command_long_send(conn.target_system, 1, 22, 0, 0, 0, 0, 0, 0, 0, HEIGHT_M)
        hb = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=2)
        pos = conn.recv_match(type="GLOBAL_POSITION_INT", blocking=True, timeout=2)
        if hb and hb.base_mode & 128 and pos is not None and pos.relative_alt > 2000:
            break
    else:
        raise AssertionError("the target copter did not take off")
    while (pos := conn.recv_match(type="GLOBAL_POSITION_INT", blocking=True, timeout=5)) and (
        pos.relative_alt < (HEIGHT_M - 1.0) * 1e3
    ):
        pass
    return conn


def _keep_flying_west(conn, stop: threading.Event) -> None:
    """GUIDED drops a velocity target after 3 s without a new one: the script resends it."""
    while not stop.wait(0.5):
        conn.mav.set_position_target_local_ned_send(
            0, conn.target_system, 1, 1, 0x0DC7, 0, 0, 0, 0.0, -WEST_MPS, 0.0, 0, 0, 0, 0, 0
        )  # LOCAL_NED, velocity only


def test_a_third_sitl_copter_is_the_target(tmp_path):
    instances = free_instances(3)
    homes = (*UAV_HOMES, TARGET_HOME)
    copters = [
        Copter(i, n + 1, homes[n], tmp_path / f"copter{n + 1}") for n, i in enumerate(instances)
    ]
    try:
        for copter in copters:
            copter.wait_listening(BOOT_S)
        script = _fly_target(copters[2])
        target = f"tcp:127.0.0.1:{copters[2].port + 2}"  # its SERIAL1: listened to only
        mission = MissionCli(
            [c.connection for c in copters[:2]], tmp_path / "m", SLOTS,
            extra=("--target-vehicle", target),
        )  # fmt: skip
        mission.wait_for("[tracking] tracking for", MISSION_S)  # it hovers until then
        stop = threading.Event()
        westward = threading.Thread(target=_keep_flying_west, args=(script, stop), daemon=True)
        westward.start()
        run = mission.finish(MISSION_S)
        print(f"exit {run.returncode}\n{run.stderr}\n{run.stdout}")  # -rP
        drain(script)  # what queued up meanwhile
        hb = script.recv_match(type="HEARTBEAT", blocking=True, timeout=5)
        stop.set()
        still_guided = hb is not None and hb.custom_mode == 4 and bool(hb.base_mode & 128)
    finally:
        for copter in copters:
            copter.stop()
    _summary, rows = completed_outputs(tmp_path / "m", run.stderr)
    truth = np.array(
        [[float(r[f"target_{a}"]) for a in ("x_m", "y_m", "z_m", "vx_mps")] for r in rows]
    )
    estimate = np.array([[float(r[f"estimate_{a}"]) for a in ("x_m", "y_m", "z_m")] for r in rows])
    print(f"truth first {truth[0]}, last {truth[-1]}; final estimate error "
          f"{np.linalg.norm(estimate[-1] - truth[-1, :3]):.2f} m")  # fmt: skip
    assert np.abs(truth[:, 2] - HEIGHT_M).max() < 2.0
    assert abs(np.median(truth[5:, 3]) + WEST_MPS) < 0.3
    assert np.linalg.norm(estimate[-10:] - truth[-10:, :3], axis=-1).max() < 5.0
    assert still_guided, "the target copter left GUIDED: the mission commanded it"
