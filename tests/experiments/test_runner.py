"""The experiment runner: cache keys, cached runs train nothing, local and Ray backends agree,
every experiment's report runs on synthetic results, and the CLI's errors."""

from __future__ import annotations

import csv
import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest

from swarm_isac.cli import main
from swarm_isac.experiments import backends, runs
from swarm_isac.experiments.backends import run_specs
from swarm_isac.experiments.paper import EXPERIMENTS, PAPER_EXPERIMENTS, smoke_spec
from swarm_isac.experiments.reports import (
    convergence_episode,
    median_interval,
    order_holds,
    ordering_table,
    seed_mean_interval,
    trailing_mean,
)
from swarm_isac.experiments.runs import RunSpec, load_cached
from tests.markers import CPU_BOUND
from tests.perturbation import train_seed


def tiny(seed: int, method: str = "c-happo") -> RunSpec:
    """A quick training (the smoke experiment's: 3 episodes of 5 slots, a tiny network)."""
    return smoke_spec(method, train_seed(seed))


def test_key_hashes_the_resolved_configuration():
    base = RunSpec("c-happo")
    assert RunSpec("c-happo", hp=("kronecker_rank=2",)).key() == base.key()  # the default
    assert RunSpec("c-happo", sets=("lambda_c=5",)).key() == base.key()
    assert RunSpec("c-happo", hp=("kronecker_rank=3",)).key() != base.key()
    assert RunSpec("c-happo", seed=1).key() != base.key()
    assert RunSpec("c-happo", episodes=241).key() != base.key()
    assert RunSpec("nqr").key() != base.key()


@CPU_BOUND  # trains (the rest of this module is light, and runs on any worker)
def test_runner_trains_nothing_that_is_cached(tmp_path, monkeypatch):
    cache, work = tmp_path / "cache", tmp_path / "work"
    trainings = []
    real_train = runs._train

    def counting(spec, out):
        trainings.append(spec.seed)
        real_train(spec, out)

    monkeypatch.setattr(runs, "_train", counting)
    s0, s1 = train_seed(0), train_seed(1)
    first = run_specs([tiny(0), tiny(0)], cache=cache, work=work)  # one key, trained once
    assert trainings == [s0]
    assert len(first[0].metrics) == 3 and first[0].trained
    assert (cache / first[0].key / "metrics.csv").is_file()
    made = json.loads((cache / first[0].key / "machine.json").read_text())
    assert set(made) == {"training", "eval-heldout"}  # which machine made each part
    assert made["training"]["cpu"] and made["training"]["packages"]["numpy"] == np.__version__
    again = run_specs([tiny(0), tiny(1)], cache=cache, work=work)
    assert trainings == [s0, s1]  # only the new seed
    assert not again[0].trained and again[0].comparable() == first[0].comparable()
    # a missing evaluation is added from the kept checkpoint, without training again
    (cache / first[0].key / "eval-heldout.json").unlink()
    assert load_cached(tiny(0), cache) is None
    redone = run_specs([tiny(0)], cache=cache, work=work)[0]
    assert trainings == [s0, s1] and redone.comparable() == first[0].comparable()
    # two specs of one key are one run, evaluated as both ask
    fused = dataclasses.replace(tiny(0), evals=(("bs-only", ("fusion_weights=[1, 0, 0]",)),))
    both = run_specs([tiny(0), fused], cache=cache, work=work)
    assert trainings == [s0, s1] and set(both[1].evals) == {"heldout", "bs-only"}
    assert (
        both[1].evals["bs-only"]["mean_pcrb_trace"] != both[1].evals["heldout"]["mean_pcrb_trace"]
    )


@CPU_BOUND
def test_local_pool_and_ray_give_identical_results(tmp_path):
    pytest.importorskip("ray", reason="ray is a dev dependency: pip install -e '.[dev]'")
    specs = [tiny(0), tiny(1, "nqr")]
    local = run_specs(specs, jobs=2, cache=tmp_path / "a", work=tmp_path / "wa")
    remote = run_specs(specs, jobs=2, backend="ray", cache=tmp_path / "b", work=tmp_path / "wb")
    assert all(r.trained for r in local + remote)
    assert [r.comparable() for r in local] == [r.comparable() for r in remote]
    assert local[0].comparable() != local[1].comparable()
    for r in local:  # the cached files agree too, byte for byte
        for name in ("eval-heldout.json", "spec.json"):
            a = (tmp_path / "a" / r.key / name).read_bytes()
            assert a == (tmp_path / "b" / r.key / name).read_bytes()


def _synthetic(spec: RunSpec, cache, rng: np.random.Generator) -> None:
    """Cache files for ``spec`` as a finished run would leave them, with random values."""
    folder = cache / spec.key()
    folder.mkdir(parents=True)
    n = spec.system_config().n_uavs
    if spec.trains:
        with (folder / "metrics.csv").open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["episode", "level", "return", "pcrb_trace", "violation_rate", "wall_s"])
            for ep in range(1, spec.episodes + 1):
                w.writerow([ep, 0, -rng.uniform(10, 100), rng.uniform(0.1, 5), rng.random(), ep])
    t = 6
    for name, _ in spec.evals:
        trace = float(rng.uniform(0.1, 5))
        summary = {
            "mean_pcrb_trace": trace,
            "mean_pcrb_trace_ci95": [0.9 * trace, 1.1 * trace],
            "violation_rate": float(rng.random()),
            "mean_return": -float(rng.uniform(10, 100)),
            "first_episode": {
                "truth": rng.normal(size=(t + 1, 6)).tolist(),
                "estimate": rng.normal(size=(t + 1, 6)).tolist(),
                "uav_positions": rng.normal(size=(t + 1, n, 3)).tolist(),
                "pcrb_trace": rng.uniform(size=t).tolist(),
            },
        }
        (folder / f"eval-{name}.json").write_text(json.dumps(summary))


def test_every_experiment_reports_from_a_synthetic_cache(tmp_path, monkeypatch, capsys):
    cache, out = tmp_path / "cache", tmp_path / "results"
    rng = np.random.default_rng(0)
    merged: dict[str, RunSpec] = {}  # a run that two experiments share has both's evals
    for experiment in EXPERIMENTS.values():  # smoke's runs too: it is not in all
        for spec in experiment.specs(2):
            evals = dict(merged.get(spec.key(), spec).evals) | dict(spec.evals)
            merged[spec.key()] = dataclasses.replace(spec, evals=tuple(evals.items()))
    for spec in merged.values():
        _synthetic(spec, cache, rng)

    def no_training(*args):
        raise AssertionError("a cached run was run again")

    monkeypatch.setattr(backends, "execute", no_training)
    argv = ["experiment", "all", "--seeds", "2", "--cache", str(cache), "--out", str(out)]
    assert main([*argv, "--work", str(tmp_path / "work"), "--no-progress"]) == 0
    assert not (out / "smoke").exists()
    for name in PAPER_EXPERIMENTS:
        folder = out / name
        summary = (folder / "summary.md").read_text()
        assert summary.startswith(f"# Experiment `{name}`")
        pngs, csvs = list(folder.glob("*.png")), list(folder.glob("*.csv"))
        assert pngs and all(p.stat().st_size > 10_000 for p in pngs), name
        assert len(csvs) >= 2, name  # its data and runs.csv
        with (folder / "runs.csv").open() as fh:
            keys = {row["key"] for row in csv.DictReader(fh)}
        assert keys == {s.key() for s in EXPERIMENTS[name].specs(2)}
    assert "c-happo" in (out / "main" / "summary.md").read_text()
    assert "no UAV fusion" in (out / "uav-count" / "summary.md").read_text()
    assert "wrote" in capsys.readouterr().out
    # a sweep under way: --cached-only reports what is there and names what is not
    gone = EXPERIMENTS["main"].specs(2)[1]
    for path in (cache / gone.key()).iterdir():
        path.unlink()
    argv = ["experiment", "main", "--seeds", "2", "--cache", str(cache), "--out", str(out)]
    assert main([*argv, "--cached-only", "--no-progress"]) == 0
    summary = (out / "main" / "summary.md").read_text()
    assert f"1 of its {len(EXPERIMENTS['main'].specs(2))} runs are not cached" in summary
    assert gone.label() in summary


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["bogus"], "experiment: unknown name 'bogus'"),
        (["main", "--seeds", "0"], "--seeds: must be an integer >= 1, got '0'"),
        (["main", "--seeds", "two"], "--seeds: must be an integer >= 1, got 'two'"),
        (["main", "--jobs", "-1"], "--jobs: must be an integer >= 1, got '-1'"),
    ],
)
def test_bad_names_and_counts_exit_2_with_one_line(args, message):
    proc = subprocess.run(
        [sys.executable, "-m", "swarm_isac", "experiment", *args],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2 and proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"swarm-isac: error: {message}")


def test_curve_helpers():
    np.testing.assert_allclose(trailing_mean(np.array([1.0, 3, 5, 7]), 2), [1, 2, 4, 6])
    curve = np.concatenate([np.linspace(-100, -10, 30), np.full(40, -10.0)])
    assert convergence_episode(curve) == 30  # -13.1 at index 28 is the last one below -11
    assert convergence_episode(np.full(50, -5.0)) == 1
    crash = np.concatenate([np.full(60, -10.0), np.full(20, -1000.0)])
    assert convergence_episode(crash) is None  # settles only inside the final 20
    spikes = np.concatenate([np.full(50, -10.0), [-50.0], np.full(30, -10.0)])
    assert convergence_episode(spikes) == 52


def test_seed_statistics_treat_seeds_as_the_unit():
    ten = np.arange(1.0, 11.0)
    assert median_interval(ten) == (2.0, 9.0, pytest.approx(1 - 2 * 11 / 1024))  # x(2), x(9)
    assert median_interval(ten[:5]) == (1.0, 5.0, pytest.approx(1 - 2 / 32))  # below 95 %
    lo, hi = seed_mean_interval(ten)
    assert 1.0 < lo < ten.mean() < hi < 10.0
    assert seed_mean_interval(np.full(3, 2.0)) == (2.0, 2.0)
    p, kept = order_holds(ten[:5], ten[5:] + 100)  # every seed of a below every seed of b
    assert p == pytest.approx(1 / 252) and kept == 1.0  # 1 / C(10, 5)
    p, kept = order_holds(ten, ten)
    assert p > 0.4 and 0.4 < kept < 0.6
    # one diverging seed of eight does not upset a rank test and the medians
    a = np.array([1.0, 2, 3, 900, 4, 5, 6, 7])
    heavy = {"a": a, "b": np.array([30.0, 20, 40, 10, 50, 60, 70, 80])}
    table = ordering_table(heavy, [("a", "b"), ("b", "a")])
    assert "| a < b | 4.5 vs 45 | 0.00521 | 0.99 | holds |" in table
    assert "| b < a | 45 vs 4.5 | 0.997 | 0.01 | the reverse holds |" in table
    few = ordering_table({"a": a[:5], "b": heavy["b"][:5]}, [("a", "b")])
    assert "unsettled" in few  # the same seeds, five of each
