"""The trainable parts of a run (actors, critic, optimisers, value normaliser) and how they
play an episode of a vector env."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import torch

from swarm_isac.config import TrainingConfig
from swarm_isac.marl.happo import Rollout
from swarm_isac.marl.networks import Critic, ValueNorm
from swarm_isac.policies.actor import Actor


class VecMultiAgentEnv(Protocol):
    """What the trainer needs of an environment: B synchronous episodes, one array per agent.

    reset(seed) -> (obs list of (B, d_i), state (B, d_s)); step(actions list of (B, a_i)) ->
    (obs, state, reward (B,), done, info dict of (B,) arrays averaged into the metrics).
    """

    n_envs: int
    agents: list[str]
    obs_dims: list[int]
    act_dims: list[int]
    state_dim: int

    def reset(self, seed: int | None) -> tuple[list[np.ndarray], np.ndarray]: ...

    def step(
        self, actions: list[np.ndarray]
    ) -> tuple[list[np.ndarray], np.ndarray, np.ndarray, bool, dict[str, np.ndarray]]: ...


@dataclass
class Learner:
    """One actor per agent, the centralised critic, their Adam optimisers, the value norm."""

    actors: list[Actor]
    critic: Critic
    actor_opts: list[torch.optim.Optimizer]
    critic_opt: torch.optim.Optimizer
    value_norm: ValueNorm | None

    @classmethod
    def build(
        cls, obs_dims: list[int], act_dims: list[int], state_dim: int, cfg: TrainingConfig
    ) -> Learner:
        actors = [
            Actor(o, a, cfg.hidden_sizes, cfg.log_std_init)
            for o, a in zip(obs_dims, act_dims, strict=True)
        ]
        critic = Critic(state_dim, cfg.hidden_sizes)
        return cls(
            actors,
            critic,
            [torch.optim.Adam(a.parameters(), lr=cfg.lr, eps=1e-5) for a in actors],
            torch.optim.Adam(critic.parameters(), lr=cfg.lr, eps=1e-5),
            ValueNorm() if cfg.value_norm else None,
        )

    def value(self, state: np.ndarray) -> torch.Tensor:
        """V(s) in return units, (B,)."""
        v = self.critic(torch.as_tensor(state))
        return v if self.value_norm is None else self.value_norm.denormalize(v)

    @torch.no_grad()
    def collect(
        self, env: VecMultiAgentEnv, seed: int, gen: torch.Generator
    ) -> tuple[Rollout, dict[str, float]]:
        """Play one episode of every env with sampled actions. Returns the rollout and the
        means of the env's info entries over envs and steps."""
        obs, state = env.reset(seed)
        rec: dict[str, list] = {"obs": [], "act": [], "logp": [], "state": [], "v": [], "r": []}
        infos: dict[str, list[np.ndarray]] = {}
        done = False
        while not done:
            o = [torch.as_tensor(x) for x in obs]
            dists = [actor.dist(x) for actor, x in zip(self.actors, o, strict=True)]
            acts = [d.mean + d.stddev * torch.randn(d.mean.shape, generator=gen) for d in dists]
            rec["obs"].append(o)
            rec["act"].append(acts)
            rec["logp"].append([d.log_prob(a).sum(-1) for d, a in zip(dists, acts, strict=True)])
            rec["state"].append(torch.as_tensor(state))
            rec["v"].append(self.value(state))
            obs, state, reward, done, info = env.step([a.numpy() for a in acts])
            rec["r"].append(torch.as_tensor(reward, dtype=torch.float32))
            for k, val in info.items():
                infos.setdefault(k, []).append(np.asarray(val))

        def per_agent(key: str) -> list[torch.Tensor]:
            return [torch.stack(x) for x in zip(*rec[key], strict=True)]

        rollout = Rollout(
            per_agent("obs"),
            per_agent("act"),
            per_agent("logp"),
            torch.stack(rec["state"]),
            torch.stack(rec["v"]),
            torch.stack(rec["r"]),
        )
        return rollout, {k: float(np.mean(v)) for k, v in infos.items()}

    def state_dict(self) -> dict[str, Any]:
        return {
            "actors": [a.state_dict() for a in self.actors],
            "critic": self.critic.state_dict(),
            "actor_opts": [o.state_dict() for o in self.actor_opts],
            "critic_opt": self.critic_opt.state_dict(),
            "value_norm": None if self.value_norm is None else self.value_norm.state_dict(),
        }

    def load_state_dict(self, data: dict[str, Any]) -> None:
        for module, sd in zip(self.actors, data["actors"], strict=True):
            module.load_state_dict(sd)
        for opt, sd in zip(self.actor_opts, data["actor_opts"], strict=True):
            opt.load_state_dict(sd)
        self.critic.load_state_dict(data["critic"])
        self.critic_opt.load_state_dict(data["critic_opt"])
        if self.value_norm is not None:
            self.value_norm.load_state_dict(data["value_norm"])
