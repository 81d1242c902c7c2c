"""PettingZoo ``ParallelEnv`` of the paper's system: ``swarm_isac.env.parallel_env()``.

One environment (batch 1) of ``IsacVectorEnv``; agents ``uav_0 .. uav_{N-1}`` and ``bs``
share the team reward of eq. Reward; the episode is truncated after T slots.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from swarm_isac.config import SystemConfig, build_config
from swarm_isac.env.features import FEATURE_BOUND
from swarm_isac.env.vector import IsacVectorEnv, agent_names, beam_decoder


class IsacParallelEnv(ParallelEnv):
    """The multi-UAV ISAC system as a PettingZoo parallel environment.

    Observation spaces: Box(-10, 10, (4N + 7,)); UAV action spaces Box(-1, 1, (3,)) (the
    unit ball maps to the Delta u_max ball; larger values are clipped radially); BS action
    space Box(-1, 1, (D,)) of Kronecker factors or raw beams (any real values are accepted,
    the beams are power-normalised).
    """

    metadata = {"name": "swarm_isac_v0", "render_modes": []}

    def __init__(
        self, cfg: SystemConfig, kronecker: bool = True, qr: bool = True, rank: int = 2
    ) -> None:
        self._vec = IsacVectorEnv(cfg, 1, beam_decoder(cfg, kronecker, qr, rank), autoreset=False)
        self.possible_agents = agent_names(cfg.n_uavs)
        self.agents: list[str] = []
        self.observation_spaces = {
            a: spaces.Box(-FEATURE_BOUND, FEATURE_BOUND, (d,), np.float32)
            for a, d in zip(self.possible_agents, self._vec.obs_dims, strict=True)
        }
        self.action_spaces = {
            a: spaces.Box(-1.0, 1.0, (d,), np.float32)
            for a, d in zip(self.possible_agents, self._vec.act_dims, strict=True)
        }
        self.state_space = spaces.Box(
            -FEATURE_BOUND, FEATURE_BOUND, (self._vec.state_dim,), np.float32
        )
        self._state = np.zeros(self._vec.state_dim, dtype=np.float32)

    def observation_space(self, agent: str) -> spaces.Box:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        return self.action_spaces[agent]

    def state(self) -> np.ndarray:
        """Eq. State as a (4N + 8,) float32 vector."""
        return self._state

    def reset(
        self, seed: int | None = None, options: dict | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict]]:
        obs, state = self._vec.reset(seed)
        self.agents = list(self.possible_agents)
        self._state = state[0]
        return self._per_agent(obs), {a: {} for a in self.agents}

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        if not self.agents:
            raise RuntimeError("episode over: call reset()")
        raw = [np.asarray(actions[a], dtype=float).reshape(1, -1) for a in self.possible_agents]
        obs, state, reward, done, info = self._vec.step(raw)
        self._state = state[0]
        observations = self._per_agent(obs)
        rewards = {a: float(reward[0]) for a in self.agents}
        terminations = {a: False for a in self.agents}
        truncations = {a: bool(done) for a in self.agents}
        infos = {a: {k: float(v[0]) for k, v in info.items()} for a in self.agents}
        if done:
            self.agents = []
        return observations, rewards, terminations, truncations, infos

    def _per_agent(self, obs: list[np.ndarray]) -> dict[str, np.ndarray]:
        return {a: o[0] for a, o in zip(self.possible_agents, obs, strict=True)}


def parallel_env(
    config: SystemConfig | None = None,
    kronecker: bool = True,
    qr: bool = True,
    rank: int = 2,
    **overrides: Any,
) -> IsacParallelEnv:
    """The paper's system as a PettingZoo ``ParallelEnv``.

    config: a SystemConfig (default: the paper's Table SystemParameters); overrides: system
    keys, e.g. ``parallel_env(n_uavs=4, fading=False)``; kronecker / qr / rank: the BS action
    decoding (C-HAPPO: both on, r = 2).
    """
    base = config.model_dump() if config is not None else {}
    return IsacParallelEnv(build_config(base, overrides), kronecker, qr, rank)
