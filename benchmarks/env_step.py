"""Slots per second of physics + tracker (``IsacCore.step``), batched vs one env at a time.

Run: ``.venv/bin/python benchmarks/env_step.py [--slots 100] [--scenario NAME] [--set KEY=VALUE
...] [--target X,Y,Z ...] [--json]`` (``--set tracker=imm``: the IMM instead of the paper's EKF;
``--scenario two-targets``: K = 2 targets, to compare with ``--scenario paper`` at the same N).
For B = 1, 64, 1024 it steps one batched core B environments at a time, and a plain loop
over B single-environment cores with the same inputs, and reports slots/s (B x slots / wall
time), the speed-up and the peak memory that numpy allocated (tracemalloc) during a
separate batched run, plus the process's peak RSS. The batched core runs twice: with one
seed for the batch (one numpy draw per random array) and with one seed per environment
(a draw per environment). Beams are fixed random (power-normalised by the core), UAVs hover.
"""

from __future__ import annotations

import argparse
import json
import resource
import time
import tracemalloc

import numpy as np

from swarm_isac.cli.common import add_config_options, config_from_args
from swarm_isac.config import SystemConfig
from swarm_isac.env import IsacCore


def batched(cfg: SystemConfig, b: int, beams: np.ndarray, per_env_seeds: bool = False) -> float:
    seed = list(range(b)) if per_env_seeds else 0
    core = IsacCore(cfg, batch=b, seed=seed)
    obs = core.observation()
    start = time.perf_counter()
    for _ in range(cfg.slots):
        core.step(obs.uav_positions, beams)
    return b * cfg.slots / (time.perf_counter() - start)


def per_env(cfg: SystemConfig, b: int, beams: np.ndarray) -> float:
    cores = [IsacCore(cfg, batch=1, seed=i) for i in range(b)]
    positions = [c.observation().uav_positions for c in cores]
    start = time.perf_counter()
    for _ in range(cfg.slots):
        for i, core in enumerate(cores):
            core.step(positions[i], beams[i : i + 1])
    return b * cfg.slots / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--slots", type=int, default=100)
    parser.add_argument("--batches", type=int, nargs="+", default=[1, 64, 1024])
    add_config_options(parser)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    cfg = config_from_args(args, [f"slots={args.slots}"])
    rng = np.random.default_rng(0)
    rows = []
    warm = cfg.model_copy(update={"slots": 5})
    batched(warm, 2, rng.standard_normal((2, cfg.n_antennas, cfg.n_beams)) + 0j)  # first calls
    for b in args.batches:
        shape = (b, cfg.n_antennas, cfg.n_beams)
        beams = rng.standard_normal(shape) + 1j * rng.standard_normal(shape)
        fast = batched(cfg, b, beams)
        tracemalloc.start()  # separate run: tracing slows allocation-heavy small batches
        batched(cfg, b, beams)
        peak_mb = tracemalloc.get_traced_memory()[1] / 2**20
        tracemalloc.stop()
        seeded = batched(cfg, b, beams, per_env_seeds=True)
        slow = per_env(cfg, b, beams)
        rows.append(
            {
                "batch": b,
                "batched_slots_per_s": fast,
                "per_env_seeds_slots_per_s": seeded,
                "per_env_slots_per_s": slow,
                "speedup": fast / slow,
                "peak_mb": peak_mb,
            }
        )
    rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    if args.json:
        print(json.dumps({"rows": rows, "peak_rss_mb": rss_mb}))
        return
    print(
        f"{'B':>6} {'batched slots/s':>16} {'(seed per env)':>15} {'per-env loop':>13}"
        f" {'speed-up':>9} {'peak MB':>8}"
    )
    for r in rows:
        print(
            f"{r['batch']:>6} {r['batched_slots_per_s']:>16,.0f}"
            f" {r['per_env_seeds_slots_per_s']:>15,.0f} {r['per_env_slots_per_s']:>13,.0f}"
            f" {r['speedup']:>8.1f}x {r['peak_mb']:>8.1f}"
        )
    print(f"peak RSS of the whole process (Python, numpy, scipy included): {rss_mb:.0f} MB")


if __name__ == "__main__":
    main()
