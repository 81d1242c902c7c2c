"""Where an experiment's runs execute: a local process pool, or Ray tasks on a cluster.

Both backends call the same ``runs.execute`` on each spec that the cache lacks, so they give
the same cached results bit for bit. Ray is an optional extra (``pip install
'swarm-isac[ray]'``); it connects to ``ray_address`` (or the ``RAY_ADDRESS`` environment
variable: ``ray.init(address=...)``) and otherwise starts a local Ray instance. On a cluster
every node needs swarm-isac installed and the cache folder on a shared file system (the
tasks write their results there), or the driver's working folder shipped as the runtime
environment's ``working_dir``.
"""

from __future__ import annotations

import dataclasses
import multiprocessing
import os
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
        kwargs = {"address": address} if address else {"num_cpus": jobs}
        try:
            ray.init(**kwargs, include_dashboard=False, log_to_driver=False)
        except Exception as err:  # Ray raises ConnectionError, RuntimeError, TimeoutError...
            where = address or "a local instance"
            raise BackendError(f"backend ray: cannot start on {where}: {err}") from None
    try:
        task = ray.remote(num_cpus=1)(execute)
        refs = [task.remote(spec, cache.resolve(), work.resolve()) for spec in specs]
        while refs:
            ready, refs = ray.wait(refs, num_returns=1)
            yield ray.get(ready[0])
    finally:
        if started:
            ray.shutdown()
