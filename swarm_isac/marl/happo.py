"""HAPPO (Zhong et al. 2024) as the paper's Section IV-B states it, CleanRL style.

One update per episode of B parallel environments x T slots:
1. GAE advantages from the centralised critic (eq. DiscountReturn, gamma, lambda).
2. M^1 = A-hat; the agents in a fresh random order; each agent maximises the clipped
   surrogate weighted by M (eq. ActorUpdate, eq. Truncating), then M is multiplied by its
   ratio pi_new / pi_old, detached (eq. IterativeEquation).
3. The critic regresses the (normalised) returns with a Huber loss (eq. CriticUpdate).
Tensors are [T, B] (steps, envs) until flattened into a batch of T*B samples.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from swarm_isac.config import TrainingConfig
from swarm_isac.marl.networks import Critic, ValueNorm
from swarm_isac.policies.actor import Actor


class TrainingDiverged(ValueError):
    """A loss became non-finite (printed as one line by the CLI)."""


@dataclass
class Rollout:
    """One episode of B environments: obs[i] (T, B, d_i), actions[i] (T, B, a_i),
    logprobs[i] (T, B) per agent i; states (T, B, d_s); values (T, B) V(s_t) in return
    units; rewards (T, B). The episode ends after slot T (finite horizon: no bootstrap)."""

    obs: list[torch.Tensor]
    actions: list[torch.Tensor]
    logprobs: list[torch.Tensor]
    states: torch.Tensor
    values: torch.Tensor
    rewards: torch.Tensor


def gae(
    rewards: torch.Tensor, values: torch.Tensor, gamma: float, lam: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """Generalised advantage estimation over a finished episode; rewards, values (T, B).

    Returns (advantages, returns = advantages + values), both (T, B); V after T is 0.
    """
    t_len = rewards.shape[0]
    adv = torch.zeros_like(rewards)
    last = torch.zeros_like(rewards[0])
    for t in reversed(range(t_len)):
        next_value = values[t + 1] if t + 1 < t_len else torch.zeros_like(values[t])
        delta = rewards[t] + gamma * next_value - values[t]
        last = delta + gamma * lam * last
        adv[t] = last
    return adv, adv + values


def clipped_surrogate(
    logp_new: torch.Tensor,
    logp_old: torch.Tensor,
    weighted_adv: torch.Tensor,
    clip_eps: float,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Eq. ActorUpdate as a loss: -mean(min(r M, clip(r, 1 +- eps) M)), r = pi_new / pi_old.

    weighted_adv: M^n = A-hat times the earlier agents' ratios. All shapes (S,). Returns
    (loss, ratio).
    """
    ratio = (logp_new - logp_old).exp()
    surr = torch.min(ratio * weighted_adv, ratio.clamp(1 - clip_eps, 1 + clip_eps) * weighted_adv)
    return -surr.mean(), ratio


def explained_variance(pred: torch.Tensor, target: torch.Tensor) -> float:
    """1 - Var[target - pred] / Var[target] (nan when the target is constant)."""
    var = target.var()
    return float("nan") if var == 0 else float(1 - (target - pred).var() / var)


def flat(x: torch.Tensor) -> torch.Tensor:
    """[T, B, ...] -> [T*B, ...]."""
    return x.reshape(-1, *x.shape[2:])


def _minibatches(n: int, count: int, gen: torch.Generator) -> list[torch.Tensor]:
    return list(torch.randperm(n, generator=gen).chunk(count))


def update_actor(
    actor: Actor,
    opt: torch.optim.Optimizer,
    obs: torch.Tensor,
    actions: torch.Tensor,
    logp_old: torch.Tensor,
    weighted_adv: torch.Tensor,
    cfg: TrainingConfig,
    gen: torch.Generator,
) -> dict[str, float]:
    """PPO epochs of one agent on its clipped surrogate; obs (S, d), actions (S, a), the rest
    (S,). Stops after the epoch in which approx-KL exceeds ``cfg.target_kl`` (CleanRL's
    flag). Returns approx-KL (last mini-batch), clip fraction and entropy."""
    clip_fracs, approx_kl, entropy = [], 0.0, 0.0
    for _ in range(cfg.ppo_epochs):
        for idx in _minibatches(obs.shape[0], cfg.num_minibatches, gen):
            dist = actor.dist(obs[idx])
            logp = dist.log_prob(actions[idx]).sum(-1)
            loss, ratio = clipped_surrogate(logp, logp_old[idx], weighted_adv[idx], cfg.clip_eps)
            ent = dist.entropy().sum(-1).mean()
            if not torch.isfinite(loss):
                raise TrainingDiverged(
                    "training diverged (non-finite actor loss); try a smaller lr or target_kl"
                )
            opt.zero_grad()
            (loss - cfg.entropy_coef * ent).backward()
            nn.utils.clip_grad_norm_(actor.parameters(), cfg.max_grad_norm)
            opt.step()
            with torch.no_grad():
                log_ratio = logp - logp_old[idx]
                approx_kl = float(((log_ratio.exp() - 1) - log_ratio).mean())
                clip_fracs.append(float(((ratio - 1).abs() > cfg.clip_eps).float().mean()))
                entropy = float(ent)
        if cfg.target_kl is not None and approx_kl > cfg.target_kl:
            break
    return {"approx_kl": approx_kl, "clip_frac": float(np.mean(clip_fracs)), "entropy": entropy}


def sequential_actor_updates(
    actors: list[Actor],
    opts: list[torch.optim.Optimizer],
    obs: list[torch.Tensor],
    actions: list[torch.Tensor],
    logp_old: list[torch.Tensor],
    advantages: torch.Tensor,
    order: list[int],
    cfg: TrainingConfig,
    gen: torch.Generator,
) -> tuple[list[torch.Tensor], list[dict[str, float]]]:
    """HAPPO's sequential scheme: agent order[k] is trained on M = A * prod_{j<k} r_{order[j]}
    (eq. IterativeEquation), each r evaluated after that agent's update and detached.

    All tensors flattened to S samples. Returns (the M used by each agent, in ``order``;
    the per-agent stats).
    """
    factor = torch.ones_like(advantages)
    used, stats = [], []
    for i in order:
        used.append(factor.clone())
        stats.append(
            update_actor(
                actors[i], opts[i], obs[i], actions[i], logp_old[i], factor * advantages, cfg, gen
            )
        )
        with torch.no_grad():
            factor = factor * (actors[i].log_prob(obs[i], actions[i]) - logp_old[i]).exp()
    return used, stats


def update_critic(
    critic: Critic,
    opt: torch.optim.Optimizer,
    states: torch.Tensor,
    targets: torch.Tensor,
    cfg: TrainingConfig,
    gen: torch.Generator,
) -> float:
    """Eq. CriticUpdate with a Huber loss on (normalised) returns; states (S, d_s), targets
    (S,). Returns the last mini-batch's loss."""
    loss = torch.zeros(())
    for _ in range(cfg.ppo_epochs):
        for idx in _minibatches(states.shape[0], cfg.num_minibatches, gen):
            pred = critic(states[idx])
            loss = nn.functional.huber_loss(pred, targets[idx], delta=cfg.huber_delta)
            opt.zero_grad()
            loss.backward()
            nn.utils.clip_grad_norm_(critic.parameters(), cfg.max_grad_norm)
            opt.step()
    return float(loss.detach())


def happo_update(
    actors: list[Actor],
    critic: Critic,
    actor_opts: list[torch.optim.Optimizer],
    critic_opt: torch.optim.Optimizer,
    value_norm: ValueNorm | None,
    batch: Rollout,
    cfg: TrainingConfig,
    gen: torch.Generator,
) -> dict[str, float]:
    """One HAPPO update from an episode; returns the logged statistics (approx-KL and clip
    fraction averaged over agents, value loss, explained variance)."""
    advantages, returns = gae(batch.rewards, batch.values, cfg.gamma, cfg.gae_lambda)
    adv = flat(advantages)
    if cfg.adv_norm:
        adv = (adv - adv.mean()) / (adv.std() + 1e-8)
    order = torch.randperm(len(actors), generator=gen).tolist()
    _, stats = sequential_actor_updates(
        actors,
        actor_opts,
        [flat(o) for o in batch.obs],
        [flat(a) for a in batch.actions],
        [flat(lp) for lp in batch.logprobs],
        adv,
        order,
        cfg,
        gen,
    )
    targets = flat(returns)
    if value_norm is not None:
        value_norm.update(targets)
        targets = value_norm.normalize(targets)
    value_loss = update_critic(critic, critic_opt, flat(batch.states), targets, cfg, gen)
    return {
        "approx_kl": float(np.mean([s["approx_kl"] for s in stats])),
        "clip_frac": float(np.mean([s["clip_frac"] for s in stats])),
        "entropy": float(np.mean([s["entropy"] for s in stats])),
        "value_loss": value_loss,
        "explained_var": explained_variance(flat(batch.values), flat(returns)),
    }
