"""What the opt-in SITL tests share: ``swarm-isac mission`` run as a user runs it, watched
line by line while it flies, and the phases it printed."""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest


class MissionCli:
    """``swarm-isac mission --link LINK --vehicle ... --policy hover-zf`` in a subprocess;
    its stderr lines are kept as they come (``lines``), each with its arrival time."""

    def __init__(
        self,
        connections: list[str],
        out: Path,
        slots: int,
        link: str = "mavlink",
        extra: tuple[str, ...] = (),
    ) -> None:
        argv = [sys.executable, "-m", "swarm_isac", "mission", "--link", link]
        for conn in connections:
            argv += ["--vehicle", conn]
        argv += ["--policy", "hover-zf", "--slots", str(slots), "--out", str(out), "--json"]
        self.argv = [*argv, *extra]
        self.proc = subprocess.Popen(
            self.argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
        self.lines: list[tuple[float, str]] = []
        self._stdout: list[str] = []
        self._readers = [
            threading.Thread(target=self._read_stderr, daemon=True),
            threading.Thread(target=lambda: self._stdout.extend(self.proc.stdout), daemon=True),
        ]
        for reader in self._readers:
            reader.start()

    def _read_stderr(self) -> None:
        for line in self.proc.stderr:
            for part in line.replace("\x1b[K", "").split("\r"):
                if part.strip():
                    self.lines.append((time.monotonic(), part.rstrip("\n")))

    @property
    def stderr(self) -> str:
        return "\n".join(text for _, text in self.lines)

    def wait_for(self, text: str, timeout_s: float) -> float:
        """The time.monotonic() at which a line containing ``text`` arrived."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for at, line in list(self.lines):
                if text in line:
                    return at
            if self.proc.poll() is not None:
                break
            time.sleep(0.05)
        self.finish(5.0)
        pytest.fail(f"no line with {text!r} within {timeout_s} s:\n{self.stderr[-4000:]}")

    def finish(self, timeout_s: float) -> subprocess.CompletedProcess:
        """Wait for the mission to end; past ``timeout_s`` stop it as Ctrl-C does (the
        vehicles hold, return and land) and fail."""
        try:
            self.proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(120)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
            pytest.fail(f"the mission took more than {timeout_s} s:\n{self.stderr[-4000:]}")
        for reader in self._readers:
            reader.join(5.0)
        return subprocess.CompletedProcess(
            self.argv, self.proc.returncode, "".join(self._stdout), self.stderr
        )


def fly_cli(
    connections: list[str], out: Path, slots: int, timeout_s: float, link: str = "mavlink"
) -> subprocess.CompletedProcess:
    """Fly a whole mission and return how the CLI ended."""
    return MissionCli(connections, out, slots, link).finish(timeout_s)


def phases(stderr: str) -> list[str]:
    """The mission states the CLI printed ("[state] reason" lines), repeats merged."""
    seen: list[str] = []
    for line in stderr.splitlines():
        line = line.strip()
        if line.startswith("[") and "]" in line:
            state = line[1 : line.index("]")]
            if not seen or seen[-1] != state:
                seen.append(state)
    return seen
