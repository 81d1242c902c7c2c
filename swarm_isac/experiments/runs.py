"""One run of an experiment: a training (or a baseline) plus its held-out evaluations, cached
by the hash of its full configuration.

A ``RunSpec`` names a method (a training preset of ``config.METHODS``, or a policy that needs
no training: a baseline or a shipped policy), the system configuration (scenario plus
``key=value`` overrides), the training hyper-parameter overrides, the episode budget, the
seed, and the evaluations to run on the result (each a name and system overrides on top of
the run's configuration: the held-out protocol, 20 episodes on seeds 10000..10019).

The cache (``DEFAULT_CACHE``, committed) holds per run ``CACHE/KEY/``:
``spec.json`` (the spec and the full resolved configurations), ``metrics.csv`` (one row per
training episode), ``eval-NAME.json`` (a held-out summary each, with the first held-out
episode's target track, EKF estimate and UAV paths) and ``machine.json`` (the CPU, thread
counts and package versions that made the training and each evaluation:
``provenance.machine``; a run is bit-exact only there). KEY is the SHA-256 of
the resolved system and training configurations, the episodes and the seed, so a spec that
spells the same configuration differently shares the run. Checkpoints stay in
``WORK/KEY/`` (``DEFAULT_WORK``, not committed), where training resumes after an interrupt.
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import json
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from swarm_isac.config import (
    METHODS,
    SystemConfig,
    TrainingConfig,
    build_training_config,
    load_config,
)
from swarm_isac.provenance import machine

DEFAULT_CACHE = Path("docs/results/cache")
DEFAULT_WORK = Path("runs/experiments")
TIMING_COLUMNS = ("steps_per_s", "env_share", "wall_s")
"""metrics.csv columns that measure the machine, not the run: left out of comparisons."""


@dataclass(frozen=True)
class RunSpec:
    """What to run. ``sets``/``hp``: ``key=value`` overrides of the system / training
    configuration; ``evals``: evaluation name -> system overrides on top of ``sets``."""

    method: str
    scenario: str = "paper"
    sets: tuple[str, ...] = ()
    hp: tuple[str, ...] = ()
    episodes: int = 240
    seed: int = 0
    evals: tuple[tuple[str, tuple[str, ...]], ...] = (("heldout", ()),)

    @property
    def trains(self) -> bool:
        """True for a training preset, False for a policy evaluated as it is."""
        return self.method in METHODS

    def system_config(self, extra: tuple[str, ...] = ()) -> SystemConfig:
        return load_config(None, [*self.sets, *extra], scenario=self.scenario)

    def training_config(self) -> TrainingConfig | None:
        return build_training_config(self.method, list(self.hp)) if self.trains else None

    def identity(self) -> dict[str, Any]:
        """The full resolved configuration that the cache key hashes."""
        tcfg = self.training_config()
        return {
            "method": self.method,
            "system": self.system_config().model_dump(mode="json"),
            "training": None if tcfg is None else tcfg.model_dump(mode="json"),
            "episodes": self.episodes if self.trains else 0,
            "seed": self.seed,
        }

    def key(self) -> str:
        text = json.dumps(self.identity(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def label(self) -> str:
        parts = [self.method, self.scenario, *self.sets, *self.hp, f"seed {self.seed}"]
        return " ".join(parts)

    def to_json(self) -> dict[str, Any]:
        return {**dataclasses.asdict(self), "evals": {k: list(v) for k, v in self.evals}}


@dataclass
class RunResult:
    """A finished run as the cache holds it. ``metrics``: metrics.csv rows (empty for a
    policy that does not train); ``evals``: evaluation name -> held-out summary."""

    spec: RunSpec
    key: str
    metrics: list[dict[str, float]] = field(default_factory=list)
    evals: dict[str, dict[str, Any]] = field(default_factory=dict)
    trained: bool = False
    seconds: float = 0.0

    def comparable(self) -> dict[str, Any]:
        """The result without what measures the machine (wall times, throughput)."""
        rows = [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in self.metrics]
        return {"key": self.key, "metrics": rows, "evals": self.evals}


def _eval_path(cache: Path, key: str, name: str) -> Path:
    return cache / key / f"eval-{name}.json"


def _read_metrics(path: Path) -> list[dict[str, float]]:
    with path.open(newline="") as fh:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(fh)]


def load_cached(spec: RunSpec, cache: Path = DEFAULT_CACHE) -> RunResult | None:
    """The cached result of ``spec``, or None when its training or an evaluation is missing."""
    key = spec.key()
    folder = cache / key
    metrics: list[dict[str, float]] = []
    if spec.trains:
        if not (folder / "metrics.csv").is_file():
            return None
        metrics = _read_metrics(folder / "metrics.csv")
        if len(metrics) < spec.episodes:
            return None
    evals = {}
    for name, _ in spec.evals:
        path = _eval_path(cache, key, name)
        if not path.is_file():
            return None
        evals[name] = json.loads(path.read_text())
    return RunResult(spec, key, metrics, evals)


def execute(spec: RunSpec, cache: Path = DEFAULT_CACHE, work: Path = DEFAULT_WORK) -> RunResult:
    """Train (unless cached) and evaluate (what is not cached) ``spec``; returns its result.

    Deterministic: the same spec gives the same metrics and summaries, whichever process or
    machine runs it (one torch thread; every random stream seeded from the spec).
    """
    from swarm_isac.experiments.heldout import evaluate_heldout

    t0 = time.perf_counter()
    key = spec.key()
    folder, scratch = cache / key, work / key
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "spec.json").write_text(
        json.dumps({"spec": spec.to_json(), **spec.identity()}, indent=1, sort_keys=True) + "\n"
    )
    trained = False
    policy = spec.method
    if spec.trains:
        checkpoint = scratch / "checkpoint.pt"
        done = (folder / "metrics.csv").is_file() and len(
            _read_metrics(folder / "metrics.csv")
        ) >= spec.episodes
        missing_evals = any(not _eval_path(cache, key, n).is_file() for n, _ in spec.evals)
        if not done or (missing_evals and not checkpoint.is_file()):
            _train(spec, scratch)
            shutil.copy(scratch / "metrics.csv", folder / "metrics.csv")
            _record_machine(folder, "training")
            trained = True
        policy = str(checkpoint)
    for name, extra in spec.evals:
        path = _eval_path(cache, key, name)
        if not path.is_file():
            summary = evaluate_heldout(
                policy, spec.system_config(extra), label=spec.method, first_episode=True
            )
            path.write_text(json.dumps(summary, sort_keys=True) + "\n")
            _record_machine(folder, f"eval-{name}")
    result = load_cached(spec, cache)
    assert result is not None, f"run {key} left an incomplete cache"
    result.trained, result.seconds = trained, time.perf_counter() - t0
    return result


def _record_machine(folder: Path, what: str) -> None:
    """Note in ``folder/machine.json`` which machine and packages made ``what`` (``training``
    or ``eval-NAME``), keeping the entries of the run's other parts."""
    path = folder / "machine.json"
    made = json.loads(path.read_text()) if path.is_file() else {}
    made[what] = machine()
    path.write_text(json.dumps(made, indent=1, sort_keys=True) + "\n")


def _train(spec: RunSpec, out: Path) -> None:
    from swarm_isac.marl.trainer import isac_curriculum, isac_env, train

    cfg, tcfg = spec.system_config(), spec.training_config()
    resume = (out / "checkpoint.pt").is_file()
    if resume:  # an interrupted run of the same key continues where it stopped
        from swarm_isac.policies.checkpoint import load_checkpoint

        resume = load_checkpoint(out / "checkpoint.pt")["episode"] < spec.episodes
        if not resume:
            return
    out.mkdir(parents=True, exist_ok=True)
    train(
        isac_env(cfg, tcfg),
        tcfg,
        spec.episodes,
        spec.seed,
        out=out,
        resume=resume,
        curriculum=isac_curriculum(cfg, tcfg),
        system_cfg=cfg,
        progress=False,
    )
