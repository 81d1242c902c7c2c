"""A swarm of stub vehicles, one process and one port per vehicle (system ids 1..n).

Vehicle i stands at its own EKF origin, placed ``home_layout_enu_m(n)[i]`` about the BS's
geodetic position, so that each has a different LOCAL_NED frame, as real vehicles do.
``kill(i)`` ends vehicle i's process at once (a vehicle dying mid-flight); ``close()`` ends
them all. With ``base_port`` None every vehicle binds a free port. ``origin_delay_s`` (wall,
2 s by default) passes from each start to its EKF origin, which lies ``origin_offset_m``
(0.09 m) above home; ``takeoff_refusal_s`` (None: the flavour's, ArduPilot 2 s) is how long
after arming a take-off is refused; ``health_delay_s`` (None: the flavour's, PX4 2.6 s) how
long after the origin arming is refused; ``params`` start every vehicle with these parameter
values (``sim.params``).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path

from sim.transport import Faults
from sim.vehicle import DEFAULT_ORIGIN_DELAY_S, DEFAULT_ORIGIN_OFFSET_M
from swarm_isac.config import SystemConfig
from swarm_isac.mission.frames import home_layout_enu_m, origin_offset_geodetic
from swarm_isac.mission.spec import signing_secret

REPO_ROOT = Path(__file__).resolve().parent.parent
SERIAL_BAUD = 57600  # a SiK telemetry radio's; a pseudo-terminal ignores it


class StubSwarm:
    """``with StubSwarm(4) as swarm: ... swarm.connection_strings ...``."""

    def __init__(
        self,
        n: int,
        flavour: str = "ardupilot",
        base_port: int | None = None,
        speedup: float = 1.0,
        signing_key: str | None = None,
        faults: Faults | Sequence[Faults | None] | None = None,
        transport: str = "udp",
        bs_geodetic: tuple[float, float, float] | None = None,
        host: str = "127.0.0.1",
        gcs_failsafe_s: float = 5.0,
        origin_delay_s: float = DEFAULT_ORIGIN_DELAY_S,
        origin_offset_m: float = DEFAULT_ORIGIN_OFFSET_M,
        takeoff_refusal_s: float | None = None,
        params: dict[str, float] | None = None,
        health_delay_s: float | None = None,
    ) -> None:
        if not 1 <= n <= 250:
            raise ValueError(f"vehicles: allowed range is 1..250, got {n}")
        if flavour not in ("ardupilot", "px4"):
            raise ValueError(f"flavour: must be ardupilot or px4, got {flavour!r}")
        if transport not in ("udp", "tcp", "serial"):
            raise ValueError(f"transport: must be udp, tcp or serial, got {transport!r}")
        if not speedup > 0:
            raise ValueError(f"speedup: must be > 0, got {speedup}")
        if base_port is not None and not 1 <= base_port <= 65535 - n:
            raise ValueError(f"base-port: allowed range is 1..{65535 - n}, got {base_port}")
        if faults is None or isinstance(faults, Faults):
            faults = [faults] * n
        if len(faults) != n:
            raise ValueError(f"faults: need one entry per vehicle ({n}), got {len(faults)}")
        self.n, self.flavour, self.transport, self.host = n, flavour, transport, host
        geo = bs_geodetic or SystemConfig().bs_geodetic
        self.origins = [origin_offset_geodetic(geo, h) for h in home_layout_enu_m(n)]
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join([str(REPO_ROOT), env.get("PYTHONPATH", "")])
        key = signing_secret(signing_key)
        if key is not None:
            env["SWARM_ISAC_SIGNING_KEY"] = key.hex()
        self.procs: list[subprocess.Popen] = []
        self.addresses: list[str] = []  # port numbers, or serial devices
        try:
            for i in range(n):
                cmd = [
                    sys.executable, "-m", "sim",
                    "--system-id", str(i + 1),
                    "--host", host,
                    "--port", str(0 if base_port is None else base_port + i),
                    "--transport", transport,
                    "--flavour", flavour,
                    "--speedup", str(speedup),
                    "--origin=" + ",".join(f"{v:.9f}" for v in self.origins[i]),
                    "--gcs-failsafe", str(gcs_failsafe_s),
                    "--faults", json.dumps(asdict(faults[i] or Faults())),
                    "--origin-delay", str(origin_delay_s),
                    "--origin-offset", str(origin_offset_m),
                    *(["--takeoff-refusal", str(takeoff_refusal_s)]
                      if takeoff_refusal_s is not None else []),
                    *(["--health-delay", str(health_delay_s)]
                      if health_delay_s is not None else []),
                    *(f"--param={name}={value}" for name, value in (params or {}).items()),
                ]  # fmt: skip
                log = tempfile.TemporaryFile(mode="w+")  # noqa: SIM115 -- lives as long as proc
                proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=log, text=True, env=env)
                proc.log = log
                self.procs.append(proc)
            for i, proc in enumerate(self.procs):
                self.addresses.append(self._ready_address(i, proc))
        except BaseException:
            self.close()
            raise

    @staticmethod
    def _ready_address(i: int, proc: subprocess.Popen) -> str:
        line = proc.stdout.readline()
        if not line.startswith("READY "):
            proc.wait(timeout=5.0) if proc.poll() is None else None
            proc.log.seek(0)
            err = proc.log.read()
            last = err.strip().splitlines()[-1:] or ["no READY line"]
            raise RuntimeError(f"stub vehicle {i} did not start: {last[0]}")
        return line.split()[1]

    @property
    def connection_strings(self) -> list[str]:
        """What ``--vehicle`` / ``MissionSpec.vehicles`` take, one per vehicle."""
        if self.transport == "serial":
            return [f"{device},{SERIAL_BAUD}" for device in self.addresses]
        scheme = "udpout" if self.transport == "udp" else "tcp"
        return [f"{scheme}:{self.host}:{port}" for port in self.addresses]

    def alive(self, i: int) -> bool:
        return self.procs[i].poll() is None

    def kill(self, i: int) -> None:
        """Vehicle i dies now (SIGKILL: no goodbye, no landing)."""
        self.procs[i].kill()
        self.procs[i].wait()

    def wait(self) -> None:
        """Block until every vehicle has exited."""
        for proc in self.procs:
            proc.wait()

    def close(self) -> None:
        """Stop every vehicle (SIGTERM, then SIGKILL after 3 s); idempotent."""
        for proc in self.procs:
            if proc.poll() is None:
                proc.terminate()
        for proc in self.procs:
            try:
                proc.wait(timeout=3.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
            proc.stdout.close()
            proc.log.close()

    def __enter__(self) -> StubSwarm:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:
        if getattr(self, "procs", None):
            self.close()
