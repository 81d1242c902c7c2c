"""The Ray backend on a real two-node cluster on loopback: a head and a second node, each in
its own process group with its own temp dir and one CPU. ``swarm-isac experiment smoke
--backend ray --ray-address 127.0.0.1:P`` runs its tasks on both nodes (Ray's own state API
says where each ran), and its results equal the local backend's; an address where no
cluster answers ends quickly with one line."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from ray.util.state import list_nodes, list_tasks  # ray: a dev dependency

from swarm_isac.experiments.paper import EXPERIMENTS
from swarm_isac.experiments.runs import load_cached

pytestmark = pytest.mark.ray_cluster

RAY = str(Path(sys.executable).with_name("ray"))
SEEDS = 2  # smoke: c-happo and nqr, 2 seeds each: 4 tasks for 2 one-CPU nodes


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _ray_start(args: list[str], env: dict[str, str]) -> int:
    """``ray start ARGS`` in a new session (process group); returns that group's id, which
    the node's daemons (gcs, raylet, workers) keep."""
    proc = subprocess.Popen(
        [RAY, "start", "--disable-usage-stats", *args],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    out, _ = proc.communicate(timeout=180)
    assert proc.returncode == 0, out
    return proc.pid


def _stop(pgid: int) -> None:
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(pgid, sig)
        except ProcessLookupError:
            return
        time.sleep(2)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """(gcs address, dashboard URL, env for drivers) of a head plus one more node."""
    root = tmp_path_factory.mktemp("ray")
    port, dashboard = _free_port(), _free_port()
    env = {
        **os.environ,
        "RAY_AUTH_TOKEN_PATH": str(root / "auth_token"),  # not the user's ~/.ray
        "RAY_DISABLE_IMPORT_WARNING": "1",
    }
    # the clusters' own token: what `ray get-auth-token` on a head would print
    (root / "auth_token").write_text("swarm-isac-test-cluster-" + os.urandom(8).hex())
    groups = []
    patch = pytest.MonkeyPatch()
    patch.setenv("RAY_AUTH_TOKEN_PATH", env["RAY_AUTH_TOKEN_PATH"])  # this process's state API
    try:
        groups.append(
            _ray_start(
                [
                    "--head",
                    f"--port={port}",
                    "--num-cpus=1",
                    "--node-ip-address=127.0.0.1",
                    f"--temp-dir={root / 'head'}",
                    "--include-dashboard=true",
                    "--dashboard-host=127.0.0.1",
                    f"--dashboard-port={dashboard}",
                ],
                env,
            )
        )
        groups.append(
            _ray_start(
                [
                    f"--address=127.0.0.1:{port}",
                    "--num-cpus=1",
                    "--node-ip-address=127.0.0.1",
                    f"--temp-dir={root / 'node'}",
                ],
                env,
            )
        )
        yield f"127.0.0.1:{port}", f"http://127.0.0.1:{dashboard}", env
    finally:
        patch.undo()
        for pgid in reversed(groups):
            _stop(pgid)


def _experiment(args: list[str], env: dict[str, str], timeout: float = 300):
    return subprocess.run(
        [sys.executable, "-m", "swarm_isac", "experiment", "smoke", *args, "--no-progress"],
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def test_a_sweep_runs_on_both_nodes_and_equals_the_local_backend(cluster, tmp_path):
    address, dashboard, env = cluster
    alive = [n for n in list_nodes(address=dashboard) if n.state == "ALIVE"]
    assert len(alive) == 2, alive
    common = ["--seeds", str(SEEDS), "--out", str(tmp_path / "out")]
    remote = _experiment(
        [
            *common,
            "--backend=ray",
            f"--ray-address={address}",
            f"--cache={tmp_path / 'ray'}",
            f"--work={tmp_path / 'wr'}",
        ],
        env,
    )
    assert remote.returncode == 0, remote.stderr
    tasks = list_tasks(address=dashboard, filters=[("func_or_class_name", "=", "execute")])
    finished = [t for t in tasks if t.state == "FINISHED"]
    assert len(finished) == 2 * SEEDS, tasks
    assert {t.node_id for t in finished} == {n.node_id for n in alive}  # both nodes worked
    local = _experiment([*common, "--jobs=2", f"--cache={tmp_path / 'loc'}"], env)
    assert local.returncode == 0, local.stderr
    specs = EXPERIMENTS["smoke"].specs(SEEDS)
    for spec in specs:
        a, b = load_cached(spec, tmp_path / "ray"), load_cached(spec, tmp_path / "loc")
        assert a is not None and b is not None and a.comparable() == b.comparable()
        for name in ("spec.json", "eval-heldout.json"):
            assert (tmp_path / "ray" / a.key / name).read_bytes() == (
                tmp_path / "loc" / b.key / name
            ).read_bytes()
        made = json.loads((tmp_path / "ray" / a.key / "machine.json").read_text())
        assert set(made) == {"training", "eval-heldout"}


def test_an_address_where_no_cluster_answers_fails_fast_with_one_line(tmp_path):
    start = time.monotonic()
    proc = _experiment(
        ["--backend=ray", f"--ray-address=127.0.0.1:{_free_port()}", f"--cache={tmp_path}"],
        dict(os.environ),
        timeout=60,
    )
    elapsed = time.monotonic() - start
    assert proc.returncode == 2 and proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "no Ray cluster answers at 127.0.0.1:" in lines[0], lines
    assert elapsed < 30, elapsed
