"""The batched multi-agent environment used for training: B synchronous episodes of T slots.

Agents ``uav_0 .. uav_{N-1}`` and ``bs``; every agent's observation is eq. Observation, the
critic's input eq. State (``env.features``). Raw actions are decoded by ``env.decoders``
(speed mapping + safety projection; Kronecker / raw W, QR, power normalisation) and played
by ``IsacCore``. All B episodes have the same length T, so an episode ends for all of them
at once; with ``autoreset`` (the default) the step that ends it already returns the first
observation of the next episode (each environment's next episode of its own seed) and keeps
the last one in ``final_obs`` / ``final_state``. ``reset(seed)`` takes one seed for the
batch or one per environment (``env.seeding``).
"""

from __future__ import annotations

import numpy as np

from swarm_isac.config import SystemConfig
from swarm_isac.env.core import IsacCore, Observation, fly_filter, safety_limits
from swarm_isac.env.decoders import BeamDecoder, ResidualDecoder
from swarm_isac.env.features import (
    ObservationKind,
    observation_dim,
    observation_vector,
    state_dim,
    state_vector,
)
from swarm_isac.env.safety import SafetyLimits
from swarm_isac.env.seeding import Seeds

ActionDecoder = BeamDecoder | ResidualDecoder


def agent_names(n_uavs: int) -> list[str]:
    """['uav_0', .., 'uav_{N-1}', 'bs']: the UAV agents first, the BS agent last."""
    return [f"uav_{n}" for n in range(n_uavs)] + ["bs"]


def decode_actions(
    obs: Observation, actions: list[np.ndarray], limits: SafetyLimits, decoder: ActionDecoder
) -> tuple[np.ndarray, np.ndarray]:
    """Raw per-agent actions [uav_0 (B, 3), .., bs (B, D)] -> (safe waypoints (B, N, 3) m,
    power-normalised beams (B, M, N+K)). Training and the learned policy both decode here."""
    raw_uav = np.stack(actions[:-1], axis=1).astype(float)
    return decoder.decode(obs, raw_uav, actions[-1], limits)


def beam_decoder(cfg: SystemConfig, kronecker: bool, qr: bool, rank: int) -> BeamDecoder:
    """The BS decoder for this system and method flags."""
    return BeamDecoder(cfg.mx, cfg.my, cfg.n_beams, kronecker, qr, rank, cfg.power_w)


class IsacVectorEnv:
    """B environments of the paper's system, one observation/action array per agent.

    obs: list over agents of (B, observation_dim) float32 (eq. Observation, or with the
    geometry features); state: (B, state_dim) float32; actions: list
    over agents of (B, 3) for each UAV and (B, decoder.action_dim) for the BS; reward (B,).
    """

    def __init__(
        self,
        cfg: SystemConfig,
        n_envs: int,
        decoder: ActionDecoder,
        autoreset: bool = True,
        observation: ObservationKind = "paper",
    ) -> None:
        self.n_envs = n_envs
        self.observation = observation
        self.decoder = decoder
        self.autoreset = autoreset
        self.final_obs: list[np.ndarray] | None = None
        self.final_state: np.ndarray | None = None
        self.agents = agent_names(cfg.n_uavs)
        n, k = cfg.n_uavs, cfg.n_targets
        self.obs_dims = [observation_dim(n, observation, k)] * (n + 1)
        self.act_dims = [3] * n + [decoder.action_dim]
        self.state_dim = state_dim(n, observation, k)
        self.set_config(cfg)

    def set_config(self, cfg: SystemConfig) -> None:
        """Use ``cfg`` from the next ``reset`` on (the curriculum changes gamma_min and kappas).

        The array, N and T must stay those the decoder and the networks were built for.
        """
        if cfg.n_beams != self.decoder.n_beams or (cfg.mx, cfg.my) != (
            self.decoder.mx,
            self.decoder.my,
        ):
            raise ValueError(
                "set_config: n_uavs, the number of targets, mx and my cannot change during training"
            )
        self.cfg = cfg
        self.bs = np.asarray(cfg.bs_position_m, dtype=float)
        self.limits = safety_limits(cfg)
        self.core = IsacCore(cfg, batch=self.n_envs, seed=None)

    def _vectors(self, obs: Observation) -> tuple[list[np.ndarray], np.ndarray]:
        o = observation_vector(obs, self.bs, self.observation)
        s = state_vector(obs, self.core.truth, self.bs, self.cfg.slots, self.observation)
        return [o] * len(self.agents), s

    def reset(self, seed: Seeds) -> tuple[list[np.ndarray], np.ndarray]:
        """Start B new episodes; returns (per-agent observations, global state).

        seed: an int for the batch, B ints (one per environment), or None (each
        environment's next episode of the seeds given last)."""
        self._obs = self.core.reset(seed)
        return self._vectors(self._obs)

    def step(
        self, actions: list[np.ndarray]
    ) -> tuple[list[np.ndarray], np.ndarray, np.ndarray, bool, dict[str, np.ndarray]]:
        """Play one slot. Returns (observations, state, reward (B,), done, info) with info
        ``pcrb_trace`` (B,) rho_t and ``violation_rate`` (B,) share of UAVs under gamma_min.
        When ``done`` and ``autoreset``, observations and state are the next episode's first
        and the episode's last are in ``final_obs`` and ``final_state``."""
        waypoints, beams = decode_actions(self._obs, actions, self.limits, self.decoder)
        if self._obs.keep_out is not None:  # the standoff, kept where the UAVs fly
            waypoints = fly_filter(self.cfg, self._obs, waypoints, self.limits)
        res = self.core.step(waypoints, beams)
        self._obs = self.core.observation()
        obs, state = self._vectors(self._obs)
        if res.done and self.autoreset:
            self.final_obs, self.final_state = obs, state
            obs, state = self.reset(None)
        info = {"pcrb_trace": res.pcrb_trace, "violation_rate": res.violations.mean(axis=1)}
        return obs, state, res.reward, res.done, info
