"""``ga``: a genetic algorithm over each slot's action with a model-based one-step fitness.

Genome of one environment (length 3N + 4(N+K)): the raw UAV moves (N, 3), mapped into the
Delta u_max ball and through the safety filter as a learned UAV action is; and for each beam
j in [w_1..w_N, w_t1..w_tK] a pointing offset (3,) in units of 5 m from its nominal point
(UAV j, or the predicted target for a target beam) plus a power logit. Beam j is the
maximum-ratio beam a(p_j + offset_j) / sqrt(M) with power P softmax(logits)_j.

Fitness (the paper's eq. Reward, one slot ahead, line of sight, at the EKF's predicted
targets): -lambda_s rho_next + lambda_c sum_n r_n^c, where rho_next is the objective over
the targets' trace(PCRB_next) and each PCRB_next one ``pcrb_step`` from the policy's own
PCRB recursion (started at M_0 and advanced with the chosen action's modelled CRB each
slot). Population 24, 8 generations, tournament selection,
uniform crossover, Gaussian mutation, 2 elites; the all-zero genome (hover, nominal
pointing, even powers) is always in the first generation. Numpy only.
"""

from __future__ import annotations

import numpy as np

from swarm_isac.config import SystemConfig
from swarm_isac.env.core import Action, Observation, objective, safety_limits, slot_reward
from swarm_isac.env.decoders import decode_waypoints
from swarm_isac.isac import evaluate_links, steering_vector
from swarm_isac.policies.model_based import ModelledPcrb, line_of_sight

OFFSET_SCALE_M = 5.0


class GeneticPolicy:
    """Per-slot GA (see module doc); ``population`` x ``generations`` model evaluations."""

    name = "ga"

    def __init__(
        self,
        cfg: SystemConfig,
        seed: int | None = None,
        population: int = 24,
        generations: int = 8,
        mutation: float = 0.3,
        elites: int = 2,
    ) -> None:
        self.cfg = cfg
        self.population, self.generations = population, generations
        self.mutation, self.elites = mutation, elites
        self.limits = safety_limits(cfg)
        self.model = ModelledPcrb(cfg)
        self.reset(seed)

    def reset(self, seed: int | None = None) -> None:
        self.rng = np.random.default_rng(seed)
        self.model.pcrb = None

    @property
    def genome_length(self) -> int:
        return 3 * self.cfg.n_uavs + 4 * self.cfg.n_beams

    def _decode(self, obs: Observation, genomes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """genomes (B, P, G) -> waypoints (B*P, N, 3) m and beams (B*P, M, N+K)."""
        cfg, n = self.cfg, self.cfg.n_uavs
        b, p, _ = genomes.shape
        flat = genomes.reshape(b * p, -1)
        prev = np.repeat(obs.uav_positions, p, axis=0)
        waypoints = decode_waypoints(prev, flat[:, : 3 * n].reshape(-1, n, 3), self.limits)
        beam_genes = flat[:, 3 * n :].reshape(-1, cfg.n_beams, 4)
        target = np.repeat(obs.target_estimate[..., :3], p, axis=0)
        nominal = np.concatenate([waypoints, target], axis=1)  # (B*P, N+K, 3)
        points = nominal + OFFSET_SCALE_M * beam_genes[..., :3]
        a = steering_vector(points, self.model.bs, cfg.mx, cfg.my)  # (B*P, N+K, M)
        logits = beam_genes[..., 3]
        powers = np.exp(logits - logits.max(axis=-1, keepdims=True))
        powers = cfg.power_w * powers / powers.sum(axis=-1, keepdims=True)
        beams = np.swapaxes(a, 1, 2) * np.sqrt(powers / cfg.n_antennas)[:, None, :]
        return waypoints, beams

    def _fitness(self, obs: Observation, genomes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One-step modelled reward (B, P) and the PCRBs it implies (B, P, K, 6, 6)."""
        b, p, _ = genomes.shape
        waypoints, beams = self._decode(obs, genomes)
        zeta = np.repeat(obs.target_estimate, p, axis=0)
        los = line_of_sight(self.cfg, b * p)
        links = evaluate_links(self.cfg, waypoints, zeta[..., :3], beams, los)
        pcrb = self.model.step(np.repeat(self.model.pcrb, p, axis=0), zeta, links.crb_fused)
        rho = objective(np.trace(pcrb, axis1=-2, axis2=-1), self.cfg)
        reward = slot_reward(rho, links.sinr_comm, self.cfg)
        return reward.reshape(b, p), pcrb.reshape(b, p, *pcrb.shape[1:])

    def act(self, obs: Observation) -> Action:
        b = obs.uav_positions.shape[0]
        self.model.start(obs)
        pop = self.rng.normal(0.0, 0.5, (b, self.population, self.genome_length))
        pop[:, 0] = 0.0
        fit, _ = self._fitness(obs, pop)
        rows = np.arange(b)[:, None]
        for _ in range(self.generations):
            order = np.argsort(-fit, axis=1)
            elite = pop[rows, order[:, : self.elites]]
            n_child = self.population - self.elites
            i, j = self.rng.integers(0, self.population, (2, b, 2, n_child))
            wide = rows[:, :, None]
            parents = np.where(fit[wide, i] > fit[wide, j], i, j)  # (B, 2, children)
            mum, dad = pop[rows, parents[:, 0]], pop[rows, parents[:, 1]]
            mask = self.rng.random(mum.shape) < 0.5
            child = np.where(mask, mum, dad)
            child = child + self.mutation * self.rng.standard_normal(child.shape)
            pop = np.concatenate([elite, child], axis=1)
            fit, _ = self._fitness(obs, pop)
        best = np.argmax(fit, axis=1)
        chosen = pop[np.arange(b), best][:, None, :]
        _, pcrb = self._fitness(obs, chosen)
        self.model.pcrb = pcrb[:, 0]
        waypoints, beams = self._decode(obs, chosen)
        return Action(waypoints, beams)
