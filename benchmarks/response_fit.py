"""The vehicle response model against ArduCopter (or PX4) SITL: per-slot position error under
the same commands, for the shipped parameters, and (``--fit``) the parameters refitted.

The fixtures (``tests/fixtures/sitl/arducopter/*.tlog``, recorded by
``benchmarks/sitl_response_record.py`` on ArduCopter 4.7.0-dev SITL) hold the position
targets sent once per 1 s slot and LOCAL_POSITION_NED at 20 Hz. Each is replayed through the
model from the copter's reported state at its first command; the error is the distance at
each slot's end (where a mission reads the vehicles). ``--stub`` also flies each fixture's
commands on a built-in stub vehicle over MAVLink (real UDP) at ``--speedup`` and reports the
stub against SITL the same way.

    python benchmarks/response_fit.py                 # the shipped arducopter model
    python benchmarks/response_fit.py --fit           # refit accelerations and jerks
    python benchmarks/response_fit.py --stub --speedup 1 5
    python benchmarks/response_fit.py --response px4 --no-repeats \
        --fixtures tests/fixtures/sitl/px4/*.tlog [--fit]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sim.replay import fly_on_stub  # noqa: E402
from swarm_isac.vehicles import response_params  # noqa: E402
from swarm_isac.vehicles.fit import (  # noqa: E402
    FITTED,
    FITTED_LINEAR,
    Flight,
    fit,
    read_flight,
    slot_ends,
    slot_errors,
)

FIXTURES = Path(__file__).resolve().parents[1] / "tests/fixtures/sitl/arducopter"


def rms(errors: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(errors))))


def lag_m(flight: Flight) -> float:
    """SITL's own mean distance, m, at each slot's end from the position target it was sent
    (a mission's tracking error)."""
    at = flight.position_at(slot_ends(flight))
    return float(np.linalg.norm(at - flight.target_m, axis=-1).mean())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--fixtures", type=Path, nargs="+",
                        default=sorted(FIXTURES.glob("*.tlog")))  # fmt: skip
    parser.add_argument("--fit", action="store_true", help="refit " + ", ".join(FITTED) +
                        " on the position-only fixtures")  # fmt: skip
    parser.add_argument("--stub", action="store_true", help="fly the commands on a stub too")
    parser.add_argument("--speedup", type=float, nargs="+", default=[1.0])
    parser.add_argument("--response", default="arducopter", choices=["arducopter", "px4"],
                        help="the shipped parameters to judge and to fit from")  # fmt: skip
    parser.add_argument("--no-repeats", action="store_true", help="drop a target re-sent "
                        "unchanged (a PX4 OFFBOARD keep-alive) from the commands")  # fmt: skip
    args = parser.parse_args()
    flights = [read_flight(p, repeats=not args.no_repeats) for p in args.fixtures]
    shipped = response_params(args.response)
    models = {"shipped": shipped}
    if args.fit:
        train = [f for f in flights if not f.with_velocity.any()]
        names = FITTED if shipped.position_gain_h_per_s is None else FITTED_LINEAR
        models["refitted"] = fit(shipped, train, names)
        fitted = {n: round(getattr(models["refitted"], n), 3) for n in names}
        print(f"refitted on {[f.name for f in train]}: {fitted}")
    print("| fixture | slots | SITL from the target sent, mean (m) | "
          + " | ".join(f"{m} RMS / max (m)" for m in models) + " |")  # fmt: skip
    print("|---|---|---|" + "---|" * len(models))
    for f in flights:
        cells = []
        for params in models.values():
            e = slot_errors(params, f)
            cells.append(f"{rms(e):.3f} / {e.max():.2f}")
        ff = " (velocity feed-forward)" if f.with_velocity.any() else ""
        print(f"| {f.name}{ff} | {len(f.command_s)} | {lag_m(f):.2f} | " + " | ".join(cells) + " |")
    position_only = [f for f in flights if not f.with_velocity.any()]
    for name, params in models.items():
        e = np.concatenate([slot_errors(params, f) for f in position_only])
        print(f"{name}: RMS over the position-only fixtures {rms(e):.3f} m ({e.size} slots)")
    for s in args.speedup if args.stub else []:
        for f in flights:
            e = np.linalg.norm(fly_on_stub(f, speedup=s) - f.position_at(slot_ends(f)), axis=-1)
            print(f"stub x{s:g} against SITL, {f.name}: RMS {rms(e):.3f} m, max {e.max():.2f} m")


if __name__ == "__main__":
    main()
