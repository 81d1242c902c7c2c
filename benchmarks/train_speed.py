"""Training speed of c-happo: env steps/s, the environment's share of the time, and the
wall-clock for the paper's budget (240 episodes of 5 envs x 100 slots).

    python benchmarks/train_speed.py --uavs 2 8 --episodes 240 20 [--json out.json]

For each N, trains ``episodes`` episodes (no files written) and extrapolates linearly to 240
when fewer were run. Numbers depend on the machine and on what else runs on it.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from swarm_isac.config import SystemConfig, build_training_config
from swarm_isac.marl.trainer import isac_curriculum, isac_env, train

PAPER_EPISODES = 240


def measure(n_uavs: int, episodes: int, seed: int = 0) -> dict[str, float]:
    cfg = SystemConfig(n_uavs=n_uavs)
    tcfg = build_training_config("c-happo")
    rows = train(
        isac_env(cfg, tcfg),
        tcfg,
        episodes,
        seed,
        curriculum=isac_curriculum(cfg, tcfg),
        system_cfg=cfg,
        progress=False,
    )
    wall = rows[-1]["wall_s"]
    steps = episodes * tcfg.n_envs * cfg.slots
    return {
        "n_uavs": n_uavs,
        "episodes_run": episodes,
        "wall_s": wall,
        "env_steps_per_s": steps / wall,
        "env_share": float(np.mean([r["env_share"] for r in rows])),
        "paper_budget_s": wall * PAPER_EPISODES / episodes,
        "extrapolated": episodes < PAPER_EPISODES,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--uavs", type=int, nargs="+", default=[2, 8])
    parser.add_argument("--episodes", type=int, nargs="+", default=[240, 20])
    parser.add_argument("--json", help="also write the results to this file")
    args = parser.parse_args()
    if len(args.episodes) != len(args.uavs):
        parser.error("give one --episodes value per --uavs value")
    results = [measure(n, e) for n, e in zip(args.uavs, args.episodes, strict=True)]
    print("| N | episodes run | env steps/s | env share | wall for 240 episodes |")
    print("|---|---|---|---|---|")
    for r in results:
        note = " (extrapolated)" if r["extrapolated"] else ""
        print(
            f"| {r['n_uavs']} | {r['episodes_run']} | {r['env_steps_per_s']:.0f} | "
            f"{r['env_share']:.0%} | {r['paper_budget_s'] / 60:.1f} min{note} |"
        )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(results, fh, indent=2)


if __name__ == "__main__":
    main()
