"""``swarm-isac sim`` prints one connection string per vehicle and cleans up on Ctrl-C."""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from tests.sim.gcs import Gcs

ROOT = Path(__file__).resolve().parents[2]


@contextlib.contextmanager
def sim_command(*args: str, vehicles: int, stop: int = signal.SIGINT):
    """Run ``swarm-isac sim --vehicles N ARGS``; yields its connection strings; ``stop``
    (Ctrl-C, or SIGTERM as docker stop sends) at the end must stop it with exit 0."""
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
    }
    proc = subprocess.Popen(
        [sys.executable, "-c", "from swarm_isac.cli import main; raise SystemExit(main())",
         "sim", "--vehicles", str(vehicles), *args],
        stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=env,
    )  # fmt: skip
    try:
        lines = [proc.stdout.readline() for _ in range(vehicles)]
        yield [line.rsplit(" ", 1)[-1].strip() for line in lines]
    finally:
        proc.send_signal(stop)
        assert proc.wait(timeout=15) == 0
        proc.stdout.close()


@pytest.mark.parametrize("stop", [signal.SIGINT, signal.SIGTERM])
def test_sim_command_prints_connection_strings_and_stops_cleanly(stop):
    with sim_command("--flavour", "px4", "--speedup", "5", vehicles=2, stop=stop) as conns:
        assert all(c.startswith("udpout:127.0.0.1:") for c in conns), conns
        g = Gcs(conns[1])
        assert g.sysid == 2 and g.hb.autopilot == 12  # MAV_AUTOPILOT_PX4
        g.close()
    for conn in conns:  # every vehicle process is gone: its port can be bound again
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.bind(("127.0.0.1", int(conn.rsplit(":", 1)[1])))


def test_sim_command_serves_serial_lines():
    with sim_command("--transport", "serial", vehicles=1) as conns:
        assert conns[0].startswith("/dev/pts/") and conns[0].endswith(",57600"), conns
        g = Gcs(conns[0])
        assert g.sysid == 1 and g.hb.autopilot == 3  # MAV_AUTOPILOT_ARDUPILOTMEGA
        g.close()
    assert not os.path.exists(conns[0].split(",")[0])  # the vehicle's line is gone with it
