"""Where an experiment's runs execute: a local process pool, or Ray tasks on a cluster.

Both backends call the same ``runs.execute`` on each spec that the cache lacks, so on one
machine they give the same cached results bit for bit. Ray is an optional extra (``pip
install 'swarm-isac[ray]'``); it connects to ``ray_address`` (or the ``RAY_ADDRESS``
environment variable: ``ray.init(address=...)``) and otherwise starts a local Ray instance.
On a cluster every node needs swarm-isac installed at the lock's versions, and the cache and
work folders on a file system that every node mounts at the same absolute path (the tasks
write their results there; the driver reads them).
"""

from __future__ import annotations

import dataclasses
import multiprocessing
import os
import socket
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from swarm_isac.experiments.runs import (
    DEFAULT_CACHE,
    DEFAULT_WORK,
    RunResult,
    RunSpec,
    execute,
    load_cached,
)

BACKENDS = ("local", "ray")

Report = Callable[[RunResult, int, int], None]
"""Called as each run finishes: (result, finished so far, runs to do)."""


class BackendError(RuntimeError):
    """The backend cannot start (Ray not installed, cluster unreachable)."""


def run_specs(
    specs: Sequence[RunSpec],
    jobs: int = 1,
    backend: str = "local",
    cache: Path = DEFAULT_CACHE,
    work: Path = DEFAULT_WORK,
    ray_address: str | None = None,
    report: Report | None = None,
) -> list[RunResult]:
    """The results of ``specs`` in their order; runs only what the cache lacks, ``jobs`` at a
    time. Specs with the same key are one run, evaluated as each of them asks."""
    if backend not in BACKENDS:
        raise ValueError(f"backend: unknown {backend!r}; allowed: {', '.join(BACKENDS)}")
    merged: dict[str, RunSpec] = {}  # one run per key, with the evaluations of all its specs
    for spec in specs:
        key = spec.key()
        if key not in merged:
            merged[key] = spec
            continue
        have = {name for name, _ in merged[key].evals}
        extra = tuple(e for e in spec.evals if e[0] not in have)
        merged[key] = dataclasses.replace(merged[key], evals=merged[key].evals + extra)
    results: dict[str, RunResult] = {}
    todo: dict[str, RunSpec] = {}
    for key, spec in merged.items():
        cached = load_cached(spec, cache)
        if cached is None:
            todo[key] = spec
        else:
            results[key] = cached
    pending = list(todo.values())
    if pending:
        run = _run_ray if backend == "ray" else _run_local
        for done, result in enumerate(run(pending, jobs, cache, work, ray_address), 1):
            results[result.key] = result
            if report is not None:
                report(result, done, len(pending))
    return [results[spec.key()] for spec in specs]


def _run_local(specs, jobs, cache, work, ray_address):
    if jobs == 1:
        for spec in specs:
            yield execute(spec, cache, work)
        return
    # spawn: torch and a forked parent's threads do not mix
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=jobs, mp_context=context) as pool:
        futures = [pool.submit(execute, spec, cache.resolve(), work.resolve()) for spec in specs]
        try:
            for future in as_completed(futures):
                yield future.result()
        except BaseException:
            for future in futures:
                future.cancel()
            raise


CONNECT_TIMEOUT_S = 10.0
"""How long a cluster address may take to accept a TCP connection, and Ray's GCS client to
answer (``RAY_py_gcs_connect_timeout_s``): an address that does not answer fails within
this instead of Ray's minutes of retries."""


def _host_port(address: str) -> tuple[str, int] | None:
    """(host, port) of a cluster address ``HOST:PORT`` or ``ray://HOST:PORT``; None for
    Ray's ``auto`` and ``local`` and for anything without a port."""
    text = address.removeprefix("ray://")
    host, sep, port = text.rpartition(":")
    if not sep or not port.isdigit() or not host:
        return None
    return host.strip("[]"), int(port)


def check_reachable(address: str, timeout_s: float = CONNECT_TIMEOUT_S) -> None:
    """Raise ``BackendError`` unless something at ``address`` accepts a TCP connection
    within ``timeout_s``."""
    target = _host_port(address)
    if target is None:
        return
    try:
        socket.create_connection(target, timeout=timeout_s).close()
    except OSError as err:
        reason = "no answer" if isinstance(err, TimeoutError) else err.strerror or str(err)
        raise BackendError(
            f"backend ray: no Ray cluster answers at {address} ({reason} within "
            f"{timeout_s:g} s); start one with `ray start --head --port PORT` or check "
            "--ray-address"
        ) from None


def _run_ray(specs, jobs, cache, work, ray_address):
    try:
        import ray
    except ImportError:
        raise BackendError(
            "backend ray: the ray package is not installed (pip install 'swarm-isac[ray]')"
        ) from None
    address = ray_address or os.environ.get("RAY_ADDRESS")
    started = not ray.is_initialized()
    if started:
        if address:
            check_reachable(address)
            os.environ.setdefault("RAY_py_gcs_connect_timeout_s", f"{CONNECT_TIMEOUT_S:g}")
        # "local": a new instance even where `ray start` left a cluster on this machine,
        # which a bare ray.init() would join
        kwargs = {"address": address} if address else {"address": "local", "num_cpus": jobs}
        try:
            ray.init(**kwargs, include_dashboard=False, log_to_driver=False)
        except Exception as err:  # Ray raises ConnectionError, RuntimeError, TimeoutError...
            where = address or "a local instance"
            reason = " ".join(str(err).split()) or type(err).__name__  # one line
            raise BackendError(f"backend ray: cannot start on {where}: {reason}") from None
    try:
        task = ray.remote(num_cpus=1)(execute)
        refs = [task.remote(spec, cache.resolve(), work.resolve()) for spec in specs]
        while refs:
            ready, refs = ray.wait(refs, num_returns=1)
            yield ray.get(ready[0])
    finally:
        if started:
            ray.shutdown()
