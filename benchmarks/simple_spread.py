"""HAPPO on a task nobody here wrote: mpe2's simple_spread_v4 with continuous actions,
through ``swarm_isac.marl.adapter.ParallelEnvAdapter``.

    python benchmarks/simple_spread.py --episodes 800 --seed 0 [--csv curve.csv]

Prints the team return (mean over agents, summed over the 25 steps of an episode, mean over
the parallel copies) every tenth of the run. Hyper-parameters are the usual small-MPE ones,
not the ISAC paper's (override with --hp key=value).
"""

from __future__ import annotations

import argparse
import csv

from mpe2 import simple_spread_v4

from swarm_isac.config import build_training_config
from swarm_isac.marl.adapter import ParallelEnvAdapter
from swarm_isac.marl.trainer import train

# HARL's MPE settings, roughly: many parallel copies, 5 epochs over one mini-batch, no KL stop
MPE_HP = [
    "n_envs=32",
    "hidden_sizes=[128, 128]",
    "lr=5e-4",
    "ppo_epochs=5",
    "num_minibatches=1",
    "target_kl=null",
    "log_std_init=-0.5",
]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=800)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--hp", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--csv", help="write episode,return rows here")
    args = parser.parse_args()
    tcfg = build_training_config("happo", MPE_HP + args.hp)
    env = ParallelEnvAdapter(
        lambda: simple_spread_v4.parallel_env(continuous_actions=True, max_cycles=25),
        tcfg.n_envs,
    )
    rows = train(env, tcfg, args.episodes, args.seed, progress=False)
    every = max(1, args.episodes // 10)
    print("episode  return (mean of the last 10 episodes)")
    for end in range(every, args.episodes + 1, every):
        window = rows[max(0, end - 10) : end]
        print(f"{end:7d}  {sum(r['return'] for r in window) / len(window):.2f}")
    print(f"wall {rows[-1]['wall_s']:.0f} s, {rows[-1]['steps_per_s']:.0f} env steps/s (last)")
    if args.csv:
        with open(args.csv, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["episode", "return"])
            w.writerows((r["episode"], r["return"]) for r in rows)


if __name__ == "__main__":
    main()
