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

import contextlib
import json
import math
import os
import signal
import socket
import subprocess
import time
from pathlib import Path

import pytest

from tests.mission.sitl_helpers import fly_cli, phases

SITL_BIN = os.environ.get("ARDUPILOT_SITL_BIN", "")
SLOTS = 15
# docker-compose.yml's sitl-1 and sitl-2 (where StubSwarm(2) puts its vehicles).
HOMES = ((-35.363215937, 149.165009957, 584.0), (-35.363306062, 149.165009957, 584.0))
BOOT_S = 30.0  # the binary binds its ports in well under a second
MISSION_S = 600.0  # boot ~20 s, climb to 70 m, 15 slots, RTL from 70 m (~90 s)
PHASES = ["preflight", "taking_off", "tracking", "returning", "completed"]


def _skip_reason() -> str | None:
    if not SITL_BIN:
        return (
            "ARDUPILOT_SITL_BIN is not set: point it at an ArduCopter SITL binary "
            "(build/sitl/bin/arducopter; docs/sitl.md says how to build one)"
        )
    if not (os.path.isfile(SITL_BIN) and os.access(SITL_BIN, os.X_OK)):
        return f"ARDUPILOT_SITL_BIN={SITL_BIN} is not an executable file"
    if _defaults() is None:
        return (
            f"no copter.parm for ARDUPILOT_SITL_BIN={SITL_BIN}: expected "
            "Tools/autotest/default_params/copter.parm in its build tree, or set "
            "ARDUPILOT_SITL_DEFAULTS"
        )
    return None


def _defaults() -> Path | None:
    """copter.parm: ARDUPILOT_SITL_DEFAULTS, else the binary's build tree's."""
    if os.environ.get("ARDUPILOT_SITL_DEFAULTS"):
        path = Path(os.environ["ARDUPILOT_SITL_DEFAULTS"])
        return path if path.is_file() else None
    binary = Path(SITL_BIN).resolve()
    for tree in binary.parents:  # <tree>/build/sitl/bin/arducopter
        parm = tree / "Tools" / "autotest" / "default_params" / "copter.parm"
        if parm.is_file():
            return parm
    return None


_REASON = _skip_reason()
pytestmark = [
    pytest.mark.sitl,
    pytest.mark.skipif(_REASON is not None, reason=_REASON or ""),
    pytest.mark.timeout(MISSION_S + 300),
]


def _port_free(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind(("", port))
        except OSError:
            return False
    return True


def _free_instances(count: int) -> list[int]:
    """SITL instances whose TCP ports (SERIAL0..8: 5760, 5762, 5763, 5765..5768, + 10 *
    instance) are all free, so a copter already running here is left alone."""
    found = []
    for instance in range(20):
        if all(_port_free(5760 + 10 * instance + k) for k in (0, 2, 3, 5, 6, 7, 8)):
            found.append(instance)
            if len(found) == count:
                return found
    pytest.fail(f"no {count} free ArduPilot SITL instances (TCP 5760 + 10 * i) for i < 20")


class Copter:
    """One ``arducopter`` process in its own working directory."""

    def __init__(self, instance: int, sysid: int, home: tuple, folder: Path) -> None:
        self.instance, self.port, self.home = instance, 5760 + 10 * instance, home
        folder.mkdir(parents=True)
        self.log_path = folder / "arducopter.log"
        self._log = self.log_path.open("wb")
        self.proc = subprocess.Popen(
            [
                SITL_BIN, "--model", "+", "--speedup", "1", "--instance", str(instance),
                "--sysid", str(sysid), "--home", ",".join(f"{v}" for v in (*home, 0)),
                "--defaults", str(_defaults()),
            ],
            cwd=folder, stdin=subprocess.DEVNULL, stdout=self._log, stderr=subprocess.STDOUT,
            start_new_session=True,
        )  # fmt: skip

    @property
    def connection(self) -> str:
        return f"tcp:127.0.0.1:{self.port}"

    def log(self) -> str:
        return self.log_path.read_text(errors="replace")

    def wait_listening(self, timeout_s: float) -> None:
        """Until SERIAL0 listens (the copter boots once its first client connects)."""
        deadline = time.monotonic() + timeout_s
        while f"SERIAL0 on TCP port {self.port}" not in self.log():
            if self.proc.poll() is not None:
                pytest.fail(f"arducopter instance {self.instance} exited:\n{self.log()[-3000:]}")
            if time.monotonic() > deadline:
                pytest.fail(f"arducopter instance {self.instance} did not listen on {self.port}")
            time.sleep(0.1)

    def stop(self) -> None:
        if self.proc.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(5)
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(5)
        self._log.close()


@pytest.fixture
def copters(tmp_path):
    started: list[Copter] = []
    try:
        for n, instance in enumerate(_free_instances(len(HOMES))):
            started.append(Copter(instance, n + 1, HOMES[n], tmp_path / f"copter{n + 1}"))
        for copter in started:
            copter.wait_listening(BOOT_S)
        yield started
    finally:
        for copter in started:
            copter.stop()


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
        pos = seen["GLOBAL_POSITION_INT"]
        lat, lon = pos.lat * 1e-7, pos.lon * 1e-7
        north = math.radians(lat - copter.home[0]) * 6378137.0
        east = math.radians(lon - copter.home[1]) * 6378137.0 * math.cos(math.radians(lat))
        return {
            "armed": bool(seen["HEARTBEAT"].base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED),
            "landed_state": seen["EXTENDED_SYS_STATE"].landed_state,
            "height_m": pos.relative_alt * 1e-3,
            "from_home_m": math.hypot(north, east),
        }
    finally:
        conn.close()


def test_mission_flies_two_sitl_copters_and_lands_them(copters, tmp_path):
    from pymavlink import mavutil

    run = fly_cli([c.connection for c in copters], tmp_path / "mission", SLOTS, MISSION_S)
    logs = "\n".join(f"--- {c.connection} ---\n{c.log()[-1500:]}" for c in copters)
    report = f"exit {run.returncode}\nstderr:\n{run.stderr[-4000:]}\nstdout:\n{run.stdout}\n{logs}"
    print(f"mission exit {run.returncode}\nstderr:\n{run.stderr}\nstdout:\n{run.stdout}")  # -rP

    summary_path = tmp_path / "mission" / "summary.json"
    assert summary_path.is_file(), report
    summary = json.loads(summary_path.read_text())
    assert summary["state"] == "completed", report
    assert run.returncode == 0, report
    assert phases(run.stderr) == PHASES, report
    assert summary["slots_flown"] == SLOTS, report
    assert summary["lost_vehicles"] == [], report
    assert summary["reason"].startswith(f"all {SLOTS} slots flown"), report
    assert "landed within" not in summary["reason"], report  # "not every vehicle landed ..."
    assert "return incomplete" not in summary["reason"], report

    rows = (tmp_path / "mission" / "telemetry.csv").read_text().strip().splitlines()
    header, rows = rows[0].split(","), [r.split(",") for r in rows[1:]]
    assert [int(r[0]) for r in rows] == list(range(1, SLOTS + 1)), report
    for i in range(len(copters)):
        heights = [float(r[header.index(f"uav{i}_z_m")]) for r in rows]
        assert min(heights) > 60.0, f"vehicle {i} tracked at {min(heights):.1f} m\n{report}"

    for copter in copters:
        after = _after_landing(copter)
        print(f"{copter.connection} after the mission: {after}")
        assert not after["armed"], f"{copter.connection} still armed: {after}\n{report}"
        assert after["landed_state"] == mavutil.mavlink.MAV_LANDED_STATE_ON_GROUND, after
        assert abs(after["height_m"]) < 1.0, after
        assert after["from_home_m"] < 5.0, after
