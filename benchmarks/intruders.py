"""Allocators on targets that come unannounced: GOSPA and its parts, false tracks and the
time to the first track, per policy, on the ``intruders`` scenario (or any other).

Each policy plays the same episodes (``--episodes``, ``--seed``: the geometry of episode b
depends on the seed and b alone) through ``experiments.rollout`` in one batch, as
``swarm-isac simulate`` does. Per policy the table has the mean GOSPA (m) with its 95 % BCa
bootstrap interval over the episodes' means (``experiments.reports.seed_mean_interval``),
the localisation, missed and false parts (m^p), false tracks per slot, label switches per
episode, the median and mean slots from a target's entry to its first track, how many of
the targets that entered were never tracked, and the violation rate. The table goes to
stdout (markdown) and, with ``--out``, to OUT/intruders.csv.

    python benchmarks/intruders.py                    # the docs/results.md table (20 episodes)
    python benchmarks/intruders.py --policies search-zf hover-zf --episodes 4 --set slots=40
    python benchmarks/intruders.py --policies search-zf RUN/best.pt --set objective=gospa

A policy is a baseline's name, a shipped policy's or a checkpoint file (``policies.load``).

``--told`` also plays each policy told where the intruders are (``Told``): a bound on what
any allocator could gain by finding them sooner, not an allocator (nothing in the air tells
it).

    python benchmarks/intruders.py --policies approach-zf mpc-search-zf --told
    python benchmarks/intruders.py --heldout --told   # on benchmarks/learning.py's episodes
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from swarm_isac.config import SystemConfig, build_config, parse_sets
from swarm_isac.env.core import Action, IsacCore, Observation
from swarm_isac.experiments.heldout import HELDOUT_SEEDS
from swarm_isac.experiments.reports import seed_mean_interval
from swarm_isac.experiments.rollout import rollout, summarise
from swarm_isac.policies import Policy, load

COLUMNS = [
    "policy", "mean_gospa", "gospa_ci95_low", "gospa_ci95_high", "mean_gospa_localisation",
    "mean_gospa_missed", "mean_gospa_false", "false_tracks_per_slot", "label_switches",
    "median_first_track_slot",
    "mean_first_track_slot", "targets_entered", "targets_never_tracked", "violation_rate",
]  # fmt: skip


class Told:
    """``inner`` told the truth: target slot k of its observation holds target k's true
    state (m, m/s), marked tracked, in every slot that target is in the air; the other slots
    are the tracker's. The tracker itself is told nothing, so the GOSPA is still the one of
    what it finds, with the beams and UAVs on the truth from a target's first slot.

    The truth comes from a second core reset with the same seeds: an episode's target paths
    and presence are drawn at its reset and depend on its seed alone (``IsacCore.reset``)."""

    def __init__(self, inner: Policy, cfg: SystemConfig, episodes: int) -> None:
        self.inner, self.cfg, self.episodes = inner, cfg, episodes
        self.name = f"{inner.name} told"

    def reset(self, seed: int | None = None) -> None:
        self.inner.reset(seed)
        self.shadow = IsacCore(self.cfg, batch=self.episodes, seed=seed)

    def act(self, obs: Observation) -> Action:
        here = self.shadow.present[:, obs.slot]  # (B, K)
        truth = self.shadow.truth_path[:, obs.slot]  # (B, K, 6)
        tracked = here if obs.target_tracked is None else here | obs.target_tracked
        told = replace(
            obs,
            target_estimate=np.where(here[..., None], truth, obs.target_estimate),
            target_tracked=tracked,
        )
        return self.inner.act(told)


def score(
    policy: str, scenario: str, sets: dict, episodes: int, seed: int | list[int],
    told: bool = False,
) -> dict:  # fmt: skip
    """One policy's row (``COLUMNS``); seed: one for the batch or one per episode; told: the
    policy told the truth (``Told``)."""
    cfg = build_config({"scenario": scenario, **sets})
    first = seed[0] if isinstance(seed, list) else seed
    actor = load(policy, cfg, first)
    if told:
        actor, policy = Told(actor, cfg, episodes), f"{policy} told"
    records = rollout(actor, cfg, episodes, seed)
    summary = summarise(records, cfg, policy, first)
    low, high = seed_mean_interval(records.gospa[..., 0].mean(axis=1))  # over episodes
    return {**{k: summary.get(k) for k in COLUMNS}, "gospa_ci95_low": low, "gospa_ci95_high": high}


def markdown(rows: list[dict]) -> str:
    """The table in docs/results.md's layout."""

    def num(value, digits: int = 4) -> str:
        return "never" if value is None else f"{value:.{digits}g}"

    lines = [
        "| policy | mean GOSPA, m (95 % CI) | localisation | missed | false | false tracks / slot "
        "| label switches / episode | first track, median (mean) slots | never tracked (of "
        "entered) | violations |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        lines.append(
            f"| {r['policy']} | {r['mean_gospa']:.2f} ({r['gospa_ci95_low']:.2f}-"
            f"{r['gospa_ci95_high']:.2f}) | {r['mean_gospa_localisation']:.2f} | "
            f"{r['mean_gospa_missed']:.1f} | {r['mean_gospa_false']:.1f} | "
            f"{r['false_tracks_per_slot']:.3f} | {r['label_switches']:.2f} | "
            f"{num(r['median_first_track_slot'])} "
            f"({num(r['mean_first_track_slot'], 3)}) | {r['targets_never_tracked']} (of "
            f"{r['targets_entered']}) | {100 * r['violation_rate']:.1f} % |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--policies",
        nargs="+",
        default=["approach-zf", "mpc-zf", "search-zf", "mpc-search-zf", "hover-zf"],
    )
    parser.add_argument("--scenario", default="intruders")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--seed", type=int, default=100)
    parser.add_argument(
        "--heldout", action="store_true", help="play the held-out episodes instead (one per "
        "seed of experiments.heldout.HELDOUT_SEEDS, as benchmarks/learning.py; no --episodes)",
    )  # fmt: skip
    parser.add_argument("--set", action="append", metavar="KEY=VALUE", help="a config key")
    parser.add_argument("--out", type=Path, help="folder for intruders.csv")
    parser.add_argument(
        "--told", action="store_true", help="also play each policy told the truth (Told)"
    )
    args = parser.parse_args(argv)
    sets = parse_sets(args.set)
    seed: int | list[int] = list(HELDOUT_SEEDS) if args.heldout else args.seed
    episodes = len(HELDOUT_SEEDS) if args.heldout else args.episodes
    rows = []
    for policy in args.policies:
        for told in (False, True) if args.told else (False,):
            start = time.perf_counter()
            rows.append(score(policy, args.scenario, sets, episodes, seed, told))
            took = time.perf_counter() - start
            print(f"{rows[-1]['policy']}: {took:.0f} s", file=sys.stderr, flush=True)
    print(markdown(rows))
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        with (args.out / "intruders.csv").open("w", newline="") as fh:
            writer = csv.DictWriter(fh, COLUMNS)
            writer.writeheader()
            writer.writerows(rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
