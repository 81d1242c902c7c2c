"""A throwaway PostgreSQL server on a free loopback port, for the service's PostgreSQL path.

It runs Debian's server binaries (``make test`` installs the ``postgresql`` package when they
are missing) on a cluster in a temporary folder with trust authentication, as the
``postgres`` user when the tests run as root (the server refuses root).
"""

from __future__ import annotations

import glob
import os
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import psycopg

from tests.api.live_service import free_port


def server_binaries() -> Path:
    """The folder holding ``initdb`` and ``pg_ctl``."""
    found = shutil.which("initdb")
    if found:
        return Path(found).resolve().parent
    candidates = sorted(glob.glob("/usr/lib/postgresql/*/bin/initdb"))
    if not candidates:
        raise RuntimeError(
            "PostgreSQL server binaries not found: install Debian's postgresql package "
            "(make test does)"
        )
    return Path(candidates[-1]).parent


class PostgresServer:
    """``with PostgresServer() as pg: pg.url``: a SQLAlchemy URL of a fresh database. The
    cluster lives in its own folder under the system's temp dir (pytest's tmp_path is not
    reachable by the ``postgres`` user) and is removed at the end."""

    def __init__(self) -> None:
        self.folder = Path(tempfile.mkdtemp(prefix="swarm-isac-pg-"))
        self.port = free_port()
        self.bin = server_binaries()
        self.url = f"postgresql+psycopg://postgres@127.0.0.1:{self.port}/postgres"

    def _run(self, *args: str) -> None:
        as_user = ["runuser", "-u", "postgres", "--"] if os.geteuid() == 0 else []
        done = subprocess.run([*as_user, *args], capture_output=True, text=True)
        if done.returncode != 0:
            raise RuntimeError(f"{Path(args[0]).name} failed: {done.stderr.strip()}")

    def __enter__(self) -> PostgresServer:
        try:
            return self._start()
        except BaseException:
            shutil.rmtree(self.folder, ignore_errors=True)
            raise

    def rows(self, table: str) -> int:
        """How many rows ``table`` holds, read straight from the server."""
        with psycopg.connect(f"host=127.0.0.1 port={self.port} user=postgres") as conn:
            return conn.execute(f"SELECT count(*) FROM {table}").fetchone()[0]

    def _start(self) -> PostgresServer:
        if os.geteuid() == 0:
            shutil.chown(self.folder, "postgres")
        data = str(self.folder / "cluster")
        self._run(str(self.bin / "initdb"), "-D", data, "-U", "postgres", "--auth=trust")
        self._run(str(self.bin / "pg_ctl"), "-D", data, "-l", str(self.folder / "log"), "-w",
                  "-o", f"-h 127.0.0.1 -p {self.port} -k {self.folder}", "start")  # fmt: skip
        deadline = time.monotonic() + 30.0
        while True:
            try:
                psycopg.connect(f"host=127.0.0.1 port={self.port} user=postgres").close()
                return self
            except psycopg.OperationalError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.2)

    def __exit__(self, *exc) -> None:
        try:
            self._run(str(self.bin / "pg_ctl"), "-D", str(self.folder / "cluster"), "-m", "fast",
                      "-w", "stop")  # fmt: skip
        finally:
            shutil.rmtree(self.folder, ignore_errors=True)
