"""The held-out evaluation protocol of shipped policies and of the learning benchmark, and
the validation episodes that pick a run's best.pt.

Every policy -- learned or model-based -- plays the same 20 episodes: one per environment
seed in ``HELDOUT_SEEDS`` (each environment's stream comes from its own seed alone, so an
episode does not depend on the others in the batch). Training episodes draw their seeds as
``episode_seed(seed, k)`` (32-bit SeedSequence hashes); ``training_overlap`` checks that none
of them is a held-out seed. Validation (``validator``) plays seeds 20000, 20001, ...: disjoint
from both.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from swarm_isac.config import SystemConfig
from swarm_isac.experiments.rollout import rollout, summarise
from swarm_isac.marl.trainer import Validator, episode_seed
from swarm_isac.policies import load
from swarm_isac.policies.learned import LearnedPolicy

HELDOUT_SEEDS: tuple[int, ...] = tuple(range(10_000, 10_020))
FIRST_VALIDATION_SEED = 20_000
BASELINE_NAMES: tuple[str, ...] = ("hover-zf", "hover-mrt", "approach-zf", "ga", "random")


def evaluate_heldout(
    name: str,
    cfg: SystemConfig,
    seeds: Sequence[int] = HELDOUT_SEEDS,
    label: str | None = None,
    first_episode: bool = False,
) -> dict:
    """``summarise`` of policy ``name`` (baseline, shipped name or checkpoint) acting in
    ``cfg`` for one episode per seed; ``seed`` in the summary is the list of seeds,
    ``per_episode_pcrb_trace`` and ``per_episode_return`` each episode's mean trace(PCRB) and
    return, in the seeds' order. label: the summary's ``policy`` (default ``name``);
    first_episode: add ``first_episode``, the first episode's ``truth`` and ``estimate`` of
    its first target ((T+1, 6): m, m/s), ``uav_positions`` ((T+1, N, 3) m) and
    ``pcrb_trace`` ((T,))."""
    policy = load(name, cfg, seeds[0])
    records = rollout(policy, cfg, len(seeds), list(seeds))
    summary = summarise(records, cfg, label or name, seeds[0])
    summary["seed"] = list(seeds)
    summary["per_episode_pcrb_trace"] = records.pcrb_trace.mean(axis=1).tolist()
    summary["per_episode_return"] = records.reward.sum(axis=1).tolist()
    if first_episode:
        first = {
            "truth": records.truth[0, :, 0],
            "estimate": records.estimate[0, :, 0],
            "uav_positions": records.uav_positions[0],
            "pcrb_trace": records.pcrb_trace[0],
        }
        summary["first_episode"] = {  # 6 significant digits: a figure's data, not a result's
            key: np.vectorize(lambda v: float(f"{v:.6g}"))(value).tolist()
            for key, value in first.items()
        }
    return summary


def training_overlap(seed: int, episodes: int, seeds: Sequence[int] = HELDOUT_SEEDS) -> set[int]:
    """The held-out seeds that a run with ``seed`` trained on in its first ``episodes``."""
    return {episode_seed(seed, k) for k in range(episodes)} & set(seeds)


def validator(cfg: SystemConfig, episodes: int) -> Validator:
    """Scores a training snapshot's deterministic actors in ``cfg`` on ``episodes``
    validation episodes (seeds 20000, 20001, ...): mean trace(PCRB), violation rate, return."""
    seeds = list(range(FIRST_VALIDATION_SEED, FIRST_VALIDATION_SEED + episodes))

    def score(snapshot: dict) -> dict[str, float]:
        records = rollout(LearnedPolicy(snapshot, "validation", cfg), cfg, len(seeds), seeds)
        return {
            "pcrb_trace": float(records.pcrb_trace.mean()),
            "violation_rate": records.violation_rate(cfg.gamma_min),
            "return": records.mean_return,
        }

    return score
