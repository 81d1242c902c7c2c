"""What the opt-in SITL tests share: ``swarm-isac mission`` run as a user runs it, watched
line by line while it flies, and the phases it printed."""

from __future__ import annotations

import contextlib
import csv
import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest


class MissionCli:
    """``swarm-isac mission --link LINK --vehicle ... --policy POLICY`` in a subprocess;
    its stderr lines are kept as they come (``lines``), each with its arrival time."""

    def __init__(
        self,
        connections: list[str],
        out: Path,
        slots: int,
        link: str = "mavlink",
        extra: tuple[str, ...] = (),
        policy: str = "hover-zf",
    ) -> None:
        argv = [sys.executable, "-m", "swarm_isac", "mission", "--link", link]
        for conn in connections:
            argv += ["--vehicle", conn]
        argv += ["--policy", policy, "--slots", str(slots), "--out", str(out), "--json"]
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
    connections: list[str],
    out: Path,
    slots: int,
    timeout_s: float,
    link: str = "mavlink",
    extra: tuple[str, ...] = (),
    policy: str = "hover-zf",
) -> subprocess.CompletedProcess:
    """Fly a whole mission (``extra``: more CLI arguments) and return how the CLI ended."""
    return MissionCli(connections, out, slots, link, extra, policy).finish(timeout_s)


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


PHASES = ["preflight", "taking_off", "tracking", "returning", "completed"]


def check_completed(run: subprocess.CompletedProcess, out: Path, slots: int, n: int, logs: str):
    """A whole mission as it should go: phases, summary (completed, every slot, nobody out of
    the mission, a clean return), every UAV above 60 m while tracking. Returns the summary
    and the report that failures print."""
    report = f"exit {run.returncode}\nstderr:\n{run.stderr[-4000:]}\nstdout:\n{run.stdout}\n{logs}"
    print(f"mission exit {run.returncode}\nstderr:\n{run.stderr}\nstdout:\n{run.stdout}")  # -rP
    summary_path = out / "summary.json"
    assert summary_path.is_file(), report
    summary = json.loads(summary_path.read_text())
    assert summary["state"] == "completed", report
    assert run.returncode == 0, report
    assert phases(run.stderr) == PHASES, report
    assert summary["slots_flown"] == slots and summary["out_of_mission"] == [], report
    assert summary["reason"].startswith(f"all {slots} slots flown"), report
    assert "landed within" not in summary["reason"], report  # "not every vehicle landed ..."
    assert "return incomplete" not in summary["reason"], report
    rows = (out / "telemetry.csv").read_text().strip().splitlines()
    header, rows = rows[0].split(","), [r.split(",") for r in rows[1:]]
    assert [int(r[0]) for r in rows] == list(range(1, slots + 1)), report
    for i in range(n):
        heights = [float(r[header.index(f"uav{i}_z_m")]) for r in rows]
        assert min(heights) > 60.0, f"vehicle {i} tracked at {min(heights):.1f} m\n{report}"
    return summary, report


def stop_group(proc: subprocess.Popen, wait_s: float) -> None:
    """SIGTERM a simulator's process group, SIGKILL it after ``wait_s``."""
    if proc.poll() is not None:
        return
    with contextlib.suppress(ProcessLookupError):
        os.killpg(proc.pid, signal.SIGTERM)
    try:
        proc.wait(wait_s)
    except subprocess.TimeoutExpired:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(5)


def landing_report(seen: dict, home: tuple) -> dict:
    """From a vehicle's HEARTBEAT and GLOBAL_POSITION_INT (``seen`` by type): armed, height
    above home and horizontal distance from ``home`` (lat deg, lon deg, ...), m."""
    pos = seen["GLOBAL_POSITION_INT"]
    lat, lon = pos.lat * 1e-7, pos.lon * 1e-7
    north = math.radians(lat - home[0]) * 6378137.0
    east = math.radians(lon - home[1]) * 6378137.0 * math.cos(math.radians(lat))
    return {
        "armed": bool(seen["HEARTBEAT"].base_mode & 128),  # MAV_MODE_FLAG_SAFETY_ARMED
        "height_m": pos.relative_alt * 1e-3,
        "from_home_m": math.hypot(north, east),
    }


def completed_outputs(out: Path, stderr: str) -> tuple[dict, list[dict]]:
    """A CLI mission's summary and its telemetry.csv rows (dicts), once the summary says it
    completed."""
    summary = json.loads((out / "summary.json").read_text())
    assert summary["state"] == "completed", stderr[-3000:]
    with (out / "telemetry.csv").open() as fh:
        return summary, list(csv.DictReader(fh))


def assert_landed_home(after: dict, name: str, report: str) -> None:
    """``landing_report`` after a mission: disarmed, within 1 m of home's height and 5 m of
    home."""
    print(f"{name} after the mission: {after}")
    assert not after["armed"], f"{name} still armed: {after}\n{report}"
    assert abs(after["height_m"]) < 1.0, after
    assert after["from_home_m"] < 5.0, after
