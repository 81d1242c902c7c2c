"""Mission-loop latency over MAVLink with stub vehicles, and the largest swarm one ground
station holds.

Latency: per tracking slot, from the moment the vehicles' positions are read to the moment
the last position target is sent (physics step + observation + policy + safety filter +
ENU->NED + send). The loop runs at 10 Hz (slot period 1 s at time scale 10; the stubs run
10x faster than the wall clock) with 10 Hz telemetry per vehicle. A slot is missed when the
loop reaches the end of a slot after its deadline.

    python benchmarks/mission_latency.py                 # N = 2, 4, 8, then the ramp
    python benchmarks/mission_latency.py --sizes 2 4 --slots 100 --no-ramp

Stub vehicles are separate processes on the same machine: on a small machine they compete
with the ground station for the CPU, so the ramp measures the whole setup, not the ground
station alone.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from sim.swarm import StubSwarm  # noqa: E402
from swarm_isac.mission.frames import home_layout_enu_m  # noqa: E402
from swarm_isac.mission.runner import MissionRunner  # noqa: E402
from swarm_isac.mission.spec import MissionSpec  # noqa: E402

RATE_HZ = 10.0


def above_homes(n: int) -> list[list[float]]:
    """Start positions straight above where the stubs stand: the climb is the whole take-off."""
    starts = home_layout_enu_m(n)
    starts[:, 2] = 40.0
    return starts.tolist()


def fly(n: int, slots: int, policy: str) -> dict:
    """One mission of ``slots`` tracking slots against n stub vehicles; its summary."""
    with StubSwarm(n, speedup=RATE_HZ) as swarm:
        spec = MissionSpec(
            policy=policy,
            vehicles=swarm.connection_strings,
            slots=slots,
            slot_period_s=1.0,
            time_scale=RATE_HZ,
            telemetry_rate_hz=RATE_HZ,
            position_tolerance_m=0.2,
            connect_timeout_s=30.0,
            heartbeat_timeout_s=5.0,
            config={"uav_start_positions_m": above_homes(n)},
        )
        return MissionRunner(spec).run()


def row(n: int, summary: dict) -> dict:
    return {
        "n": n,
        "state": summary["state"],
        "slots": summary["slots_flown"],
        "p50_ms": summary["slot_latency_ms_p50"],
        "p99_ms": summary["slot_latency_ms_p99"],
        "missed_slots": summary["missed_slots"],
        "reason": summary["reason"],
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[2, 4, 8])
    parser.add_argument("--slots", type=int, default=200, help="tracking slots per run (200)")
    parser.add_argument("--policy", default="hover-zf")
    parser.add_argument(
        "--ramp",
        type=int,
        nargs="+",
        default=[8, 12, 16, 24, 32, 48, 64],
        help="swarm sizes tried for the largest swarm with no missed slot",
    )
    parser.add_argument(
        "--ramp-policy",
        default="hover-mrt",
        help="policy of the ramp (hover-mrt: hover-zf's power control is singular for "
        "N >= 32 UAVs in a line)",
    )
    parser.add_argument("--no-ramp", action="store_true")
    parser.add_argument("--out", type=Path, help="write the results as JSON here")
    args = parser.parse_args()

    results = {
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs",
        "rate_hz": RATE_HZ,
        "latency": [],
        "ramp": [],
    }
    print(f"| N | p50 (ms) | p99 (ms) | missed slots | state |  ({results['machine']})")
    print("|---|---|---|---|---|")
    for n in args.sizes:
        r = row(n, fly(n, args.slots, args.policy))
        results["latency"].append(r)
        print(
            f"| {n} | {r['p50_ms']:.2f} | {r['p99_ms']:.2f} | {r['missed_slots']} | {r['state']} |",
            flush=True,
        )
    if not args.no_ramp:
        largest = 0
        for n in args.ramp:
            r = row(n, fly(n, args.slots, args.ramp_policy))
            results["ramp"].append(r)
            ok = r["state"] == "completed" and r["missed_slots"] == 0
            print(
                f"ramp N={n}: {r['state']}, missed {r['missed_slots']}, p99 {r['p99_ms']} ms",
                flush=True,
            )
            if not ok:
                break
            largest = n
        results["largest_swarm_no_missed_slot"] = largest
        print(f"largest swarm at {RATE_HZ:g} Hz with no missed slot: {largest}")
    if args.out:
        args.out.write_text(json.dumps(results, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
