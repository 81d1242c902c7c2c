"""``swarm-isac serve --demo`` (what ``make demo`` runs): prints the dashboard URL and the
token, flies a mission on 2 stub vehicles, and Ctrl-C stops everything cleanly."""

from __future__ import annotations

import subprocess
import time

import pytest

from swarm_isac.policies import default_policy
from tests.api.live_service import ServiceProcess, wait_for_mission
from tests.mission.helpers import mission_system

pytestmark = pytest.mark.slow  # a real service with stub vehicles, for a minute


def test_demo_serves_a_live_mission_and_stops_cleanly(tmp_path):
    demo = ServiceProcess(tmp_path / "data", token=None, SWARM_ISAC_SHUTDOWN_TIMEOUT_S="3")
    demo.extra_args = ["--demo"]
    demo.start()
    try:
        token = (tmp_path / "data" / "api-token").read_text().strip()
        demo.token = token
        with demo.client() as client:
            mission = wait_for_mission(client, 1, lambda m: m["state"] == "tracking")
            assert mission["policy"] == default_policy(mission_system(link="mavlink"))
            assert len(mission["vehicles"]) == 2
        vehicles = demo.child_pids()
        assert len(vehicles) == 2  # the two stub vehicle processes
    finally:
        output = demo.stop()
    assert f"http://127.0.0.1:{demo.port}/" in output and token in output
    assert "mission service stopped" in output
    time.sleep(0.5)
    assert not [pid for pid in vehicles if alive(pid)]

    again = ServiceProcess(tmp_path / "data", token=token).start()
    try:
        with again.client() as client:
            assert client.get("/missions/1").json()["state"] == "interrupted"
    finally:
        again.stop()


def test_serve_refuses_a_taken_port_before_starting_anything(tmp_path):
    first = ServiceProcess(tmp_path / "one").start()
    try:
        second = ServiceProcess(tmp_path / "two")
        second.port = first.port
        second.extra_args = ["--demo"]
        done = subprocess.run(
            second.command(), env=second.env, capture_output=True, text=True, timeout=120
        )
        assert done.returncode == 2
        assert f"cannot listen on 127.0.0.1:{first.port}" in done.stderr
        assert "Traceback" not in done.stderr
        assert not (tmp_path / "two").exists()  # no data directory, no mission, no vehicles
    finally:
        first.stop()


def alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as stat:
            return stat.read().split()[2] != "Z"
    except FileNotFoundError:
        return False
