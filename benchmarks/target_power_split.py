"""Where the K-target gain comes from: mpc-zf with its target beams' power re-split, against
the learned policy, on the held-out episodes.

Run: ``.venv/bin/python benchmarks/target_power_split.py [--scenario two-targets] [--n-uavs 4]
[--weights 0 0.5 1 1.5] [--learned res-happo-k2-n4]``. mpc-zf gives the K target beams equal
shares of the power its UAV beams leave; here the last target's beam gets e^w times the
share of each other target's beam (the UAV beams keep their power, so the communication
constraint is what mpc-zf planned for), for each ``--weights`` w. Every policy plays the 20
held-out episodes (seeds 10000..10019) and the table gives the mean trace(PCRB) with its
95 % CI, each target's mean trace, the violation rate and each target beam's mean share of P.
"""

from __future__ import annotations

import argparse

import numpy as np

from swarm_isac.config import SystemConfig, load_config
from swarm_isac.env import Observation
from swarm_isac.experiments.heldout import HELDOUT_SEEDS
from swarm_isac.experiments.rollout import rollout, summarise
from swarm_isac.policies import load
from swarm_isac.policies.planner import PlannerPolicy


class SplitPlanner(PlannerPolicy):
    """mpc-zf whose last target beam gets e^weight times each other target beam's share of
    the power the target beams hold together."""

    def __init__(self, cfg: SystemConfig, weight: float) -> None:
        super().__init__(cfg)
        self.name = f"mpc-zf, last target beam x e^{weight:g}"
        self.weight = weight

    def beams(self, obs: Observation, waypoints: np.ndarray) -> np.ndarray:
        beams = super().beams(obs, waypoints)
        n = self.cfg.n_uavs
        powers = (np.abs(beams[..., n:]) ** 2).sum(axis=-2)  # (B, K)
        share = np.ones(self.cfg.n_targets)
        share[-1] = np.exp(self.weight)
        wanted = powers.sum(axis=-1, keepdims=True) * share / share.sum()
        scale = np.sqrt(wanted / np.maximum(powers, 1e-300))
        return np.concatenate([beams[..., :n], beams[..., n:] * scale[:, None, :]], axis=-1)


def beam_shares(policy, cfg: SystemConfig) -> np.ndarray:
    """Each target beam's mean share of P over the held-out episodes, (K,)."""
    from swarm_isac.env import IsacCore

    core = IsacCore(cfg, batch=len(HELDOUT_SEEDS), seed=list(HELDOUT_SEEDS))
    policy.reset(HELDOUT_SEEDS[0])
    obs, shares = core.observation(), []
    for _ in range(cfg.slots):
        action = policy.act(obs)
        res = core.step(action.waypoints, action.beams)
        shares.append((np.abs(res.beams[..., cfg.n_uavs :]) ** 2).sum(axis=-2) / cfg.power_w)
        obs = core.observation()
    return np.mean(shares, axis=(0, 1))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="two-targets")
    parser.add_argument("--n-uavs", type=int, default=4)
    parser.add_argument("--weights", type=float, nargs="+", default=[0.0, 0.5, 1.0, 1.5])
    parser.add_argument("--learned", nargs="*", default=["res-happo-k2-n4"])
    args = parser.parse_args()
    cfg = load_config(None, [f"n_uavs={args.n_uavs}"], scenario=args.scenario)
    if cfg.n_targets < 2:
        parser.error(f"scenario {args.scenario}: needs two or more targets")
    policies = [SplitPlanner(cfg, w) for w in args.weights]
    policies += [load(name, cfg, HELDOUT_SEEDS[0]) for name in args.learned]
    print(f"{args.scenario}, N = {args.n_uavs}, seeds {HELDOUT_SEEDS[0]}..{HELDOUT_SEEDS[-1]}")
    print("| policy | mean trace(PCRB) [95 % CI] | per target | violations | target beams' share |")
    print("|---|---|---|---|---|")
    for policy in policies:
        records = rollout(policy, cfg, len(HELDOUT_SEEDS), list(HELDOUT_SEEDS))
        s = summarise(records, cfg, policy.name, HELDOUT_SEEDS[0])
        lo, hi = s["mean_pcrb_trace_ci95"]
        per_target = ", ".join(f"{v:.4g}" for v in s["per_target_mean_pcrb_trace"])
        shares = ", ".join(f"{v:.3f}" for v in beam_shares(policy, cfg))
        print(
            f"| {policy.name} | {s['mean_pcrb_trace']:.4g} [{lo:.4g}, {hi:.4g}] | {per_target} "
            f"| {s['violation_rate']:.2%} | {shares} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
