"""Training speed: env steps/s, the environment's share of the time, and the wall-clock for
the paper's budget (240 episodes of 5 envs x 100 slots), for any method, N and batch size.

    python benchmarks/train_speed.py --uavs 2 8 --episodes 240 20
    python benchmarks/train_speed.py --method res-happo --uavs 2 --n-envs 5 16 64 \\
        --episodes 20 --hp hidden_sizes=[128,128] --hp lr=3e-4 [--scenario far-target]

Each (N, n_envs) pair trains ``episodes`` episodes (no files written); the paper's budget is
extrapolated linearly when fewer were run. Numbers depend on the machine and on what else
runs on it.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from swarm_isac.config import build_training_config, load_config
from swarm_isac.marl.trainer import isac_curriculum, isac_env, train

PAPER_EPISODES = 240
PAPER_ENVS = 5


def measure(
    method: str,
    scenario: str,
    n_uavs: int,
    n_envs: int,
    episodes: int,
    hp: list[str],
    seed: int = 0,
) -> dict[str, float]:
    cfg = load_config(None, [f"n_uavs={n_uavs}"], scenario=scenario)
    tcfg = build_training_config(method, [*hp, f"n_envs={n_envs}"])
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
    paper_steps = PAPER_EPISODES * PAPER_ENVS * cfg.slots
    return {
        "method": method,
        "n_uavs": n_uavs,
        "n_envs": n_envs,
        "torch_threads": tcfg.torch_threads,
        "episodes_run": episodes,
        "wall_s": wall,
        "env_steps_per_s": steps / wall,
        "env_share": float(np.mean([r["env_share"] for r in rows])),
        "paper_budget_s": wall * paper_steps / steps,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--method", default="c-happo", help="training method (c-happo)")
    parser.add_argument("--scenario", default="paper", help="named scenario (paper)")
    parser.add_argument("--uavs", type=int, nargs="+", default=[2, 8])
    parser.add_argument("--episodes", type=int, nargs="+", default=[240, 20],
                        help="episodes per --uavs value")  # fmt: skip
    parser.add_argument("--n-envs", type=int, nargs="+", default=[PAPER_ENVS])
    parser.add_argument("--hp", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--json", help="also write the results to this file")
    args = parser.parse_args()
    if len(args.episodes) != len(args.uavs):
        parser.error("give one --episodes value per --uavs value")
    results = [
        measure(args.method, args.scenario, n, b, e, args.hp)
        for n, e in zip(args.uavs, args.episodes, strict=True)
        for b in args.n_envs
    ]
    print(f"{args.method}, {args.scenario}; hp: {' '.join(args.hp) or 'defaults'}")
    print("| N | n_envs | episodes run | env steps/s | env share | wall for 240 x 5 x 100 steps |")
    print("|---|---|---|---|---|---|")
    for r in results:
        print(
            f"| {r['n_uavs']} | {r['n_envs']} | {r['episodes_run']} | "
            f"{r['env_steps_per_s']:.0f} | {r['env_share']:.0%} | "
            f"{r['paper_budget_s'] / 60:.1f} min |"
        )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(results, fh, indent=2)


if __name__ == "__main__":
    main()
