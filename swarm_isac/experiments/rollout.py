"""Run a policy for K episodes (batched) and summarise: what ``simulate`` and ``evaluate`` do."""

from __future__ import annotations

import csv
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from swarm_isac.config import SystemConfig, linear_to_db
from swarm_isac.config.zones import closest_zone_m
from swarm_isac.env import IsacCore, safety_limits
from swarm_isac.env.core import fly_filter, target_columns
from swarm_isac.env.safety import count_interventions
from swarm_isac.policies import Policy


@dataclass(frozen=True)
class EpisodeRecords:
    """Per-slot records of E episodes of T slots, N UAVs, K targets.

    pcrb_trace, reward: (E, T), rho the objective; target_pcrb_trace: (E, T, K);
    sinr_bs_sensing: (E, T, K); sinr_uav_sensing: (E, T, K, N); sinr_comm: (E, T, N) linear;
    crb_fused: (E, T, K, 4); uav_positions: (E, T+1, N, 3) m (index 0 = start); truth,
    estimate: (E, T+1, K, 6) (index 0 = zeta_0 and the initial estimate); covariance:
    (E, T+1, K, 6, 6) each tracker's own covariance of ``estimate``; gospa: (E, T, 4) per
    slot GOSPA (m) and its localisation, missed and false parts (m^p); false_tracks,
    label_switches: (E, T) int; target_tracked, target_present: (E, T, K) bool
    (``env.rfs.TrackMetrics``).
    """

    pcrb_trace: np.ndarray
    reward: np.ndarray
    sinr_bs_sensing: np.ndarray
    sinr_uav_sensing: np.ndarray
    sinr_comm: np.ndarray
    crb_fused: np.ndarray
    uav_positions: np.ndarray
    truth: np.ndarray
    estimate: np.ndarray
    covariance: np.ndarray
    safety_interventions: int
    target_pcrb_trace: np.ndarray
    gospa: np.ndarray
    false_tracks: np.ndarray
    target_tracked: np.ndarray
    target_present: np.ndarray
    label_switches: np.ndarray

    def violation_rate(self, gamma_min: float) -> float:
        """Share of UAV-slots whose communication SINR is under ``gamma_min`` (linear)."""
        return float(np.mean(self.sinr_comm < gamma_min))

    def position_error_m(self) -> np.ndarray:
        """||position estimate - truth|| per episode, slot 1..T and target, (E, T, K) m."""
        return np.linalg.norm((self.estimate - self.truth)[:, 1:, :, :3], axis=-1)

    def nees(self, components: slice = slice(0, 6)) -> np.ndarray:
        """Normalised estimation error squared e^T M^-1 e over the state ``components``
        (default all six; slice(0, 3): position), per episode, slot 1..T and target,
        (E, T, K); M is the tracker's own covariance. A consistent tracker averages the
        number of components."""
        err = (self.estimate - self.truth)[:, 1:, :, components]
        cov = self.covariance[:, 1:, :, components, components]
        return np.einsum("etki,etki->etk", err, np.linalg.solve(cov, err[..., None])[..., 0])

    def tracking_errors(self) -> dict[str, float]:
        """What the trackers achieved over slots 1..T (and every target), against the bound
        they are scored by: the full-state mean squared error, the position RMSE (m), and the
        mean NEES of position (3 degrees of freedom) and of the full state (6)."""
        err = (self.estimate - self.truth)[:, 1:]
        return {
            "mean_sq_error": float(np.mean(np.sum(err**2, -1))),
            "position_rmse_m": float(np.sqrt(np.mean(self.position_error_m() ** 2))),
            "position_nees_mean": float(self.nees(slice(0, 3)).mean()),
            "nees_mean": float(self.nees().mean()),
        }

    def closest_target_approach_m(self) -> float | None:
        """The smallest distance, m, of any UAV from any target in the air (its true position)
        over slots 1..T of every episode; None where no target was."""
        gaps = self.uav_positions[:, 1:, :, None] - self.truth[:, 1:, None, :, :3]
        dist = np.where(self.target_present[:, :, None], np.linalg.norm(gaps, axis=-1), np.inf)
        closest = float(dist.min())
        return closest if np.isfinite(closest) else None

    def multi_target_scores(self) -> dict:
        """Mean GOSPA (m) over slots and episodes and its parts' means (m^p), false tracks
        per slot, label switches per episode (a target's GOSPA-assigned track label changing
        from one to another), and each target's time to its first estimate within GOSPA's
        cut-off (the first confirmed track, for gm-phd), in slots from its entry (1: in its
        first slot in the air): mean and median over the targets that got one, and how many
        of those that were ever in the air never did (None where none did)."""
        tracked = self.target_tracked.any(axis=1)  # (E, K)
        entered = self.target_present.any(axis=1)
        entry = np.argmax(self.target_present, axis=1)
        first = (np.argmax(self.target_tracked, axis=1) - entry)[tracked] + 1.0
        names = ("mean_gospa", "mean_gospa_localisation", "mean_gospa_missed", "mean_gospa_false")
        scores = dict(zip(names, self.gospa.mean(axis=(0, 1)).tolist(), strict=True))
        return {
            **scores,
            "false_tracks_per_slot": float(self.false_tracks.mean()),
            "label_switches": float(self.label_switches.sum(axis=1).mean()),
            "mean_first_track_slot": float(first.mean()) if first.size else None,
            "median_first_track_slot": float(np.median(first)) if first.size else None,
            "targets_entered": int(entered.sum()),
            "targets_never_tracked": int((entered & ~tracked).sum()),
        }

    @property
    def mean_return(self) -> float:
        """Mean over episodes of the episode's sum of eq. Reward."""
        return float(self.reward.sum(axis=1).mean())


# gm-phd: target slot k holds whichever track it was given, not target k, so no error of
# estimate k against truth k means anything; GOSPA scores it (multi_target_scores)
UNPAIRED_ERRORS = dict.fromkeys(("mean_sq_error", "position_rmse_m", "position_nees_mean",
                                 "nees_mean"))  # fmt: skip


def rollout(
    policy: Policy,
    cfg: SystemConfig,
    episodes: int,
    seed: int,
    on_slot: Callable[[int], None] | None = None,
) -> EpisodeRecords:
    """K episodes in one batch of the environment core, seed ``seed``; the policy's waypoints
    pass the safety filter (speed, separation, altitude floor, target standoff) before they
    are flown."""
    core = IsacCore(cfg, batch=episodes, seed=seed)
    obs = core.observation()
    policy.reset(seed)
    limits = safety_limits(cfg)
    positions = [obs.uav_positions]
    truth, estimate = [core.truth_path[:, 0]], [core.estimate.copy()]
    covariance = [core.covariance.copy()]
    keys = ("rho", "r", "bs", "uav", "comm", "crb", "rho_k", "gospa", "false", "tracked", "here",
            "switch")  # fmt: skip
    rows: dict[str, list[np.ndarray]] = {k: [] for k in keys}
    interventions = 0
    done = False
    while not done:
        action = policy.act(obs)
        flown = fly_filter(cfg, obs, action.waypoints, limits)
        interventions += count_interventions(action.waypoints, flown)
        res = core.step(flown, action.beams)
        obs = core.observation()
        for key, value in zip(
            rows,
            (
                res.pcrb_trace,
                res.reward,
                res.links.sinr_bs_sensing,
                res.links.sinr_uav_sensing,
                res.links.sinr_comm,
                res.links.crb_fused,
                res.target_pcrb_trace,
                np.stack(
                    [
                        res.tracks.gospa,
                        res.tracks.localisation,
                        res.tracks.missed,
                        res.tracks.false,
                    ],
                    axis=-1,
                ),  # fmt: skip
                res.tracks.false_tracks,
                res.tracks.tracked,
                res.tracks.present,
                res.tracks.label_switches,
            ),
            strict=True,
        ):
            rows[key].append(value)
        positions.append(res.uav_positions)
        truth.append(res.truth)
        estimate.append(res.estimate)
        covariance.append(res.covariance)
        done = res.done
        if on_slot is not None:
            on_slot(res.slot)
    stack = {k: np.stack(v, axis=1) for k, v in rows.items()}
    return EpisodeRecords(
        stack["rho"],
        stack["r"],
        stack["bs"],
        stack["uav"],
        stack["comm"],
        stack["crb"],
        np.stack(positions, axis=1),
        np.stack(truth, axis=1),
        np.stack(estimate, axis=1),
        np.stack(covariance, axis=1),
        interventions,
        stack["rho_k"],
        stack["gospa"],
        stack["false"],
        stack["tracked"],
        stack["here"],
        stack["switch"],
    )


def mean_ci95(values: np.ndarray) -> tuple[float, float, float]:
    """Mean and 95% bootstrap (BCa, 10 000 resamples, fixed seed) confidence interval of
    per-episode values (K,). Bootstrap rather than Student-t because trace(PCRB) per
    episode is positive and heavy-tailed (a diverging episode), where a t-interval can
    reach below zero."""
    from scipy import stats  # here: a second of import that a mission service never needs

    mean = float(np.mean(values))
    if values.size < 2 or np.all(values == values[0]):
        return mean, mean, mean
    res = stats.bootstrap(
        (values,),
        np.mean,
        n_resamples=10_000,
        confidence_level=0.95,
        method="BCa",
        random_state=np.random.default_rng(0),
    )
    return mean, float(res.confidence_interval.low), float(res.confidence_interval.high)


def summarise(records: EpisodeRecords, cfg: SystemConfig, policy: str, seed: int) -> dict:
    """The summary JSON of ``simulate``/``evaluate``: mean trace(PCRB) over episodes with its
    95 % CI, what the tracker achieved (``EpisodeRecords.tracking_errors``: mean squared state
    error ||zeta_hat - zeta||^2 to compare with the bound, position RMSE, NEES), violation
    rate = share of UAV-slots with communication SINR under gamma_min, mean return (sum of
    eq. Reward over the episode). A scenario family adds ``family``: ``family_spread``; K > 1
    targets add ``per_target_mean_pcrb_trace`` (K,) and its CIs."""
    per_episode = records.pcrb_trace.mean(axis=1)
    mean, lo, hi = mean_ci95(per_episode)
    family = {"family": family_spread(records, cfg)} if cfg.target_family is not None else {}
    per_target = {}
    if cfg.n_targets > 1:
        stats_k = [mean_ci95(v) for v in records.target_pcrb_trace.mean(axis=1).T]
        per_target = {
            "per_target_mean_pcrb_trace": [s[0] for s in stats_k],
            "per_target_mean_pcrb_trace_ci95": [[s[1], s[2]] for s in stats_k],
        }
    return {
        "policy": policy,
        "scenario": cfg.scenario,
        "episodes": int(per_episode.size),
        "seed": seed,
        "n_uavs": cfg.n_uavs,
        "n_targets": cfg.n_targets,
        "objective": cfg.objective,
        "vehicle_response": cfg.vehicle_response,
        "min_target_standoff_m": cfg.min_target_standoff_m,
        "closest_target_approach_m": records.closest_target_approach_m(),
        "closest_no_fly_zone_m": closest_zone_m(cfg.no_fly_zones, records.uav_positions[:, 1:]),
        "slots": cfg.slots,
        "m0_scale": cfg.m0_scale,
        "mean_pcrb_trace": mean,
        "mean_pcrb_trace_ci95": [lo, hi],
        "median_pcrb_trace": float(np.median(per_episode)),
        **per_target,
        "tracker": cfg.tracker,
        "target_motion": "+".join(spec.motion.model for spec in cfg.target_specs),
        **(records.tracking_errors() if cfg.tracker != "gm-phd" else UNPAIRED_ERRORS),
        **records.multi_target_scores(),
        "gospa_cutoff_m": cfg.gmphd.gospa_cutoff_m,
        "gospa_p": cfg.gmphd.gospa_p,
        "violation_rate": records.violation_rate(cfg.gamma_min),
        "mean_return": records.mean_return,
        "median_comm_sinr_db": float(np.median(linear_to_db(records.sinr_comm))),
        "safety_interventions": records.safety_interventions,
        **family,
    }


def family_spread(records: EpisodeRecords, cfg: SystemConfig) -> dict:
    """How a policy fares across a family's geometries, one per episode: the spread of the
    per-episode mean trace(PCRB) (10th, 50th and 90th percentiles, geometric mean), its
    worst decile (the mean of the highest tenth of episodes, at least one), and the
    per-episode violation rate (worst episode, 90th percentile, share of episodes above
    1 %). Each episode's start distance from the BS and speed are listed beside its trace."""
    per_episode = records.pcrb_trace.mean(axis=1)
    worst = np.sort(per_episode)[-max(1, per_episode.size // 10) :]
    violations = (records.sinr_comm < cfg.gamma_min).mean(axis=(1, 2))
    start = records.truth[:, 0, 0]  # a family draws one target
    return {
        "pcrb_trace_p10_p50_p90": np.percentile(per_episode, [10, 50, 90]).tolist(),
        "pcrb_trace_geometric_mean": float(np.exp(np.mean(np.log(per_episode)))),
        "worst_decile_pcrb_trace": float(worst.mean()),
        "max_episode_violation_rate": float(violations.max()),
        "p90_episode_violation_rate": float(np.percentile(violations, 90)),
        "share_of_episodes_over_1pct": float(np.mean(violations > 0.01)),
        "per_episode_violation_rate": violations.tolist(),
        "per_episode_start_distance_m": np.linalg.norm(
            start[:, :3] - np.asarray(cfg.bs_position_m), axis=1
        ).tolist(),
        "per_episode_start_speed_mps": np.linalg.norm(start[:, 3:], axis=1).tolist(),
    }


def write_slots_csv(records: EpisodeRecords, path: Path) -> None:
    """One row per episode and slot; SINRs in dB (edge), positions in m, CRBs in SI. With
    K > 1 targets every per-target column is there once per target, suffixed _t0.._t{K-1},
    and each target's trace(PCRB) is added as pcrb_trace_t{k}. The last five columns are the
    slot's GOSPA (m), its localisation, missed and false parts (m^p), false tracks and label
    switches."""
    e, t, n = records.sinr_comm.shape
    k = records.truth.shape[2]

    state = ["x_m", "y_m", "z_m", "vx_mps", "vy_mps", "vz_mps"]
    header = ["episode", "slot", "pcrb_trace", "reward"]
    header += [] if k == 1 else [f"pcrb_trace_t{j}" for j in range(k)]
    header += target_columns(["sinr_bs_sensing_db"], k)
    header += [f"sinr_comm_db_u{i}" for i in range(n)]
    header += target_columns([f"sinr_uav_sensing_db_u{i}" for i in range(n)], k)
    header += target_columns(["crb_d_m2", "crb_theta_rad2", "crb_varphi_rad2", "crb_v_m2ps2"], k)
    header += [f"uav{i}_{a}_m" for i in range(n) for a in "xyz"]
    header += target_columns([f"target_{a}" for a in state], k)
    header += target_columns([f"estimate_{a}" for a in state], k)
    header += ["gospa_m", "gospa_localisation", "gospa_missed", "gospa_false", "false_tracks",
               "label_switches"]  # fmt: skip
    body = np.concatenate(
        [
            np.stack(np.meshgrid(np.arange(e), np.arange(1, t + 1), indexing="ij"), -1),
            records.pcrb_trace[..., None],
            records.reward[..., None],
            *([] if k == 1 else [records.target_pcrb_trace]),
            linear_to_db(records.sinr_bs_sensing),
            linear_to_db(records.sinr_comm),
            linear_to_db(records.sinr_uav_sensing).reshape(e, t, k * n),
            records.crb_fused.reshape(e, t, 4 * k),
            records.uav_positions[:, 1:].reshape(e, t, 3 * n),
            records.truth[:, 1:].reshape(e, t, 6 * k),
            records.estimate[:, 1:].reshape(e, t, 6 * k),
            records.gospa,
            records.false_tracks[..., None],
            records.label_switches[..., None],
        ],
        axis=-1,
    ).reshape(e * t, -1)
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(header)
        for row in body:
            writer.writerow([int(row[0]), int(row[1]), *(f"{v:.9g}" for v in row[2:])])
