"""Opt-in: fly a mission against two real ArduCopter SITL copters (marker ``sitl``).

Runs only when ``ARDUPILOT_SITL_BIN`` points at an ArduCopter SITL binary (build it as
docs/sitl.md says); otherwise it is reported as skipped, with that reason. Run it with

    ARDUPILOT_SITL_BIN=/path/to/ardupilot/build/sitl/bin/arducopter \\
        .venv/bin/pytest -m sitl tests/mission/test_sitl.py

Two copters start as docker-compose.yml's ``sitl`` profile has them (homes 10 m apart, 20 m
west of the BS, MAVLink on TCP 5760 + 10 * instance), each in its own working directory, with
the build tree's Tools/autotest/default_params/copter.parm (or ``ARDUPILOT_SITL_DEFAULTS``).
``swarm-isac mission`` is their first client, as it is for a new user: they boot when it
connects. The test checks the phases the CLI reports, the summary (completed, every slot
flown, nobody lost), the altitude flown, and then, on a fresh connection to each copter,
that it has landed and disarmed near its home. The copters are killed at the end, whatever
happened.
"""

from __future__ import annotations

import csv
import os
import time

import numpy as np

from tests.mission.ardupilot_sitl import MISSION_S, SITL_MARKS, Copter
from tests.mission.sitl_helpers import assert_landed_home, check_completed, fly_cli, landing_report

SLOTS = 15
pytestmark = SITL_MARKS


def _after_landing(copter: Copter) -> dict:
    """A fresh connection to a copter: armed, landed state, height above home, distance from
    home (m)."""
    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink import mavutil

    mav = mavutil.mavlink
    conn = mavutil.mavlink_connection(copter.connection, source_system=254, dialect="ardupilotmega")
    try:
        heartbeat = conn.wait_heartbeat(timeout=10)
        assert heartbeat is not None, f"no heartbeat from {copter.connection} after the mission"
        streams = (mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE)
        for msg_id in streams:
            conn.mav.command_long_send(
                conn.target_system, conn.target_component,
                mav.MAV_CMD_SET_MESSAGE_INTERVAL, 0, msg_id, 200_000, 0, 0, 0, 0, 0,
            )  # fmt: skip
        seen: dict = {}
        deadline = time.monotonic() + 15
        while len(seen) < 3 and time.monotonic() < deadline:
            msg = conn.recv_match(
                type=["HEARTBEAT", "GLOBAL_POSITION_INT", "EXTENDED_SYS_STATE"], timeout=1
            )
            if msg is None or msg.get_srcSystem() != conn.target_system:
                continue
            if msg.get_type() == "HEARTBEAT" and msg.type == mav.MAV_TYPE_GCS:
                continue
            seen[msg.get_type()] = msg
        assert len(seen) == 3, f"{copter.connection}: only {sorted(seen)} after the mission"
        report = landing_report(seen, copter.home)
        return {**report, "landed_state": seen["EXTENDED_SYS_STATE"].landed_state}
    finally:
        conn.close()


def test_two_copters_track_two_targets(copters, tmp_path):
    """K = 2 (scenario two-targets): both targets tracked and reported, the copters home."""
    out = tmp_path / "mission"
    argv = ("--scenario", "two-targets")
    run = fly_cli([c.connection for c in copters], out, SLOTS, MISSION_S, extra=argv)
    logs = "\n".join(f"--- {c.connection} ---\n{c.log()[-1500:]}" for c in copters)
    summary, report = check_completed(run, out, SLOTS, len(copters), logs)
    assert summary["n_targets"] == 2 and len(summary["per_target_mean_pcrb_trace"]) == 2, report
    rows = list(csv.DictReader((out / "telemetry.csv").open()))
    for k in range(2):
        truth = np.array([[float(r[f"target_{a}_m_t{k}"]) for a in "xyz"] for r in rows])
        estimate = np.array([[float(r[f"estimate_{a}_m_t{k}"]) for a in "xyz"] for r in rows])
        assert np.linalg.norm(truth[-1] - estimate[-1]) < 5.0, (k, truth[-1], estimate[-1])
    for copter in copters:
        assert_landed_home(_after_landing(copter), copter.connection, report)


def test_mission_flies_two_sitl_copters_and_lands_them(copters, tmp_path):
    from pymavlink import mavutil

    run = fly_cli([c.connection for c in copters], tmp_path / "mission", SLOTS, MISSION_S)
    logs = "\n".join(f"--- {c.connection} ---\n{c.log()[-1500:]}" for c in copters)
    _summary, report = check_completed(run, tmp_path / "mission", SLOTS, len(copters), logs)

    for copter in copters:
        after = _after_landing(copter)
        assert_landed_home(after, copter.connection, report)
        assert after["landed_state"] == mavutil.mavlink.MAV_LANDED_STATE_ON_GROUND, after
