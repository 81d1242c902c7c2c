"""``swarm-isac sim``: run a swarm of SITL-like stub vehicles and print their connection strings."""

from __future__ import annotations

import argparse
import sys

from swarm_isac.cli.common import UserError, add_command, positive_float, positive_int


def register(sub: argparse._SubParsersAction) -> None:
    parser = add_command(
        sub,
        "sim",
        run,
        help="run N stub vehicles (MAVLink 2, ArduCopter- or PX4-SITL-like) until Ctrl-C",
        description="Start N built-in stub vehicles on loopback, one process, system id "
        "(1..N) and port each, and print for each the connection string a ground station "
        "passes to `swarm-isac mission --vehicle`. Motion and telemetry streams run SPEEDUP "
        "times the wall clock, as SITL's; failsafe timeouts stay wall-clock. The vehicles fly "
        "the project's response model (ArduCopter's or PX4's, by --flavour).",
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
    parser.add_argument(
        "--origin-delay",
        type=non_negative_float,
        default=2.0,
        metavar="S",
        help="wall s from start to each EKF origin, as a booting autopilot (2)",
    )
    parser.add_argument(
        "--takeoff-refusal",
        type=non_negative_float,
        metavar="S",
        help="wall s after arming during which a take-off is refused (ArduPilot 2, PX4 0)",
    )
    parser.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="start every vehicle with this parameter value, e.g. DISARM_DELAY=3 (repeatable)",
    )


def non_negative_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number >= 0, got {text!r}") from None
    if not value >= 0:
        raise argparse.ArgumentTypeError(f"must be a number >= 0, got {text!r}")
    return value


def _params(texts: list[str]) -> dict[str, float]:
    params = {}
    for text in texts:
        name, sep, value = text.partition("=")
        try:
            params[name.strip()] = float(value)
        except ValueError:
            sep = ""
        if not sep:
            raise UserError(f"--param: expected NAME=VALUE with a number, got {text!r}")
    return params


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
            origin_delay_s=args.origin_delay,
            takeoff_refusal_s=args.takeoff_refusal,
            params=_params(args.param),
        )
    except (RuntimeError, OSError) as err:
        raise UserError(str(err)) from None
    with swarm:
        try:  # Ctrl-C at any point after the start is the normal way to stop: exit 0
            for i, conn in enumerate(swarm.connection_strings):
                print(f"vehicle {i} (system id {i + 1}, {args.flavour}): {conn}", flush=True)
            vehicles = " ".join(f"--vehicle {c}" for c in swarm.connection_strings)
            link = "mavsdk" if args.flavour == "px4" else "mavlink"
            print(f"fly them: swarm-isac mission {vehicles} --link {link}", flush=True)
            print("Ctrl-C stops the swarm", file=sys.stderr, flush=True)
            swarm.wait()
        except KeyboardInterrupt:
            print("stopping the swarm", file=sys.stderr)
    return 0
