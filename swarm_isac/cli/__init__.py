"""``swarm-isac``: one entry point, one module per command (``register`` adds its parser).

Errors a user can fix (bad configuration, bad input files, unknown policies) print one line
``swarm-isac: error: ...`` and exit 2; no stack traces.
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
from collections.abc import Sequence

from swarm_isac.cli.common import UserError
from swarm_isac.config import ConfigError

# each command's module, imported only when that command runs (or for the full --help): a
# mission service started by ``serve`` does not pay seconds of matplotlib and scipy imports
COMMANDS = {
    "config": "config_cmd",
    "simulate": "simulate_cmd",
    "replay": "replay_cmd",
    "train": "train_cmd",
    "evaluate": "evaluate_cmd",
    "experiment": "experiment_cmd",
    "trackers": "trackers_cmd",
    "sim": "sim_cmd",
    "mission": "mission_cmd",
    "serve": "serve_cmd",
}


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The command line; with ``only`` (a command name) just that command's parser."""
    parser = argparse.ArgumentParser(
        prog="swarm-isac",
        description=(
            "Multi-UAV cooperative ISAC: the C-HAPPO paper's model (BS beamforming, UAV "
            "sensing, CI fusion, EKF/PCRB tracking), its baselines and tools."
        ),
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in [only] if only in COMMANDS else COMMANDS:
        importlib.import_module(f"swarm_isac.cli.{COMMANDS[name]}").register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(argv[0] if argv else None)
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
