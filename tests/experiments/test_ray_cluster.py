"""The Ray backend on a real two-node cluster on loopback: a head and a second node, each in
its own process group with its own temp dir and one CPU. ``swarm-isac experiment smoke
--backend ray --ray-address 127.0.0.1:P`` runs its tasks on both nodes (Ray's own state API
says where each ran), and its results equal the local backend's; an address where no
cluster answers ends quickly with one line."""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from swarm_isac.experiments.paper import EXPERIMENTS
from swarm_isac.experiments.runs import load_cached
from tests.markers import CPU_BOUND

pytestmark = [pytest.mark.ray_cluster, CPU_BOUND]

RAY = str(Path(sys.executable).with_name("ray"))
ONE_CPU_ON_LOOPBACK = ("--num-cpus=1", "--node-ip-address=127.0.0.1")
SEEDS = 2  # smoke: c-happo and nqr, 2 seeds each: 4 tasks for 2 one-CPU nodes


# Ray's state API, asked from a process of its own: Ray keeps the first authentication
# token it reads for the life of a process, and this one's later tests start other instances
STATE = """
import json, sys
from ray.util.state import list_nodes, list_tasks
nodes = [n.node_id for n in list_nodes(address=sys.argv[1]) if n.state == "ALIVE"]
execute = [("func_or_class_name", "=", "execute")]
tasks = [[t.node_id, t.state] for t in list_tasks(address=sys.argv[1], filters=execute)]
print(json.dumps({"nodes": nodes, "tasks": tasks}))
"""


def _state(dashboard: str, env: dict[str, str]) -> dict:
    """The cluster's live node ids and its ``execute`` tasks' (node id, state)."""
    out = subprocess.run(
        [sys.executable, "-c", STATE, dashboard],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _ray_start(args: list[str], env: dict[str, str], groups: list[int]) -> None:
    """``ray start ARGS`` in a new session (process group), whose id joins ``groups`` at
    once (the node's daemons, gcs, raylet and workers, keep it; a start that fails half-way
    leaves some to stop)."""
    proc = subprocess.Popen(
        [RAY, "start", "--disable-usage-stats", *args],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    groups.append(proc.pid)
    out, _ = proc.communicate(timeout=180)
    assert proc.returncode == 0, out


def _stop(pgid: int) -> None:
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(pgid, sig)
        except ProcessLookupError:
            return
        time.sleep(2)


@pytest.fixture(scope="module")
def cluster():
    """(gcs address, dashboard URL, env for drivers) of a head plus one more node."""
    # Ray's sockets live in its temp dir, and AF_UNIX paths end at 107 bytes: a short root
    root = Path(tempfile.mkdtemp(prefix="swarm-isac-ray-"))
    port, dashboard = _free_port(), _free_port()
    env = {
        **os.environ,
        "RAY_AUTH_TOKEN_PATH": str(root / "auth_token"),  # not the user's ~/.ray
        "RAY_DISABLE_IMPORT_WARNING": "1",
    }
    # the clusters' own token: what `ray get-auth-token` on a head would print
    (root / "auth_token").write_text("swarm-isac-test-cluster-" + os.urandom(8).hex())
    groups = []
    try:
        head = [f"--port={port}", f"--temp-dir={root / 'head'}", "--include-dashboard=true"]
        head += ["--dashboard-host=127.0.0.1", f"--dashboard-port={dashboard}"]
        _ray_start(["--head", *head, *ONE_CPU_ON_LOOPBACK], env, groups)
        node = [f"--address=127.0.0.1:{port}", f"--temp-dir={root / 'node'}"]
        _ray_start([*node, *ONE_CPU_ON_LOOPBACK], env, groups)
        yield f"127.0.0.1:{port}", f"http://127.0.0.1:{dashboard}", env
    finally:
        for pgid in reversed(groups):
            _stop(pgid)
        shutil.rmtree(root, ignore_errors=True)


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
    alive = _state(dashboard, env)["nodes"]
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
    tasks = _state(dashboard, env)["tasks"]
    finished = [node for node, state in tasks if state == "FINISHED"]
    assert len(finished) == 2 * SEEDS, tasks
    assert set(finished) == set(alive)  # both nodes worked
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
