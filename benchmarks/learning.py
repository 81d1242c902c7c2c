"""The learning benchmark: learned policies against every model-based baseline under the
held-out protocol (``swarm_isac.experiments.heldout``: 20 episodes, one per seed 10000..10019),
and shipping a checkpoint with that evaluation in its manifest.

    python benchmarks/learning.py --scenario far-target --n-uavs 2 \\
        --learned runs/learn/res-happo-far-target-n2-s0/checkpoint.pt \\
        [--ship res-happo-far-target-n2 --command "swarm-isac train ..."] [--json out.json]
    python benchmarks/learning.py --scenario paper --n-uavs 2 --learned nqr-n2 --reevaluate
    python benchmarks/learning.py --scenario intruders --n-uavs 4 --set objective=gospa \
        --baselines search-zf mpc-zf approach-zf hover-zf --learned RUN/best.pt
    python benchmarks/learning.py --geometries --n-uavs 2 \
        --learned runs/any/res-approach-n2/best.pt [--ship res-happo-any-target-n2 ...] \
        [--baselines-json docs/results/learning/geometries-n2.json]

With ``--geometries`` every policy plays the held-out geometries of
``swarm_isac.experiments.geometries`` (the any-target family's 20 held-out draws, the two
presets, and fixed geometries off the axis, behind, far out and overhead), the table has
one column per geometry, and each learned policy is judged against the yardstick there (the
better of approach-zf and mpc-zf that keeps violations <= 1 %): its ratio per geometry and
their geometric mean. Baseline summaries can be read back from an earlier ``--json``.

Prints a table (mean trace(PCRB) with its 95 % CI, violation rate, mean return) and, for
each learned policy, its ratio to the best baseline that keeps violations <= 1 %. Numbers
depend only on the seeds, not on the machine; the GA is the slow one (about 1.5 s per
episode at N = 2).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from swarm_isac.config import load_config
from swarm_isac.experiments.geometries import GEOMETRIES, evaluate_geometries, judge
from swarm_isac.experiments.heldout import (
    BASELINE_NAMES,
    HELDOUT_SEEDS,
    evaluate_heldout,
    training_overlap,
)
from swarm_isac.mission.spec import flight_defaults
from swarm_isac.policies.checkpoint import load_checkpoint
from swarm_isac.policies.learned import export_policy
from swarm_isac.policies.shipped import MAX_VIOLATION_RATE
from swarm_isac.vehicles import RESPONSE_NAMES

GEOMETRY_BASELINES = ("hover-zf", "approach-zf", "mpc-zf")  # GA: --baselines, minutes a geometry
REPO = Path(__file__).resolve().parents[1]


def row(name: str, s: dict) -> str:
    lo, hi = s["mean_pcrb_trace_ci95"]
    return (
        f"| {name} | {s['mean_pcrb_trace']:.4g} [{lo:.4g}, {hi:.4g}] | "
        f"{s['violation_rate']:.2%} | {s['mean_return']:.4g} |"
    )


def best_baseline(baselines: dict[str, dict]) -> tuple[str, dict]:
    """The baseline with the lowest mean trace among those with <= 1 % violations."""
    ok = {k: v for k, v in baselines.items() if v["violation_rate"] <= MAX_VIOLATION_RATE}
    name = min(ok, key=lambda k: ok[k]["mean_pcrb_trace"])
    return name, ok[name]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default="paper", help="named scenario (paper)")
    parser.add_argument("--n-uavs", type=int, default=2, help="N (2)")
    parser.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE",
        help="a config key on the scenario, repeatable (a learned policy is evaluated in the "
        "system it was trained in: e.g. --set objective=gospa)",
    )  # fmt: skip
    parser.add_argument("--learned", nargs="*", default=[], help="checkpoints or shipped names")
    parser.add_argument(
        "--baselines",
        nargs="*",
        help=f"default: {' '.join(BASELINE_NAMES)}; with --geometries "
        f"{' '.join(GEOMETRY_BASELINES)}",
    )
    parser.add_argument("--ship", help="export the (single) --learned checkpoint as policies/NAME")
    parser.add_argument("--command", help="the training command, recorded in the manifest")
    parser.add_argument(
        "--reevaluate",
        action="store_true",
        help="rewrite the (single, shipped) --learned policy's manifest evaluation under this "
        "protocol; the earlier one is kept as earlier_evaluation",
    )
    parser.add_argument(
        "--add-baselines",
        action="store_true",
        help="evaluate only --baselines and add them to the (single, shipped) --learned "
        "policy's manifest evaluation, under its protocol; the rest of it is kept",
    )
    parser.add_argument("--json", type=Path, help="write all summaries here")
    parser.add_argument(
        "--flight", choices=[r for r in RESPONSE_NAMES if r != "ideal"],
        help="play in a mission's system: these vehicles (vehicle_response), lead targets and "
        "the 20 m standoff; with --reevaluate the evaluation goes to the manifest's "
        "flight_evaluations[RESPONSE] (what best_shipped judges a mission's default by), the "
        "rest of it kept",
    )  # fmt: skip
    parser.add_argument(
        "--geometries",
        action="store_true",
        help="play the held-out geometries (the any-target family's draws, the presets and "
        "fixed geometries of experiments.geometries) instead of --scenario alone",
    )
    parser.add_argument(
        "--baselines-json", type=Path, help="--geometries: baseline summaries of an earlier --json"
    )
    args = parser.parse_args()
    if (args.ship or args.reevaluate or args.add_baselines) and len(args.learned) != 1:
        parser.error("--ship, --reevaluate and --add-baselines need exactly one --learned policy")
    if args.ship:  # its evaluation is in the vehicles it was trained with
        trained = load_checkpoint(Path(args.learned[0]))["system_config"]
        if trained.get("vehicle_response", "ideal") != (args.flight or "ideal"):
            parser.error(
                f"--ship: the checkpoint was trained with vehicle_response "
                f"{trained.get('vehicle_response', 'ideal')!r}; evaluate it there (--flight)"
            )
    if args.add_baselines:
        return add_baselines(args)
    if args.geometries:
        args.baselines = GEOMETRY_BASELINES if args.baselines is None else args.baselines
        return geometry_benchmark(args, parser)
    args.baselines = BASELINE_NAMES if args.baselines is None else args.baselines
    flight = flight_defaults("mavlink") | {"vehicle_response": args.flight} if args.flight else {}
    scenario_sets = [*(f"{k}={v}" for k, v in flight.items()), *args.set]
    cfg = load_config(None, [f"n_uavs={args.n_uavs}", *scenario_sets], scenario=args.scenario)

    baselines = {}
    for name in args.baselines:
        baselines[name] = evaluate_heldout(name, cfg)
        print(row(name, baselines[name]), file=sys.stderr, flush=True)
    learned = {name: evaluate_heldout(name, cfg) for name in args.learned}

    print(f"\n{args.scenario}, N = {args.n_uavs}, seeds {HELDOUT_SEEDS[0]}..{HELDOUT_SEEDS[-1]}")
    print("| policy | mean trace(PCRB) [95 % CI] | violations | mean return |")
    print("|---|---|---|---|")
    for name, s in {**baselines, **learned}.items():
        print(row(name, s))
    ref_name, ref = best_baseline(baselines)
    for name, s in learned.items():
        ratio = s["mean_pcrb_trace"] / ref["mean_pcrb_trace"]
        print(f"{name}: {ratio:.3f}x the best baseline with <= 1 % violations ({ref_name})")

    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"baselines": baselines, "learned": learned}, indent=2))
    evaluation = {
        "protocol": f"swarm_isac.experiments.heldout: one episode per seed "
        f"{HELDOUT_SEEDS[0]}..{HELDOUT_SEEDS[-1]} (disjoint from the training seeds), "
        f"scenario {args.scenario}, N = {args.n_uavs}"
        + "".join(f", {k} {v}" for k, v in flight.items())
        + "".join(f", {kv.replace('=', ' ', 1)}" for kv in args.set)
        + "; python benchmarks/learning.py",
        "policy": {**learned[args.learned[0]], "policy": args.ship or args.learned[0]}
        if args.learned
        else None,
        "baselines": baselines,
        **({"sets": scenario_sets} if scenario_sets else {}),  # the keys set on the scenario
    }
    if args.reevaluate:
        path = REPO / "policies" / args.learned[0] / "manifest.json"
        manifest = json.loads(path.read_text())
        if args.flight:
            manifest.setdefault("flight_evaluations", {})[args.flight] = evaluation
        else:
            manifest.setdefault("earlier_evaluation", manifest["evaluation"])
            manifest.update(scenario=args.scenario, n_uavs=args.n_uavs, evaluation=evaluation)
        path.write_text(json.dumps(manifest, indent=2) + "\n")
        print(f"re-evaluated {path}")
    if args.ship:
        ship(args, parser, evaluation)
    return 0


def add_baselines(args: argparse.Namespace) -> int:
    """Add the --baselines to a shipped policy's manifest, in its own scenario, N and
    evaluation ``sets``."""
    path = REPO / "policies" / args.learned[0] / "manifest.json"
    manifest = json.loads(path.read_text())
    evaluation = manifest["evaluation"]
    sets = [f"n_uavs={manifest['n_uavs']}", *evaluation.get("sets", [])]
    cfg = load_config(None, sets, scenario=manifest["scenario"])
    seeds = evaluation["policy"]["seed"]
    for name in args.baselines or ():
        evaluation["baselines"][name] = evaluate_heldout(name, cfg, seeds)
        print(row(name, evaluation["baselines"][name]))
    path.write_text(json.dumps(manifest, indent=2) + "\n")
    print(f"added {', '.join(args.baselines or ())} to {path}")
    return 0


def ship(args: argparse.Namespace, parser: argparse.ArgumentParser, evaluation: dict) -> None:
    """Export the single --learned checkpoint as policies/NAME with ``evaluation``."""
    checkpoint = Path(args.learned[0])
    data = load_checkpoint(checkpoint)
    # best.pt: the run's own checkpoint.pt beside it knows the whole run
    last = checkpoint.parent / "checkpoint.pt"
    run = load_checkpoint(last) if last.is_file() else data
    overlap = training_overlap(run["seed"], run["episode"])
    if overlap:
        parser.error(f"held-out seeds {sorted(overlap)} were trained on")
    extra = {
        "command": args.command,
        "training_wall_s": run["metrics"][-1]["wall_s"],
        "training_episodes": run["episode"],
        "selected_episode": data["episode"],
        "training_seeds": f"episode k of seed {run['seed']}: episode_seed({run['seed']}, k)"
        f", k < {run['episode']}, one batch of n_envs environments each",
    }
    folder = export_policy(checkpoint, REPO / "policies" / args.ship, evaluation, extra)
    print(f"shipped {folder}")


def cell(s: dict) -> str:
    return f"{s['mean_pcrb_trace']:.4g} ({s['violation_rate']:.2%})"


def geometry_benchmark(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Every policy over the held-out geometries; the learned ones judged on the yardstick."""
    names, n = list(GEOMETRIES), args.n_uavs

    def progress(policy: str) -> object:
        return lambda geo, s: print(f"{policy} {geo}: {cell(s)}", file=sys.stderr, flush=True)

    earlier = json.loads(args.baselines_json.read_text()) if args.baselines_json else {}
    baselines = {  # policy -> geometry -> summary
        name: earlier.get("baselines", {}).get(name)
        or evaluate_geometries(name, n, names, on_done=progress(name))
        for name in args.baselines
    }
    learned = {
        name: evaluate_geometries(name, n, names, on_done=progress(name)) for name in args.learned
    }
    by_geometry = {geo: {b: baselines[b][geo] for b in baselines} for geo in names}
    verdicts = {name: judge(learned[name], by_geometry) for name in learned}

    print(f"\nheld-out geometries, N = {n}, seeds {HELDOUT_SEEDS[0]}..{HELDOUT_SEEDS[-1]}: "
          "mean trace(PCRB) (violations)")  # fmt: skip
    print("| policy | " + " | ".join(names) + " |")
    print("|---|" + "---|" * len(names))
    for name, per_geo in {**baselines, **learned}.items():
        print(f"| {name} | " + " | ".join(cell(per_geo[g]) for g in names) + " |")
    for name, verdict in verdicts.items():
        ratios = ", ".join(
            f"{g} {r['ratio']:.3f} ({r['yardstick']})" for g, r in verdict["per_geometry"].items()
        )
        print(f"{name}: x the yardstick: {ratios}; geometric mean {verdict['geometric_mean']:.3f}")

    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        payload = {"baselines": baselines, "learned": learned, "judgement": verdicts}
        args.json.write_text(json.dumps(payload, indent=2) + "\n")
    if args.ship:
        policy = args.learned[0]
        evaluation = {
            "protocol": f"swarm_isac.experiments.geometries: one episode per seed "
            f"{HELDOUT_SEEDS[0]}..{HELDOUT_SEEDS[-1]} (disjoint from the training seeds) in each "
            f"held-out geometry, N = {n}; policy and baselines: the any-target family's "
            "draws; python benchmarks/learning.py --geometries",
            "policy": {**learned[policy]["family"], "policy": args.ship},
            "baselines": by_geometry["family"],
            "geometries": {
                geo: {"policy": learned[policy][geo], "baselines": by_geometry[geo]}
                for geo in names
            },
            "judgement": verdicts[policy],
        }
        ship(args, parser, evaluation)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
