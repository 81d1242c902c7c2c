"""The paper's Section V as named experiments: which runs each needs, and what it reports.

Every learned run is the paper-faithful preset (Table CHAPPOParameters, ``config.training``)
on the paper scenario, N = 2 unless the experiment varies it, 240 episodes, seeds 0..K-1,
scored after its last episode under the held-out protocol (20 episodes, seeds
10000..10019, deterministic actions). The model-based baselines, GA and the shipped
res-happo policy are scored under the same protocol. Runs that two experiments share (main's
c-happo is rank's r = 2, lambda-c's lambda_c = 5 and ablation's c-happo) are one cached run.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from swarm_isac.experiments.backends import Report, run_specs
from swarm_isac.experiments.reports import INTERVALS, REPORTS, write_rows
from swarm_isac.experiments.runs import DEFAULT_CACHE, RunSpec, load_cached

EPISODES = 240
HELDOUT = (("heldout", ()),)
BEST_LEARNED = "res-happo-paper-n2"
"""The best learned method of the learning issue, drawn as a reference (shipped policy)."""
RANKS = (1, 2, 3)
LAMBDA_C = (0.5, 5.0, 10.0, 20.0)
ABLATION = ("c-happo", "ncl", "nkr", "nqr", "happo")
UAV_COUNTS = (2, 4, 6, 8)
DEFAULT_RESULTS = Path("docs/results")
MAIN_REFERENCES = ("ga", "random", "hover-mrt", "hover-zf", "approach-zf", BEST_LEARNED)


def trained(
    method: str, seeds: int, sets: tuple[str, ...] = (), hp: tuple[str, ...] = (), evals=HELDOUT
) -> list[RunSpec]:
    """One paper-faithful training run of ``method`` per seed 0..seeds-1."""
    return [
        RunSpec(method, sets=sets, hp=hp, episodes=EPISODES, seed=s, evals=evals)
        for s in range(seeds)
    ]


def reference(policy: str, sets: tuple[str, ...] = (), evals=HELDOUT) -> RunSpec:
    """A policy scored as it is (a baseline, GA, or a shipped policy): no training."""
    return RunSpec(policy, sets=sets, episodes=0, seed=0, evals=evals)


def bs_only(n_uavs: int) -> tuple[str, ...]:
    """System overrides for sensing without UAV fusion: CI weight 1 on the BS, 0 on each UAV."""
    return (f"fusion_weights=[1{', 0' * n_uavs}]",)


def uav_count_evals(n_uavs: int):
    return (("heldout", ()), ("bs-only", bs_only(n_uavs)))


def _rank_specs(seeds: int) -> list[RunSpec]:
    return [s for r in RANKS for s in trained("c-happo", seeds, hp=(f"kronecker_rank={r}",))]


def _lambda_specs(seeds: int) -> list[RunSpec]:
    return [s for lc in LAMBDA_C for s in trained("c-happo", seeds, sets=(f"lambda_c={lc}",))]


def _main_specs(seeds: int) -> list[RunSpec]:
    learned = [s for m in ("c-happo", "happo") for s in trained(m, seeds)]
    return learned + [reference(p) for p in MAIN_REFERENCES]


def _tracking_specs(seeds: int) -> list[RunSpec]:
    return [s for m in ("c-happo", "happo") for s in trained(m, seeds)] + [reference("hover-zf")]


def _trajectory_specs(seeds: int) -> list[RunSpec]:
    return trained("c-happo", seeds) + [reference(BEST_LEARNED)]


ALTERNATIVE_LR = ("lr=3e-4",)
ALTERNATIVE_R_MIN = ("curriculum_r_min=-5000",)
"""At lambda_c = 5 the level-0 returns lie near -4500, below R_min = -800: never advances."""
M0_SCALES = (0.01, 100.0)
SHIPPED_PAPER_METHODS = ("c-happo-n2", "nqr-n2")


def _alternative_specs(seeds: int) -> list[RunSpec]:
    learned = [s for m in ("c-happo", "happo") for s in trained(m, seeds, hp=ALTERNATIVE_LR)]
    learned += trained("c-happo", seeds, hp=ALTERNATIVE_R_MIN)
    m0 = [reference("hover-zf", (f"m0_scale={x}",)) for x in M0_SCALES]
    return learned + m0 + [reference(p) for p in (*SHIPPED_PAPER_METHODS, "hover-zf")]


def _ablation_specs(seeds: int) -> list[RunSpec]:
    return [s for m in ABLATION for s in trained(m, seeds)] + [reference("hover-zf")]


def _uav_count_specs(seeds: int) -> list[RunSpec]:
    out = []
    for n in UAV_COUNTS:
        sets, evals = (f"n_uavs={n}",), uav_count_evals(n)
        out += trained("c-happo", seeds, sets=sets, evals=evals)
        # the paper's no-fusion strategy as a strategy: c-happo trained without UAV fusion
        out += trained("c-happo", seeds, sets=sets + bs_only(n), evals=(("bs-only", ()),))
        out += [reference(p, sets, evals) for p in ("hover-zf", "approach-zf")]
    return out


SMOKE_SETS = ("slots=5",)
SMOKE_HP = ("n_envs=2", "hidden_sizes=[16]", "ppo_epochs=2")
SMOKE_EPISODES = 3
SMOKE_METHODS = ("c-happo", "nqr")


def smoke_spec(method: str, seed: int) -> RunSpec:
    """A run of seconds: 3 episodes of 5 slots, 2 environments, one 16-unit hidden layer."""
    return RunSpec(method, sets=SMOKE_SETS, hp=SMOKE_HP, episodes=SMOKE_EPISODES, seed=seed)


def _smoke_specs(seeds: int) -> list[RunSpec]:
    return [smoke_spec(m, s) for m in SMOKE_METHODS for s in range(seeds)]


@dataclass(frozen=True)
class Experiment:
    """A named experiment (``figure``: the paper's figure it redraws, empty for none):
    ``specs(seeds)`` lists its runs (``reports.REPORTS[name]`` turns
    their results into its data, figure and summary). ``paper``: False for a check that is
    no result (``smoke``), which ``all`` leaves out."""

    name: str
    figure: str
    description: str
    default_seeds: int
    specs: Callable[[int], list[RunSpec]]
    paper: bool = True


EXPERIMENTS: dict[str, Experiment] = {
    e.name: e
    for e in (
        Experiment(
            "rank",
            "Fig. KRCurve",
            "reward curves of C-HAPPO for Kronecker rank r = 1, 2, 3",
            3,
            _rank_specs,
        ),
        Experiment(
            "lambda-c",
            "Figs. RewardCurve_lambda, ViolationCurve_lambda",
            "reward and violation rate of C-HAPPO for lambda_c in {0.5, 5, 10, 20}",
            3,
            _lambda_specs,
        ),
        Experiment(
            "main",
            "Figs. RewardCurve, PCRBCurve",
            "reward and trace(PCRB) of C-HAPPO, HAPPO, GA and RANDOM; hover-mrt, hover-zf, "
            f"approach-zf and {BEST_LEARNED} as references",
            10,
            _main_specs,
        ),
        Experiment(
            "tracking",
            "Fig. 2DTargetFlightCurve",
            "predicted against true target x, y, z (first held-out episode), C-HAPPO and HAPPO",
            3,
            _tracking_specs,
        ),
        Experiment(
            "trajectories",
            "Fig. 3DFlightCurve",
            f"3-D flight paths of the UAVs and the target, C-HAPPO and {BEST_LEARNED}",
            3,
            _trajectory_specs,
        ),
        Experiment(
            "ablation",
            "Figs. AblationRewardCurve, AblationPCRBCurve",
            "C-HAPPO, NCL, NKR, NQR and HAPPO over 240 episodes",
            10,
            _ablation_specs,
        ),
        Experiment(
            "uav-count",
            "Fig. SensingFuseCurve",
            "trace(PCRB) with and without UAV sensing fusion, N = 2, 4, 6, 8",
            3,
            _uav_count_specs,
        ),
        Experiment(
            "alternatives",
            "",
            "the settings behind the differences from the paper: C-HAPPO and HAPPO at "
            "lr 3e-4, C-HAPPO with R_min = -5000, hover-zf at M_0 = 0.01 I and 100 I, the "
            "shipped 720-episode c-happo-n2 and nqr-n2",
            3,
            _alternative_specs,
        ),
        Experiment(
            "smoke",
            "",
            "not a result: a sweep of seconds (c-happo and nqr, 3 episodes of 5 slots, a "
            "16-unit network) that checks a backend or a Ray cluster before a real sweep",
            2,
            _smoke_specs,
            paper=False,
        ),
    )
}
PAPER_EXPERIMENTS = tuple(e.name for e in EXPERIMENTS.values() if e.paper)
"""What ``all`` runs."""


def run_experiment(
    name: str,
    seeds: int | None = None,
    out_root: Path = DEFAULT_RESULTS,
    report: Report | None = None,
    cached_only: bool = False,
    **backend,
) -> Path:
    """Run (what the cache lacks of) experiment ``name`` with ``seeds`` seeds per
    configuration (default: the experiment's), then write OUT_ROOT/NAME/ (data CSV, figure
    PNG, summary.md, runs.csv: each run's cache key and held-out scores). ``cached_only``:
    train nothing, report the cached runs, and name the missing ones in summary.md.
    ``backend``: ``backends.run_specs``' jobs, backend, cache, work, ray_address. Returns
    the folder."""
    experiment = EXPERIMENTS[name]
    k = experiment.default_seeds if seeds is None else seeds
    specs = experiment.specs(k)
    missing: list[RunSpec] = []
    if cached_only:
        cache = backend.get("cache", DEFAULT_CACHE)
        found = [(s, load_cached(s, cache)) for s in specs]
        results = [r for _, r in found if r is not None]
        missing = [s for s, r in found if r is None]
    else:
        results = run_specs(specs, report=report, **backend)
    out = out_root / name
    out.mkdir(parents=True, exist_ok=True)
    body = REPORTS[name](results, out)
    trained = [r for r in results if r.spec.trains]
    train_s = sum(r.metrics[-1]["wall_s"] for r in trained)
    runs = [
        {
            "key": r.key,
            "method": r.spec.method,
            "scenario": r.spec.scenario,
            "sets": " ".join(r.spec.sets),
            "hp": " ".join(r.spec.hp),
            "seed": r.spec.seed,
            "episodes": r.spec.episodes if r.spec.trains else 0,
            **{
                f"{e}_{m}": r.evals[e][m]
                for e, _ in r.spec.evals
                for m in ("mean_pcrb_trace", "violation_rate", "mean_return")
            },
        }
        for r in results
    ]
    write_rows(out / "runs.csv", runs)
    regenerate = (
        f" Regenerate: `swarm-isac experiment {name} --seeds {k}` (cached runs are read from "
        f"`{backend.get('cache', DEFAULT_CACHE)}`, the rest trained)."
    )
    if not experiment.paper:
        protocol = regenerate + f" Seeds 0..{k - 1}; scored on the held-out protocol."
    else:
        protocol = (
            (
                f"The paper's {experiment.figure}."
                if experiment.figure
                else "Beyond the paper's figures: the settings behind docs/REPRODUCTION.md, "
                "'Why the numbers differ'."
            )
            + regenerate
            + " Paper-faithful presets (Table CHAPPOParameters), paper scenario, "
            f"{EPISODES} training episodes per run, seeds 0..{k - 1}; scored on the held-out "
            "protocol (20 episodes, seeds 10000..10019, deterministic actions, last "
            "checkpoint). Curves: mean over seeds of a trailing 10-episode mean, 95 % "
            "Student-t band over seeds. " + INTERVALS
        )
    header = [
        f"# Experiment `{name}`: {experiment.description}",
        "",
        protocol.strip(),
        "",
        f"{len(results)} runs ({len(trained)} trained; their training wall time adds up to "
        f"{train_s / 60:.1f} min, measured with two runs sharing the 2 cores).",
        "",
    ]
    if missing:
        header += [
            f"Reported from the cache alone (`--cached-only`): {len(missing)} of its "
            f"{len(specs)} runs are not cached yet and are left out: "
            + "; ".join(s.label() for s in missing)
            + ".",
            "",
        ]
    header.append("")
    (out / "summary.md").write_text("\n".join(header) + body + "\n")
    return out
