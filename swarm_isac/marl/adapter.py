"""Train on any PettingZoo ``ParallelEnv`` with Box spaces: B copies stepped in lockstep.

The team reward is the mean of the agents' rewards; the global state is ``env.state()``
when the env provides one, else the concatenated observations. Actions are clipped to each
agent's Box before stepping (the Gaussian's log-probability is of the unclipped sample, as
in CleanRL). Every copy must end its episode at the same step (a fixed horizon, e.g. MPE's
``max_cycles``); the episode ends when all agents are done.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv


class ParallelEnvAdapter:
    """``VecMultiAgentEnv`` over ``n_envs`` copies made by ``make_env``."""

    def __init__(self, make_env: Callable[[], ParallelEnv], n_envs: int) -> None:
        self.envs = [make_env() for _ in range(n_envs)]
        self.n_envs = n_envs
        env = self.envs[0]
        self.agents = list(env.possible_agents)
        for a in self.agents:
            for space in (env.observation_space(a), env.action_space(a)):
                if not isinstance(space, spaces.Box) or len(space.shape) != 1:
                    raise ValueError(f"agent {a}: needs flat Box spaces, got {space}")
        self.obs_dims = [env.observation_space(a).shape[0] for a in self.agents]
        self.act_dims = [env.action_space(a).shape[0] for a in self.agents]
        self._low = [env.action_space(a).low for a in self.agents]
        self._high = [env.action_space(a).high for a in self.agents]
        env.reset(seed=0)
        self._has_state = _has_state(env)
        self.state_dim = (
            int(np.asarray(env.state()).size) if self._has_state else sum(self.obs_dims)
        )

    def _arrays(self, obs: list[dict]) -> tuple[list[np.ndarray], np.ndarray]:
        per_agent = [
            np.stack([o[a] for o in obs]).astype(np.float32).reshape(self.n_envs, -1)
            for a in self.agents
        ]
        if self._has_state:
            state = np.stack([np.asarray(e.state(), np.float32).ravel() for e in self.envs])
        else:
            state = np.concatenate(per_agent, axis=1)
        return per_agent, state

    def reset(self, seed: int | None) -> tuple[list[np.ndarray], np.ndarray]:
        """Reset copy i with seed + i (or unseeded)."""
        obs = [e.reset(seed=None if seed is None else seed + i)[0] for i, e in enumerate(self.envs)]
        self._last = obs
        return self._arrays(obs)

    def step(
        self, actions: list[np.ndarray]
    ) -> tuple[list[np.ndarray], np.ndarray, np.ndarray, bool, dict[str, np.ndarray]]:
        rewards, ended, obs = np.zeros(self.n_envs), [], []
        for i, env in enumerate(self.envs):
            act = {
                a: np.clip(actions[k][i], self._low[k], self._high[k]).astype(np.float32)
                for k, a in enumerate(self.agents)
            }
            o, r, term, trunc, _ = env.step(act)
            rewards[i] = np.mean([r[a] for a in self.agents])
            ended.append(all(term[a] or trunc[a] for a in self.agents))
            obs.append({a: o.get(a, self._last[i][a]) for a in self.agents})
        if any(ended) and not all(ended):
            raise ValueError("external env: the copies' episodes must end at the same step")
        self._last = obs
        per_agent, state = self._arrays(obs)
        return per_agent, state, rewards, all(ended), {}


def _has_state(env: ParallelEnv) -> bool:
    try:
        env.state()
    except (AttributeError, NotImplementedError):
        return False
    return True
