"""Opt-in: faults injected into real ArduCopter SITL mid-mission (marker ``sitl``), as
ArduPilot's own simulation injects them: a copter's process killed, its GPS switched off
(SIM_GPS1_ENABLE 0), its battery sagging (SIM_BATT_VOLTAGE under BATT_LOW_VOLT), or an
operator at another ground station changing its mode. Each is sent over the copter's second
MAVLink port (SERIAL1, TCP 5762 + 10 * instance) while ``swarm-isac mission`` flies both
copters on their first. The test reads how long the mission took to notice (the CLI's line
that names the vehicle), what the summary says, and that the vehicle was left to its
autopilot. Runs as tests/mission/test_sitl.py does (``ARDUPILOT_SITL_BIN``)."""

from __future__ import annotations

import json
import os
import signal
import time

from tests.mission.ardupilot_sitl import MISSION_S, SITL_MARKS, param_set, second_port
from tests.mission.sitl_helpers import MissionCli
from tests.sim.gcs import drain

pytestmark = SITL_MARKS
SLOTS = 60


def _mode_of(conn) -> tuple[int, bool]:
    """(custom_mode, armed) from the copter's next heartbeat (after what queued up)."""
    drain(conn)
    while True:
        hb = conn.recv_match(type="HEARTBEAT", blocking=True, timeout=5.0)
        assert hb is not None, "no heartbeat"
        if hb.get_srcSystem() == conn.target_system and hb.type != 6:  # not a GCS
            return hb.custom_mode, bool(hb.base_mode & 128)


def _fly_with_fault(copters, tmp_path, inject, extra=()) -> tuple[dict, float, str]:
    """Fly; ``inject()`` 5 s into tracking; (summary, s from injection to the CLI's line
    naming the vehicle, CLI stderr)."""
    mission = MissionCli([c.connection for c in copters], tmp_path / "m", SLOTS, extra=extra)
    mission.wait_for("[tracking] tracking for", MISSION_S)
    time.sleep(5.0)
    injected = time.monotonic()
    inject()
    noticed = mission.wait_for(f"vehicle 1 ({copters[1].connection})", 120.0)
    run = mission.finish(MISSION_S)
    print(f"exit {run.returncode}\n{run.stderr}\n{run.stdout}")  # -rP
    summary = json.loads((tmp_path / "m" / "summary.json").read_text())
    return summary, noticed - injected, run.stderr


def test_a_killed_copter_is_declared_lost_and_the_other_flies_on(copters, tmp_path):
    summary, detect_s, stderr = _fly_with_fault(
        copters, tmp_path, lambda: os.killpg(copters[1].proc.pid, signal.SIGKILL)
    )
    print(f"killed: noticed after {detect_s:.2f} s")
    assert summary["state"] == "completed" and summary["slots_flown"] == SLOTS, stderr
    [out] = summary["out_of_mission"]
    assert (out["vehicle"], out["cause"]) == (1, "silent"), out
    assert detect_s < 3.0 + 2.0  # heartbeat_timeout_s (3 s) and a slot


class SecondGcs:
    """The copter's SERIAL1, opened once the mission flies (a copter boots only when its
    SERIAL0 client connects)."""

    def __init__(self, copter) -> None:
        self.copter, self.conn = copter, None

    def __call__(self, *params: tuple[str, float]) -> None:
        self.conn = self.conn or second_port(self.copter)
        for name, value in params:
            param_set(self.conn, name, value)

    def close(self) -> None:
        if self.conn is not None:
            self.conn.close()


def test_gps_loss_lands_the_copter_and_the_mission_leaves_it_alone(copters, tmp_path):
    gcs = SecondGcs(copters[1])
    summary, detect_s, stderr = _fly_with_fault(
        copters, tmp_path, lambda: gcs(("SIM_GPS1_ENABLE", 0))
    )
    print(f"GPS loss: noticed after {detect_s:.2f} s; {summary['out_of_mission']}")
    assert summary["state"] == "completed" and summary["slots_flown"] == SLOTS, stderr
    [out] = summary["out_of_mission"]
    assert (out["vehicle"], out["cause"], out["mode"]) == (1, "mode", "LAND"), out
    assert any("EKF" in text for text in out["status_texts"]), out
    mode, _armed = _mode_of(gcs.conn)
    assert mode == 9, f"copter 2 in mode {mode}, not LAND: the mission commanded it"
    gcs.close()


def test_low_battery_rtl_is_seen_and_return_all_brings_the_other_home(copters, tmp_path):
    gcs = SecondGcs(copters[1])
    summary, detect_s, stderr = _fly_with_fault(
        copters,
        tmp_path,
        lambda: gcs(("BATT_FS_LOW_ACT", 2), ("SIM_BATT_VOLTAGE", 10.0)),  # RTL, then the sag
        extra=("--on-vehicle-lost", "return_all"),
    )
    print(f"low battery: noticed after {detect_s:.2f} s; {summary['out_of_mission']}")
    assert summary["state"] == "aborted", stderr
    [out] = summary["out_of_mission"]
    assert (out["vehicle"], out["cause"], out["mode"]) == (1, "mode", "RTL"), out
    assert any(text.startswith("Battery 1 is low") for text in out["status_texts"]), out
    assert "all return (on_vehicle_lost = return_all)" in summary["reason"]
    gcs.close()


def test_an_operator_taking_a_copter_over_is_not_fought(copters, tmp_path):
    gcs = SecondGcs(copters[1])

    def loiter() -> None:  # DO_SET_MODE LOITER from another ground station
        gcs()
        gcs.conn.mav.command_long_send(gcs.conn.target_system, 1, 176, 0, 1, 5, 0, 0, 0, 0, 0)

    summary, detect_s, stderr = _fly_with_fault(copters, tmp_path, loiter)
    print(f"operator: noticed after {detect_s:.2f} s; {summary['out_of_mission']}")
    assert summary["state"] == "completed" and summary["slots_flown"] == SLOTS, stderr
    [out] = summary["out_of_mission"]
    assert (out["vehicle"], out["cause"], out["mode"]) == (1, "mode", "LOITER"), out
    mode, _armed = _mode_of(gcs.conn)
    assert mode == 5, f"copter 2 in mode {mode}, not LOITER: the mission took it back"
    gcs.close()
