"""docker-compose.yml is valid: ``docker compose config`` (compose-go's binary from the dev
extra, or a Docker compose plugin) resolves the default stub swarm and the ``sitl`` profile."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from swarm_isac.config import SystemConfig
from swarm_isac.mission.frames import home_layout_enu_m, origin_offset_geodetic

REPO_ROOT = Path(__file__).resolve().parents[2]


def compose_command() -> list[str]:
    beside_python = Path(sys.executable).with_name("docker-compose")
    for candidate in (str(beside_python), shutil.which("docker-compose")):
        if candidate and Path(candidate).exists():
            return [candidate]
    docker = shutil.which("docker")
    plugin = docker and subprocess.run([docker, "compose", "version"], capture_output=True)
    if plugin and plugin.returncode == 0:
        return [docker, "compose"]
    pytest.fail("no compose binary: install the dev extra (compose-go) or Docker's plugin")


def compose_config(*args: str) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("COMPOSE_", "SWARM_ISAC_"))}
    done = subprocess.run(
        [*compose_command(), *args, "config", "--format", "json"],
        cwd=REPO_ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


def test_default_profile_runs_the_service_and_two_stub_vehicles():
    config = compose_config()
    assert set(config["services"]) == {"api", "stub-1", "stub-2"}
    api = config["services"]["api"]
    assert [(p["host_ip"], p["target"]) for p in api["ports"]] == [("127.0.0.1", 8000)]
    assert [(v["source"], v["target"]) for v in api["volumes"]] == [("swarm-data", "/data")]
    assert "swarm-data" in config["volumes"]
    assert config["networks"]["vehicles"]["internal"] is True
    for name in ("stub-1", "stub-2"):
        assert set(config["services"][name]["networks"]) == {"vehicles"}
    assert set(api["networks"]) == {"vehicles", "operators"}


def test_stub_containers_stand_where_the_stub_swarm_puts_its_vehicles():
    services = compose_config()["services"]
    homes = [origin_offset_geodetic(SystemConfig().bs_geodetic, h) for h in home_layout_enu_m(2)]
    for i, home in enumerate(homes):
        command = services[f"stub-{i + 1}"]["command"]
        origin = next(a for a in command if a.startswith("--origin="))
        lat, lon, alt = (float(v) for v in origin.removeprefix("--origin=").split(","))
        assert abs(lat - home[0]) < 1e-8 and abs(lon - home[1]) < 1e-8 and abs(alt - home[2]) < 1e-3


def test_sitl_profile_replaces_the_stubs_with_ardupilot_sitl():
    config = compose_config("--profile", "sitl")
    assert set(config["services"]) == {"api", "sitl-1", "sitl-2"}
    assert all(set(config["services"][s]["networks"]) == {"vehicles"} for s in ("sitl-1", "sitl-2"))


def test_docker_waits_for_the_service_to_land_its_vehicles():
    """docker compose kills after stop_grace_period; the service's own shutdown wait
    (SWARM_ISAC_SHUTDOWN_TIMEOUT_S) must end before it."""
    api = compose_config()["services"]["api"]
    shutdown_s = float(api["environment"]["SWARM_ISAC_SHUTDOWN_TIMEOUT_S"])
    grace = api["stop_grace_period"]
    grace_s = float(grace.removesuffix("s")) if isinstance(grace, str) else grace / 1e9
    assert shutdown_s == 30.0
    assert grace_s >= shutdown_s + 5.0
