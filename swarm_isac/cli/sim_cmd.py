"""``swarm-isac sim``: run a swarm of SITL-like stub vehicles and print their connection strings."""

from __future__ import annotations

import argparse
import sys

from swarm_isac.cli.common import UserError, positive_float, positive_int


def register(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "sim",
        help="run N stub vehicles (MAVLink 2, ArduCopter- or PX4-SITL-like) until Ctrl-C",
        description="Start N built-in stub vehicles on loopback, one process, system id "
        "(1..N) and port each, and print for each the connection string a ground station "
        "passes to `swarm-isac mission --vehicle`. Motion runs SPEEDUP times the wall clock; "
        "telemetry rates and failsafe timeouts stay wall-clock.",
    )
    parser.add_argument("--vehicles", type=positive_int, default=2, help="how many (2)")
    parser.add_argument("--flavour", choices=("ardupilot", "px4"), default="ardupilot")
    parser.add_argument(
        "--base-port", type=positive_int, help="vehicle i listens on BASE+i (default: free ports)"
    )
    parser.add_argument("--speedup", type=positive_float, default=1.0, help="sim/wall time (1)")
    parser.add_argument(
        "--transport",
        choices=("udp", "tcp", "serial"),
        default="udp",
        help="udp (default), tcp, or serial: a pseudo-terminal per vehicle, as a radio's port",
    )
    parser.add_argument(
        "--signing-key", help="MAVLink 2 signing key: only commands signed with it are obeyed"
    )
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from sim.swarm import StubSwarm

    try:
        swarm = StubSwarm(
            args.vehicles,
            args.flavour,
            args.base_port,
            args.speedup,
            args.signing_key,
            transport=args.transport,
        )
    except (RuntimeError, OSError) as err:
        raise UserError(str(err)) from None
    with swarm:
        try:  # Ctrl-C at any point after the start is the normal way to stop: exit 0
            for i, conn in enumerate(swarm.connection_strings):
                print(f"vehicle {i} (system id {i + 1}, {args.flavour}): {conn}", flush=True)
            vehicles = " ".join(f"--vehicle {c}" for c in swarm.connection_strings)
            link = "mavsdk" if args.flavour == "px4" else "mavlink"
            print(f"fly them: swarm-isac mission {vehicles} --link {link}",
                  flush=True)
            print("Ctrl-C stops the swarm", file=sys.stderr, flush=True)
            swarm.wait()
        except KeyboardInterrupt:
            print("stopping the swarm", file=sys.stderr)
    return 0
