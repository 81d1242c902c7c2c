"""A real ``swarm-isac serve`` on a free loopback port, with its own data directory, and
helpers to drive it."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import httpx
from websockets.sync.client import connect

REPO_ROOT = Path(__file__).resolve().parents[2]
TOKEN = "test-token-0123456789"
START_TIMEOUT_S = 60.0


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class ServiceProcess:
    """``swarm-isac serve`` as a child process; ``stop()`` sends Ctrl-C and waits."""

    def __init__(self, data_dir: Path, token: str | None = TOKEN, **env: str) -> None:
        self.data_dir = data_dir
        self.port = free_port()
        self.base_url = f"http://127.0.0.1:{self.port}"
        self.token = token
        inherited = {k: v for k, v in os.environ.items() if not k.startswith("SWARM_ISAC_")}
        self.env = {**inherited, "PYTHONPATH": str(REPO_ROOT), **env}
        if token is not None:
            self.env["SWARM_ISAC_API_TOKEN"] = token
        self.proc: subprocess.Popen | None = None
        self.output = ""
        self._lines: list[str] = []
        self._reader: threading.Thread | None = None
        self.extra_args: list[str] = []

    def command(self) -> list[str]:
        return [
            sys.executable,
            "-c",
            "from swarm_isac.cli import main; raise SystemExit(main())",
            "serve",
            "--port",
            str(self.port),
            "--data-dir",
            str(self.data_dir),
            *self.extra_args,
        ]

    def start(self) -> ServiceProcess:
        self.proc = subprocess.Popen(
            self.command(),
            env=self.env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        # drain its output as it comes: a pipe nobody reads fills at 64 KiB and then blocks
        # the service's next log line, which a long fuzz run reached under load
        self._reader = threading.Thread(target=self._drain, args=(self.proc.stdout,), daemon=True)
        self._reader.start()
        deadline = time.monotonic() + START_TIMEOUT_S
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                self._reader.join(timeout=5)
                raise RuntimeError(f"serve exited: {''.join(self._lines)}")
            try:
                if httpx.get(f"{self.base_url}/api/v1/healthz", timeout=1.0).status_code == 200:
                    return self
            except httpx.TransportError:
                time.sleep(0.1)
        raise RuntimeError("serve did not become healthy")

    def stop(self) -> str:
        """Ctrl-C, wait for the clean shutdown; returns everything it printed."""
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=60)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        if self.proc is not None:
            self._reader.join(timeout=10)
            self.proc.stdout.close()
            self.output += "".join(self._lines)
            self._lines.clear()
            self.proc = None
        return self.output

    def _drain(self, stream) -> None:
        for line in stream:
            self._lines.append(line)

    def child_pids(self) -> list[int]:
        """The processes the service started (stub vehicles), from any of its threads."""
        tasks = Path(f"/proc/{self.proc.pid}/task").glob("*/children")
        return sorted(int(p) for task in tasks for p in task.read_text().split())

    def client(self, token: str | None = None) -> httpx.Client:
        token = token or self.token
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        return httpx.Client(base_url=f"{self.base_url}/api/v1", headers=headers, timeout=30.0)

    def stream(self, mission_id: int, token: str | None = None, after: int = 0):
        url = (
            f"ws://127.0.0.1:{self.port}/api/v1/missions/{mission_id}/stream"
            f"?token={token or self.token}&after={after}"
        )
        return connect(url, open_timeout=10, close_timeout=5)


def watch(
    service: ServiceProcess, mission_id: int, after: int = 0, timeout_s: float = 180.0
) -> list[dict]:
    """Every message of a mission's stream until the server closes it."""
    messages = []
    with service.stream(mission_id, after=after) as ws:
        deadline = time.monotonic() + timeout_s
        for text in ws:
            messages.append(json.loads(text))
            if time.monotonic() > deadline:
                raise TimeoutError(f"mission {mission_id} still streaming after {timeout_s} s")
    return messages


def wait_for_mission(client: httpx.Client, mission_id: int, done, timeout_s: float = 180.0) -> dict:
    """Poll GET /missions/{id} until ``done(mission)``; returns that mission."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        mission = client.get(f"/missions/{mission_id}").json()
        if done(mission):
            return mission
        time.sleep(0.1)
    raise TimeoutError(f"mission {mission_id}: condition not met within {timeout_s} s")
