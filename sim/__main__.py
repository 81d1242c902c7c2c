"""One stub vehicle process: ``python -m sim --system-id 1 --port 0 ...``.

Prints ``READY <port>`` (or ``READY <device>`` for a serial line) once its radio is up,
then serves until SIGTERM/SIGINT. The signing key, if any, comes in the environment variable
SWARM_ISAC_SIGNING_KEY (hex), so that it never shows in a process list.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys

from sim.transport import Faults, StubTransport
from sim.vehicle import DEFAULT_ORIGIN_DELAY_S, DEFAULT_ORIGIN_OFFSET_M, StubVehicle


def _param(text: str) -> tuple[str, float]:
    name, sep, value = text.partition("=")
    if not sep:
        raise SystemExit(f"--param: expected NAME=VALUE, got {text!r}")
    return name.strip(), float(value)


def main() -> int:
    parser = argparse.ArgumentParser(prog="python -m sim", description=__doc__)
    parser.add_argument("--system-id", type=int, required=True)
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, default=0)
    parser.add_argument("--transport", choices=("udp", "tcp", "serial"), default="udp")
    parser.add_argument("--flavour", choices=("ardupilot", "px4"), default="ardupilot")
    parser.add_argument("--speedup", type=float, default=1.0)
    parser.add_argument("--origin", required=True, help="lat_deg,lon_deg,alt_m")
    parser.add_argument("--gcs-failsafe", type=float, default=5.0, help="wall s (5)")
    parser.add_argument("--faults", default="{}", help="JSON of sim.transport.Faults fields")
    parser.add_argument(
        "--origin-delay",
        type=float,
        default=DEFAULT_ORIGIN_DELAY_S,
        metavar="S",
        help=f"wall s from start to the EKF origin ({DEFAULT_ORIGIN_DELAY_S})",
    )
    parser.add_argument(
        "--origin-offset",
        type=float,
        default=DEFAULT_ORIGIN_OFFSET_M,
        metavar="M",
        help=f"height of the EKF origin above home ({DEFAULT_ORIGIN_OFFSET_M})",
    )
    parser.add_argument(
        "--takeoff-refusal",
        type=float,
        metavar="S",
        help="wall s after arming during which a take-off is FAILED (ArduPilot 2, PX4 0)",
    )
    parser.add_argument(
        "--health-delay",
        type=float,
        metavar="S",
        help="wall s from the origin until the health checks pass, so arming does (PX4 2.6, "
        "as PX4 SIH; ArduPilot 0)",
    )
    parser.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="start with this parameter value (repeatable), e.g. DISARM_DELAY=3",
    )
    args = parser.parse_args()
    key_hex = os.environ.get("SWARM_ISAC_SIGNING_KEY")
    origin = tuple(float(v) for v in args.origin.split(","))
    faults = Faults(**json.loads(args.faults))
    io = StubTransport(args.transport, args.host, args.port, faults, seed=args.system_id)
    vehicle = StubVehicle(
        io,
        args.system_id,
        origin,
        args.flavour,
        args.speedup,
        bytes.fromhex(key_hex) if key_hex else None,
        gcs_failsafe_s=args.gcs_failsafe,
        origin_delay_s=args.origin_delay,
        origin_offset_m=args.origin_offset,
        takeoff_refusal_s=args.takeoff_refusal,
        health_delay_s=args.health_delay,
        params=dict(_param(text) for text in args.param),
    )
    signal.signal(signal.SIGTERM, lambda *_: vehicle.stop())
    print(f"READY {io.address}", flush=True)
    try:
        vehicle.run()
    except KeyboardInterrupt:
        pass
    finally:
        io.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
