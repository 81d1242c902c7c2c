"""``swarm-isac experiment``: the paper's Section V experiments, over seeds, cached."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from swarm_isac.cli.common import UserError, add_command
from swarm_isac.experiments.backends import BACKENDS
from swarm_isac.experiments.paper import DEFAULT_RESULTS, EXPERIMENTS, PAPER_EXPERIMENTS
from swarm_isac.experiments.runs import DEFAULT_CACHE, DEFAULT_WORK


def register(sub: argparse._SubParsersAction) -> None:
    listing = "; ".join(f"{e.name}: {e.description}" for e in EXPERIMENTS.values())
    parser = add_command(
        sub,
        "experiment",
        run,
        help="reproduce a figure of the paper's Section V over seeds (rank, lambda-c, main, "
        "tracking, trajectories, ablation, uav-count, alternatives, or all; smoke checks a "
        "backend)",
        description="Run a named experiment of the paper's Section V and write "
        "OUT/NAME/: its data (CSV), figure (PNG), summary.md and runs.csv. Every run "
        "(training plus held-out evaluation) is cached under --cache by the hash of its "
        "full configuration, so a rerun trains only what is missing; an interrupted "
        "training resumes from its checkpoint in --work. Several names (or all) share one "
        f"pool of runs (all: every experiment but smoke). The experiments: {listing}.",
    )
    parser.add_argument("names", nargs="+", metavar="NAME", help="experiment(s), or all")
    parser.add_argument(
        "--seeds",
        metavar="K",
        help="seeds 0..K-1 per configuration, K >= 1 (default: 10 for main and ablation, "
        "3 otherwise, 2 for smoke)",
    )
    parser.add_argument(
        "--jobs", metavar="J", default="2", help="runs at a time (2; one core each)"
    )
    parser.add_argument(
        "--backend",
        choices=BACKENDS,
        default="local",
        help="local: a process pool on this machine (default); ray: Ray tasks (pip install "
        "'swarm-isac[ray]'), on the cluster at --ray-address or $RAY_ADDRESS, else on a "
        "local Ray instance",
    )
    parser.add_argument(
        "--ray-address",
        metavar="ADDR",
        help="Ray cluster: HEAD:PORT of `ray start --head` (or ray://HEAD:10001, Ray Client); "
        "one that does not answer within 10 s is an error",
    )
    parser.add_argument(
        "--cache", type=Path, default=DEFAULT_CACHE, help=f"run cache ({DEFAULT_CACHE})"
    )
    parser.add_argument(
        "--work", type=Path, default=DEFAULT_WORK, help=f"checkpoints ({DEFAULT_WORK})"
    )
    parser.add_argument(
        "--out", type=Path, default=DEFAULT_RESULTS, help=f"results root ({DEFAULT_RESULTS})"
    )
    parser.add_argument(
        "--cached-only",
        action="store_true",
        help="train nothing: report the runs the cache holds and name the missing ones in "
        "summary.md (a sweep that is still under way, or one cut short)",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def _count(option: str, text: str | None) -> int | None:
    if text is None:
        return None
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise UserError(f"{option}: must be an integer >= 1, got {text!r}")
    return value


def _run_missing(names: list[str], seeds: int | None, args, backend: dict) -> None:
    """Train and evaluate, in one pool, the runs of ``names`` that the cache lacks."""
    from tqdm import tqdm

    from swarm_isac.experiments.backends import BackendError, run_specs

    specs = []
    for name in names:
        e = EXPERIMENTS[name]
        specs += e.specs(e.default_seeds if seeds is None else seeds)
    bar = tqdm(desc="runs", unit="run", file=sys.stderr, disable=args.no_progress or None)

    def progress(result, done, total):
        bar.total = total
        bar.update()
        ev = result.evals[result.spec.evals[0][0]]
        bar.write(
            f"[{done}/{total}] {result.spec.label()}: trace(PCRB) "
            f"{ev['mean_pcrb_trace']:.4g}, violations {ev['violation_rate']:.1%}, "
            f"{result.seconds:.0f} s",
            file=sys.stderr,
        )

    try:
        run_specs(specs, report=progress, ray_address=args.ray_address, **backend)
    except BackendError as err:
        raise UserError(str(err)) from None
    finally:
        bar.close()


def run(args: argparse.Namespace) -> int:
    from swarm_isac.experiments.paper import run_experiment

    names = list(PAPER_EXPERIMENTS) if args.names == ["all"] else args.names
    unknown = [n for n in names if n not in EXPERIMENTS]
    if unknown:
        raise UserError(
            f"experiment: unknown name {unknown[0]!r}; known: {', '.join(EXPERIMENTS)}, all"
        )
    seeds, jobs = _count("--seeds", args.seeds), _count("--jobs", args.jobs)
    backend = {"jobs": jobs, "backend": args.backend, "cache": args.cache, "work": args.work}
    if not args.cached_only:
        _run_missing(names, seeds, args, backend)
    for name in names:  # every run is cached now (or --cached-only): the reports only read
        e = EXPERIMENTS[name]
        out = run_experiment(name, seeds, args.out, cached_only=args.cached_only, **backend)
        print(f"{name}{f' ({e.figure})' if e.figure else ''}: wrote {out}/summary.md")
    return 0
