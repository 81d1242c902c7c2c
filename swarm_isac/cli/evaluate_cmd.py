"""``swarm-isac evaluate``: score a learned or baseline policy, as ``simulate`` does."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import yaml

from swarm_isac.cli.common import (
    DEFAULT_POLICY_HELP,
    POLICY_HELP,
    add_command,
    chosen_policy,
    config_from_args,
)
from swarm_isac.cli.simulate_cmd import add_rollout_options, run_and_report
from swarm_isac.config import build_config, parse_sets
from swarm_isac.policies import BASELINES, load, resolve_learned
from swarm_isac.policies.shipped import geometry

# what a policy's networks are sized for, and where its UAVs start
OWN_KEYS = ("n_uavs", "mx", "my", "uav_start_positions_m")


def register(sub: argparse._SubParsersAction) -> None:
    parser = add_command(
        sub,
        "evaluate",
        run,
        help="evaluate a checkpoint, shipped policy or baseline for K episodes",
        description="Run K episodes with deterministic actions (the Gaussian mean of each "
        "learned actor) and write what simulate writes: OUT/slots.csv, OUT/summary.json "
        "(mean trace(PCRB) with a 95% CI, violation rate, mean return) and the plots. "
        "A learned policy acts in the system it was trained for unless --scenario or "
        "--config is given; --set overrides either. Under another --scenario or --config it "
        "keeps its own N, array and UAV starts unless these are set. It says which geometry "
        "it was trained for. On a family (--scenario any-target) the summary adds the spread "
        "over geometries, the worst decile of trace(PCRB) and the per-episode violations.",
    )
    parser.add_argument("--policy", help=f"{POLICY_HELP}; {DEFAULT_POLICY_HELP}")
    add_rollout_options(parser, "evaluate-NAME")


def _file_keys(path: Path | None) -> set[str]:
    """The keys a --config file sets (none if it cannot be read: load_config says why)."""
    try:
        data = yaml.safe_load(path.read_text()) if path is not None else None
    except (OSError, yaml.YAMLError):
        return set()
    return set(data) if isinstance(data, dict) else set()


def run(args: argparse.Namespace) -> int:
    if args.policy is None:  # the default for the system evaluated, then as if named
        args.policy = chosen_policy(None, config_from_args(args))
    learned = None if args.policy in BASELINES else resolve_learned(args.policy)
    extra = {}
    if learned is None:
        cfg = config_from_args(args)
    else:
        from swarm_isac.policies.learned import trained_config

        trained = trained_config(learned)
        if args.config is None and args.scenario is None and not args.targets:
            cfg = build_config(trained.model_dump(), parse_sets(args.sets))
        else:  # another system, flown by the policy's own UAVs and array unless told
            given = set(parse_sets(args.sets)) | _file_keys(args.config)
            adopt = {k: getattr(trained, k) for k in OWN_KEYS if k not in given}
            cfg = build_config(config_from_args(args).model_dump(), adopt)
        print(
            f"{args.policy} was trained for {geometry(trained)['description']}, N = "
            f"{trained.n_uavs}; evaluating on {geometry(cfg)['description']}, N = {cfg.n_uavs}",
            file=sys.stderr,
        )
        extra["trained_geometry"] = geometry(trained)
    policy = load(args.policy, cfg, args.seed)
    label = Path(args.policy).stem if learned is not None and learned.is_file() else args.policy
    out = args.out or Path("runs") / f"evaluate-{Path(label).name}"
    return run_and_report(policy, args.policy, cfg, args, out, extra)
