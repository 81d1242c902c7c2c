"""mpc-zf's cost per slot and what its settings buy: wall time of one ``act`` for a single
mission (B = 1) and for a batch, per N, and the mean trace(PCRB) of each setting on held-out
geometries.

    python benchmarks/planner.py                        # cost at N = 2, 4, 8 (B = 1 and 16)
    python benchmarks/planner.py --uavs 8 --slots 60    # one N
    python benchmarks/planner.py --quality --geometries family far-side \\
        --settings 4,32,2 3,12,1 8,32,2                 # horizon,candidates,iterations

The cost is the median over ``--slots`` slots of one episode in the any-target family (the
first slot, which warms caches, is left out), with the maximum beside it: a mission's slot
must hold the maximum. Numbers depend on the machine and on what else runs on it.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from swarm_isac.config import load_config
from swarm_isac.env import IsacCore
from swarm_isac.experiments.geometries import GEOMETRIES, geometry_config
from swarm_isac.experiments.rollout import rollout, summarise
from swarm_isac.policies.planner import PlannerPolicy


def settings(text: str) -> tuple[int, int, int]:
    horizon, candidates, iterations = (int(v) for v in text.split(","))
    return horizon, candidates, iterations


def cost(
    n_uavs: int, batch: int, slots: int, setting: tuple[int, int, int], sets: list[str]
) -> dict:
    """Median and max wall ms of one planner ``act`` over an any-target episode."""
    cfg = load_config(
        None, [f"n_uavs={n_uavs}", f"slots={slots + 1}", *sets], scenario="any-target"
    )
    core = IsacCore(cfg, batch=batch, seed=list(range(batch)))
    horizon, candidates, iterations = setting
    policy = PlannerPolicy(cfg, 0, horizon, candidates, iterations)
    obs, times = core.observation(), []
    for _ in range(slots + 1):
        start = time.perf_counter()
        action = policy.act(obs)
        times.append(time.perf_counter() - start)
        core.step(action.waypoints, action.beams)
        obs = core.observation()
    ms = 1e3 * np.asarray(times[1:])
    return {"n_uavs": n_uavs, "batch": batch, "median_ms": float(np.median(ms)),
            "max_ms": float(ms.max())}  # fmt: skip


def quality(geometry: str, n_uavs: int, setting: tuple[int, int, int], episodes: int) -> dict:
    cfg = geometry_config(geometry, n_uavs)
    seeds = list(range(10_000, 10_000 + episodes))
    start = time.perf_counter()
    records = rollout(PlannerPolicy(cfg, 0, *setting), cfg, episodes, seeds)
    summary = summarise(records, cfg, "mpc-zf", seeds[0])
    return {"geometry": geometry, "setting": list(setting),
            "mean_pcrb_trace": summary["mean_pcrb_trace"],
            "violation_rate": summary["violation_rate"],
            "wall_s": time.perf_counter() - start}  # fmt: skip


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--uavs", type=int, nargs="*", default=[2, 4, 8])
    parser.add_argument("--batch", type=int, nargs="*", default=[1, 16])
    parser.add_argument("--slots", type=int, default=40, help="slots timed per case (40)")
    parser.add_argument("--settings", type=settings, nargs="*", default=[(4, 32, 2)])
    parser.add_argument("--quality", action="store_true", help="also score each setting")
    parser.add_argument("--geometries", nargs="*", default=["family", "off-axis"],
                        choices=sorted(GEOMETRIES))  # fmt: skip
    parser.add_argument("--episodes", type=int, default=8, help="--quality episodes (8)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="a configuration override (repeatable), e.g. "
                        "vehicle_response=arducopter")  # fmt: skip
    args = parser.parse_args()
    print("| horizon, candidates, iterations | N | B | median ms/slot | max ms/slot |")
    print("|---|---|---|---|---|")
    rows = []
    for setting in args.settings:
        for n in args.uavs:
            for b in args.batch:
                row = {**cost(n, b, args.slots, setting, args.set), "setting": list(setting)}
                rows.append(row)
                print(f"| {setting} | {n} | {b} | {row['median_ms']:.1f} | {row['max_ms']:.1f} |",
                      flush=True)  # fmt: skip
    if args.quality:
        head = "| horizon, candidates, iterations | geometry | N | mean trace(PCRB) | violations |"
        print(f"\n{head}")
        print("|---|---|---|---|---|")
        for setting in args.settings:
            for geometry in args.geometries:
                for n in args.uavs:
                    q = quality(geometry, n, setting, args.episodes)
                    rows.append({**q, "n_uavs": n})
                    print(f"| {setting} | {geometry} | {n} | {q['mean_pcrb_trace']:.4g} | "
                          f"{q['violation_rate']:.2%} |", flush=True)  # fmt: skip
    print(json.dumps(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
