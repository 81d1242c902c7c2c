"""``swarm-isac``: one entry point, one module per command (``register`` adds its parser).

Errors a user can fix (bad configuration, bad input files, unknown policies) print one line
``swarm-isac: error: ...`` and exit 2; no stack traces.
"""

from __future__ import annotations

import argparse
import signal
import sys
from collections.abc import Sequence

from swarm_isac.cli import (
    config_cmd,
    evaluate_cmd,
    experiment_cmd,
    mission_cmd,
    replay_cmd,
    serve_cmd,
    sim_cmd,
    simulate_cmd,
    trackers_cmd,
    train_cmd,
)
from swarm_isac.cli.common import UserError
from swarm_isac.config import ConfigError

COMMANDS = [
    config_cmd,
    simulate_cmd,
    replay_cmd,
    train_cmd,
    evaluate_cmd,
    experiment_cmd,
    trackers_cmd,
    sim_cmd,
    mission_cmd,
    serve_cmd,
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="swarm-isac",
        description=(
            "Multi-UAV cooperative ISAC: the C-HAPPO paper's model (BS beamforming, UAV "
            "sensing, CI fusion, EKF/PCRB tracking), its baselines and tools."
        ),
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in COMMANDS:
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    # SIGTERM (docker stop, systemd, kill) stops a command the way Ctrl-C does: missions
    # abort and bring the vehicles home, swarms stop their vehicles, training checkpoints.
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    try:
        return int(args.run(args) or 0)
    except (ConfigError, UserError, ValueError) as err:
        print(f"swarm-isac: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("swarm-isac: interrupted", file=sys.stderr)
        return 130
