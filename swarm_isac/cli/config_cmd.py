"""``swarm-isac config show``: print the effective configuration as YAML."""

from __future__ import annotations

import argparse

from swarm_isac.cli.common import add_command, add_config_options, config_from_args


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("config", help="inspect the system configuration")
    inner = parser.add_subparsers(dest="action", required=True, metavar="ACTION")
    show = add_command(
        inner,
        "show",
        run_show,
        help="print the effective configuration (defaults, file, then --set overrides)",
        description="Print the effective system configuration as YAML. dB/dBm values are "
        "shown as configured; the code uses them in SI units.",
    )
    add_config_options(show)


def run_show(args: argparse.Namespace) -> int:
    print(config_from_args(args).to_yaml(), end="")
    return 0
