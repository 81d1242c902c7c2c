"""``swarm-isac evaluate``: score a learned or baseline policy, as ``simulate`` does."""

from __future__ import annotations

import argparse
from pathlib import Path

from swarm_isac.cli.common import POLICY_HELP, add_command, config_from_args
from swarm_isac.cli.simulate_cmd import add_rollout_options, run_and_report
from swarm_isac.config import build_config, parse_sets
from swarm_isac.policies import BASELINES, load, resolve_learned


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
        "--config is given; --set overrides either.",
    )
    parser.add_argument(
        "--policy",
        required=True,
        help=POLICY_HELP,
    )
    add_rollout_options(parser, "evaluate-NAME")


def run(args: argparse.Namespace) -> int:
    learned = None if args.policy in BASELINES else resolve_learned(args.policy)
    if learned is not None and args.config is None and args.scenario is None:
        from swarm_isac.policies.learned import trained_config

        cfg = build_config(trained_config(learned).model_dump(), parse_sets(args.sets))
    else:
        cfg = config_from_args(args)
    policy = load(args.policy, cfg, args.seed)
    label = Path(args.policy).stem if learned is not None and learned.is_file() else args.policy
    out = args.out or Path("runs") / f"evaluate-{Path(label).name}"
    return run_and_report(policy, args.policy, cfg, args, out)
