"""ArduCopter SITL copters for the opt-in tests (marker ``sitl``): started as
docker-compose.yml's ``sitl`` profile has them (homes 10 m apart, 20 m west of the BS,
MAVLink on TCP 5760 + 10 * instance, SERIAL1 on 5762 + 10 * instance), each in its own
working directory, with the build tree's Tools/autotest/default_params/copter.parm (or
``ARDUPILOT_SITL_DEFAULTS``). They run only when ``ARDUPILOT_SITL_BIN`` points at an
``arducopter`` binary (docs/sitl.md); otherwise ``SITL_MARKS`` skips them with that reason.
"""

from __future__ import annotations

import os
import socket
import subprocess
import time
from pathlib import Path

import pytest

from tests.mission.sitl_helpers import stop_group

SITL_BIN = os.environ.get("ARDUPILOT_SITL_BIN", "")
REAL32 = 9  # MAV_PARAM_TYPE_REAL32
# docker-compose.yml's sitl-1 and sitl-2 (where StubSwarm(2) puts its vehicles).
HOMES = ((-35.363215937, 149.165009957, 584.0), (-35.363306062, 149.165009957, 584.0))
BOOT_S = 30.0  # the binary binds its ports in well under a second
MISSION_S = 600.0  # boot ~20 s, climb to 70 m, 15 slots, RTL from 70 m (~90 s)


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
SITL_MARKS = [
    pytest.mark.sitl,
    pytest.mark.skipif(_REASON is not None, reason=_REASON or ""),
    pytest.mark.timeout(MISSION_S + 300),
]


def port_free(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind(("", port))
        except OSError:
            return False
    return True


def free_instances(count: int) -> list[int]:
    """SITL instances whose TCP ports (SERIAL0..8: 5760, 5762, 5763, 5765..5768, + 10 *
    instance) are all free, so a copter already running here is left alone."""
    found = []
    for instance in range(20):
        if all(port_free(5760 + 10 * instance + k) for k in (0, 2, 3, 5, 6, 7, 8)):
            found.append(instance)
            if len(found) == count:
                return found
    pytest.fail(f"no {count} free ArduPilot SITL instances (TCP 5760 + 10 * i) for i < 20")


class Copter:
    """One ``arducopter`` process in its own working directory."""

    def __init__(
        self, instance: int, sysid: int, home: tuple, folder: Path, speedup: float = 1.0
    ) -> None:
        self.instance, self.port, self.home = instance, 5760 + 10 * instance, home
        folder.mkdir(parents=True)
        self.log_path = folder / "arducopter.log"
        self._log = self.log_path.open("wb")
        self.proc = subprocess.Popen(
            [
                SITL_BIN, "--model", "+", "--speedup", f"{speedup:g}", "--instance", str(instance),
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
        stop_group(self.proc, 5.0)
        self._log.close()


def second_port(copter: Copter):
    """A pymavlink GCS (system 254) on the copter's SERIAL1: where faults are injected."""
    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink import mavutil

    conn = mavutil.mavlink_connection(
        f"tcp:127.0.0.1:{copter.port + 2}", source_system=254, dialect="ardupilotmega"
    )
    assert conn.wait_heartbeat(timeout=10) is not None, f"no heartbeat on {copter.port + 2}"
    return conn


def param_set(conn, name: str, value: float) -> None:
    """PARAM_SET, resent until the copter echoes the value."""
    for _ in range(5):
        conn.mav.param_set_send(conn.target_system, 1, name.encode(), value, REAL32)
        echo = conn.recv_match(type="PARAM_VALUE", blocking=True, timeout=1.0)
        while echo is not None and echo.param_id != name:
            echo = conn.recv_match(type="PARAM_VALUE", blocking=True, timeout=1.0)
        if echo is not None and abs(echo.param_value - value) < 1e-3:
            return
    pytest.fail(f"PARAM_SET {name} = {value} not echoed")
