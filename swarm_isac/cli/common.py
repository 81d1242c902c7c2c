"""Options shared by several commands."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from typing import Any

from swarm_isac.config import (
    DEFAULT_SCENARIO,
    SystemConfig,
    load_config,
    parse_sets,
    read_config_file,
    scenario_names,
)
from swarm_isac.policies import BASELINES, FALLBACK_RULE, default_policy

POLICY_HELP = (
    "checkpoint file, shipped policy name (a folder under policies/ with manifest.json) "
    f"or baseline ({', '.join(sorted(BASELINES))})"
)
DEFAULT_POLICY_HELP = (
    "default (the rule of every command and of the API): the shipped policy for N trained for "
    "the system's own geometry (target start, BS, UAV starts) with the lowest evaluated "
    "trace(PCRB), evaluated flying the system's vehicles (vehicle_response), among those with "
    "<= 1%% SINR violations that no baseline of that evaluation beats, else the best one "
    f"trained for a family of geometries (any-target), else {FALLBACK_RULE}; the command "
    "says which it picked"
)


def chosen_policy(name: str | None, cfg: SystemConfig) -> str:
    """``name``, or the default policy for ``cfg`` (``DEFAULT_POLICY_HELP``), said on stderr."""
    if name is not None:
        return name
    name = default_policy(cfg)
    print(f"no --policy: {name}, the default for this system (N = {cfg.n_uavs})", file=sys.stderr)
    return name


def add_command(
    sub: argparse._SubParsersAction,
    name: str,
    run: Callable[[argparse.Namespace], int],
    help: str,
    description: str | None = None,
) -> argparse.ArgumentParser:
    """The parser of one (sub)command: ``help`` in its parent's list, ``description`` in its
    own --help, and ``run(args)`` what ``swarm-isac`` calls with the parsed arguments."""
    parser = sub.add_parser(name, help=help, description=description)
    parser.set_defaults(run=run)
    return parser


class UserError(Exception):
    """A problem with the user's input; printed as one line, exit status 2."""


def add_config_options(parser: argparse.ArgumentParser) -> None:
    """--scenario (the preset), --config (a YAML file on top), --set (on top of both), and
    --target (the targets, on top of all three)."""
    parser.add_argument(
        "--scenario",
        metavar="NAME",
        help=f"named preset the configuration starts from: {', '.join(scenario_names())} "
        f"(default: the --config file's scenario key, else {DEFAULT_SCENARIO})",
    )
    parser.add_argument("--config", metavar="FILE", help="YAML system configuration")
    parser.add_argument(
        "--set",
        dest="sets",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override one configuration key (repeatable), e.g. --set n_uavs=4",
    )
    parser.add_argument(
        "--target",
        dest="targets",
        action="append",
        default=[],
        type=target_start,
        metavar="X,Y,Z[,VX,VY,VZ]",
        help="a target to track: its start in the BS frame (m) and velocity (m/s, default 0), "
        "constant; repeat per target (sets the configuration's targets; give their motion "
        "models with --set targets=[...] or a --config file instead)",
    )


def target_start(text: str) -> dict:
    """argparse type: 'x,y,z' or 'x,y,z,vx,vy,vz' -> one ``targets`` entry."""
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) not in (3, 6):
        raise argparse.ArgumentTypeError(
            f"expected X,Y,Z (m) or X,Y,Z,VX,VY,VZ (m, m/s), got {text!r}"
        )
    return {"start_position_m": values[:3], "start_velocity_mps": values[3:] or [0.0] * 3}


def config_from_args(args: argparse.Namespace, sets: list[str] | None = None) -> SystemConfig:
    """The scenario, then --config, then --set and --target (then ``sets``, the command's own
    keys)."""
    targets = [f"targets={json.dumps(args.targets)}"] if args.targets else []
    return load_config(args.config, [*args.sets, *targets, *(sets or [])], args.scenario)


def given_config(args: argparse.Namespace) -> dict[str, Any]:
    """The keys the command line itself sets over its scenario: --config's file, then --set
    and --target (what a mission's own flight defaults give way to)."""
    targets = {"targets": args.targets} if args.targets else {}
    return {**read_config_file(args.config), **parse_sets(args.sets), **targets}


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text}")
    return value


def positive_float(text: str) -> float:
    """argparse type: a number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number > 0, got {text}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be a number > 0, got {text}")
    return value
