"""``swarm-isac sim`` prints one connection string per vehicle and cleans up on Ctrl-C."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
from pathlib import Path

from tests.sim.gcs import Gcs

ROOT = Path(__file__).resolve().parents[2]


def test_sim_command_prints_connection_strings_and_stops_cleanly():
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
    }
    proc = subprocess.Popen(
        [sys.executable, "-c", "from swarm_isac.cli import main; raise SystemExit(main())",
         "sim", "--vehicles", "2", "--flavour", "px4", "--speedup", "5"],
        stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=env,
    )  # fmt: skip
    try:
        lines = [proc.stdout.readline() for _ in range(2)]
        conns = [line.rsplit(" ", 1)[-1].strip() for line in lines]
        assert all(c.startswith("udpout:127.0.0.1:") for c in conns), lines
        g = Gcs(conns[1])
        assert g.sysid == 2 and g.hb.autopilot == 12  # MAV_AUTOPILOT_PX4
        g.close()
    finally:
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=15) == 0
        proc.stdout.close()
    for conn in conns:  # every vehicle process is gone: its port can be bound again
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.bind(("127.0.0.1", int(conn.rsplit(":", 1)[1])))
