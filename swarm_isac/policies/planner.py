"""``mpc-zf``: a receding-horizon planner over the UAV waypoints, with hover-zf's beams.

Each slot it plans ``horizon`` slots ahead and flies the first. A candidate gives every UAV
a straight leg: one displacement (N, 3) in the Delta u_max ball, repeated each slot of the
horizon through the safety filter (speed, separation, altitude floor). The target is taken
to move as the EKF predicts (constant velocity from zeta_{t|t-1}). The UAVs fly each leg's
waypoints as ``vehicle_response`` has them (ideal: at each at once), from the velocities
they report; the waypoints keep the target standoff about each predicted target, and a plan
whose vehicles would fly inside it counts as one that breaks the constraint. At each planned
slot the UAVs get the model's zero-forcing beams with the power control of hover-zf
(gamma_min plus ``margin_db`` on line of sight), and the fused CRB these give on line of
sight drives the PCRB recursion (eq. PCRB, started from the planner's own PCRB, as the GA
keeps it). The cost is the sum over the horizon of the objective over the targets'
trace(PCRB) (K targets: their sum, or the largest; the approach step is approach-zf's, UAVs
assigned round robin); a candidate whose first slot cannot meet the communication constraint
is out, and each later slot where it cannot adds ``INFEASIBLE_COST``. The candidates come
from a cross-entropy search (``iterations`` rounds of ``candidates`` legs per environment,
refitted to the best ``elites``) that always holds hovering and approach-zf's step; its
standard-normal draws are one fixed table (``seed``), the same for every environment and
slot, so the planner is deterministic and an environment's plan depends on its own
observation alone, whatever else is in the batch. Where no first slot is feasible, the UAVs
back off toward their start positions, as approach-zf's do. Everything is batched over
environments and candidates: the model is ``isac.evaluate_links`` and
``tracking.pcrb_step``, the same code the environment steps."""

from __future__ import annotations

import numpy as np

from swarm_isac.config import SystemConfig
from swarm_isac.env.core import Observation, objective, region_bounds
from swarm_isac.env.safety import KeepOut, clip_norm, safe_waypoints
from swarm_isac.policies.model_based import ApproachPolicy, ModelledPcrb
from swarm_isac.tracking import predict_state
from swarm_isac.vehicles import Motion, fly, response_params

INFEASIBLE_COST = 1e6


class PlannerPolicy(ApproachPolicy):
    """Receding-horizon waypoints (see module doc), hover-zf's beams at the waypoints flown.

    horizon: slots planned; candidates: legs per environment and round; iterations: rounds
    of the cross-entropy search; elites: legs each round refits to; seed: of the search's
    table of draws (None: 0). Cost per slot grows as horizon x candidates x iterations model
    evaluations (``benchmarks/planner.py``).
    """

    def __init__(
        self,
        cfg: SystemConfig,
        seed: int | None = None,
        horizon: int = 4,
        candidates: int = 32,
        iterations: int = 2,
        elites: int = 4,
        margin_db: float = 10.0,
    ) -> None:
        if horizon < 1 or candidates < 3 or iterations < 1 or not 1 <= elites <= candidates:
            raise ValueError(
                "mpc-zf: needs horizon >= 1, candidates >= 3, iterations >= 1 and "
                f"1 <= elites <= candidates, got {horizon}, {candidates}, {iterations}, {elites}"
            )
        super().__init__(cfg, kind="zf", margin_db=margin_db)
        self.name = "mpc-zf"
        self.horizon, self.candidates = horizon, candidates
        self.iterations, self.elites = iterations, elites
        shape = (iterations, candidates, cfg.n_uavs, 3)
        self.draws = np.random.default_rng(0 if seed is None else seed).standard_normal(shape)
        self.model = ModelledPcrb(cfg)
        self.response = response_params(cfg.vehicle_response)
        self.bounds = region_bounds(self.limits)

    def reset(self, seed: int | None = None) -> None:
        """Deterministic: only the planner's PCRB restarts (at the next slot 1)."""
        self.model.pcrb = None

    def _plan_cost(self, obs: Observation, legs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cost (B, C) of legs (B, C, N, 3) m per slot, and their first waypoints (B, C, N, 3)."""
        b, c, n, _ = legs.shape
        flat_legs = legs.reshape(b * c, n, 3)
        positions = np.repeat(obs.uav_positions, c, axis=0)
        zeta = np.repeat(obs.target_estimate, c, axis=0)  # (B C, K targets, 6)
        pcrb = np.repeat(self.model.pcrb, c, axis=0)
        keep = obs.keep_out
        radii = None if keep is None else np.repeat(keep.radii_m, c, axis=0)
        velocities = None if obs.uav_velocities is None else np.repeat(obs.uav_velocities, c, 0)
        motion = Motion.at_rest(positions, velocities)
        cost = np.zeros(b * c)
        first = positions
        for h in range(self.horizon):
            keep_out = (
                None
                if keep is None
                else KeepOut(zeta[..., :3], zeta[..., 3:6], radii, keep.ahead_s)
            )
            waypoints = safe_waypoints(positions, positions + flat_legs, self.limits, keep_out)
            motion = fly(self.response, motion, waypoints, self.cfg.slot_duration_s,
                         self.cfg.waypoint_command, self.bounds)  # fmt: skip
            positions = motion.position_m  # where the vehicles fly (ideal: the waypoints)
            crb, feasible = self.modelled_links(positions, zeta[..., :3])
            if keep_out is not None:  # flown inside the standoff: as bad as breaking SINR
                feasible = feasible & (keep_out.distance_m(positions).min(axis=-1) >= 0)
            if h == 0:
                first = waypoints
                cost = np.where(feasible, cost, np.inf)
            else:
                cost = cost + np.where(feasible, 0.0, INFEASIBLE_COST)
            pcrb = self.model.step(pcrb, zeta, crb)
            cost = cost + objective(np.trace(pcrb, axis1=-2, axis2=-1), self.cfg)
            zeta = predict_state(zeta.reshape(-1, 6), self.model.f).reshape(zeta.shape)
        return cost.reshape(b, c), first.reshape(b, c, n, 3)

    def waypoints(self, obs: Observation) -> np.ndarray:
        uav, target = obs.uav_positions, obs.target_estimate[..., :3]
        b, n, _ = uav.shape
        step = self.limits.max_step_m
        self.model.start(obs)
        mean = clip_norm(self.standoff_points(uav, target) - uav, step)  # approach-zf's step
        std = np.full_like(mean, step)
        best_cost, best_first = np.full(b, np.inf), uav.copy()
        rows = np.arange(b)
        for it in range(self.iterations):
            legs = clip_norm(mean[:, None] + std[:, None] * self.draws[it], step)
            if it == 0:
                legs[:, 0], legs[:, 1] = 0.0, mean  # hover and approach are always candidates
            cost, first = self._plan_cost(obs, legs)
            pick = np.argmin(cost, axis=1)
            better = cost[rows, pick] < best_cost
            best_cost = np.where(better, cost[rows, pick], best_cost)
            best_first = np.where(better[:, None, None], first[rows, pick], best_first)
            elite = legs[rows[:, None], np.argsort(cost, axis=1)[:, : self.elites]]
            mean = elite.mean(axis=1)
            std = np.maximum(elite.std(axis=1), 0.1 * step)
        back = safe_waypoints(uav, np.broadcast_to(self.cfg.uav_positions0, uav.shape), self.limits)
        chosen = np.where(np.isfinite(best_cost)[:, None, None], best_first, back)
        crb, _ = self.modelled_links(self.transmit_positions(obs, chosen), target)
        self.model.pcrb = self.model.step(self.model.pcrb, obs.target_estimate, crb)
        return chosen
