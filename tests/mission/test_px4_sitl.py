"""Opt-in: fly a mission against two real PX4 SITL quadcopters (SIH, no Gazebo; marker
``px4_sitl``), over each link.

Runs only when ``PX4_SITL_BIN`` points at a ``px4`` SITL binary whose build tree holds its
rootfs (``build/px4_sitl_default/bin/px4`` beside ``etc/``; docs/sitl.md says how to build
one); otherwise it is reported as skipped, with that reason. Run it with

    PX4_SITL_BIN=/path/to/PX4-Autopilot/build/px4_sitl_default/bin/px4 \\
        .venv/bin/pytest -m px4_sitl tests/mission/test_px4_sitl.py

Each test starts two instances (the first free ones; homes 10 m apart as docker-compose.yml
has them), each in its own working directory and daemon mode, and runs ``swarm-isac mission
--link LINK --vehicle udpin:127.0.0.1:14540+i ...`` at once, so that the mission has to wait
for PX4's own readiness (its health checks pass about 3 s after its origin). It checks the
phases, the summary (completed, every slot flown, nobody out of the mission), the altitude
flown, and then, on a fresh connection, that each quad has landed and disarmed near home.
"""

from __future__ import annotations

import os
import socket
import subprocess
import time
from pathlib import Path

import pytest

from tests.mission.sitl_helpers import (
    assert_landed_home,
    check_completed,
    fly_cli,
    landing_report,
    stop_group,
)

PX4_BIN = os.environ.get("PX4_SITL_BIN", "")
SLOTS = 15
HOMES = ((-35.363215937, 149.165009957, 584.0), (-35.363306062, 149.165009957, 584.0))
MISSION_S = 480.0


def _rootfs() -> Path:
    return Path(PX4_BIN).resolve().parent.parent / "etc"


def _skip_reason() -> str | None:
    if not PX4_BIN:
        return (
            "PX4_SITL_BIN is not set: point it at a PX4 SITL binary "
            "(build/px4_sitl_default/bin/px4; docs/sitl.md says how to build one)"
        )
    if not (os.path.isfile(PX4_BIN) and os.access(PX4_BIN, os.X_OK)):
        return f"PX4_SITL_BIN={PX4_BIN} is not an executable file"
    if not (_rootfs() / "init.d-posix").is_dir():
        return f"no PX4 rootfs at {_rootfs()} (etc/init.d-posix beside bin/ of PX4_SITL_BIN)"
    return None


_REASON = _skip_reason()
pytestmark = [
    pytest.mark.px4_sitl,
    pytest.mark.skipif(_REASON is not None, reason=_REASON or ""),
    pytest.mark.timeout(MISSION_S + 180),
]


def _udp_free(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        try:
            sock.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def _free_instances(count: int) -> list[int]:
    """Instances whose UDP ports (API 14540+i / 14580+i, GCS 18570+i) are free."""
    found = [i for i in range(10) if all(_udp_free(p + i) for p in (14540, 14580, 18570))]
    if len(found) < count:
        pytest.fail(f"no {count} free PX4 SITL instances (UDP 14540 + i) for i < 10")
    return found[:count]


class Quad:
    """One ``px4 -i I -d`` process (SIH quadrotor) in its own working directory."""

    def __init__(self, instance: int, home: tuple, folder: Path) -> None:
        self.instance, self.home = instance, home
        folder.mkdir(parents=True)
        self.log_path = folder / "px4.log"
        self._log = self.log_path.open("wb")
        env = {
            **os.environ,
            "PX4_SIM_MODEL": "sihsim_quadx",
            "PX4_HOME_LAT": str(home[0]),
            "PX4_HOME_LON": str(home[1]),
            "PX4_HOME_ALT": str(home[2]),
        }
        self.proc = subprocess.Popen(
            [PX4_BIN, "-i", str(instance), "-d", str(_rootfs())],
            cwd=folder, env=env, stdin=subprocess.DEVNULL, stdout=self._log,
            stderr=subprocess.STDOUT, start_new_session=True,
        )  # fmt: skip

    @property
    def connection(self) -> str:
        return f"udpin:127.0.0.1:{14540 + self.instance}"

    def log(self) -> str:
        return self.log_path.read_text(errors="replace")

    def stop(self) -> None:
        stop_group(self.proc, 10.0)
        self._log.close()


@pytest.fixture
def quads(tmp_path):
    started: list[Quad] = []
    try:
        for n, instance in enumerate(_free_instances(len(HOMES))):
            started.append(Quad(instance, HOMES[n], tmp_path / f"quad{n + 1}"))
        yield started
    finally:
        for quad in started:
            quad.stop()


def _after_landing(quad: Quad) -> dict:
    """A fresh connection: armed, height above home (m), distance from home (m)."""
    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink import mavutil

    mav = mavutil.mavlink
    conn = mavutil.mavlink_connection(quad.connection, source_system=254)
    try:
        seen: dict = {}
        deadline = time.monotonic() + 15
        while len(seen) < 2 and time.monotonic() < deadline:
            msg = conn.recv_match(type=["HEARTBEAT", "GLOBAL_POSITION_INT"], timeout=1)
            if msg is None or (msg.get_type() == "HEARTBEAT" and msg.type == mav.MAV_TYPE_GCS):
                continue
            seen[msg.get_type()] = msg
        assert len(seen) == 2, f"{quad.connection}: only {sorted(seen)} after the mission"
        return landing_report(seen, quad.home)
    finally:
        conn.close()


@pytest.mark.parametrize("link", ["mavlink", "mavsdk"])
def test_mission_flies_two_px4_quads_and_lands_them(quads, tmp_path, link):
    run = fly_cli([q.connection for q in quads], tmp_path / "mission", SLOTS, MISSION_S, link)
    logs = "\n".join(f"--- {q.connection} ---\n{q.log()[-1500:]}" for q in quads)
    _summary, report = check_completed(run, tmp_path / "mission", SLOTS, len(quads), logs)

    for quad in quads:
        assert_landed_home(_after_landing(quad), quad.connection, report)
