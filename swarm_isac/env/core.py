"""The batched ISAC episode core: B environments stepped together with numpy.

One slot, t = 1..T (SPEC.md): the tracker's predict (the paper's EKF, or the IMM of
``tracker: imm``; done at the end of the previous slot, so the observation carries the
predicted state); the caller's waypoints and beams are applied
(beams power-normalised here; waypoints as given -- safety is the caller's, see
``env.safety``); fading drawn; SINRs; measurement y = h(zeta_true) + N(0, Psi_true); EKF
(or IMM) update and PCRB step; reward. Training, evaluation, replay and missions all step this core.

K targets (``targets``; K = 1 is the paper's system, bit for bit): every target has its own
truth, tracker and PCRB, the association of measurements to targets being known; rho is the
sum of their trace(PCRB) (``objective: max``: the largest). ``tracker: gm-phd`` (``env.rfs``)
knows neither: it gets each slot's detections and clutter as a set, and its confirmed tracks
fill the K target slots; the PCRB is then taken at the truth over the slot's detections.
With it, ``objective: gospa`` scores rho as the traces of the targets a confirmed track holds
plus GOSPA's missed and false parts (``gospa_objective``).
Target axes come after the batch axis, (B, K, ...); the trackers run on (B K, ...) stacks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm_isac.config import SystemConfig, linear_to_db
from swarm_isac.config.zones import ZoneShape, zones_clearance_m
from swarm_isac.env.family import edge_prior, intruder_starts, presence, target_starts
from swarm_isac.env.rfs import Cues, GmPhdBank, TrackMetrics, track_metrics
from swarm_isac.env.safety import KeepOut, SafetyLimits, clamp_region, safe_waypoints
from swarm_isac.env.seeding import BatchSeeds, Seeds
from swarm_isac.isac import Fading, LinkReport, evaluate_links, normalise_power, uav_links
from swarm_isac.tracking import (
    measure,
    measurement_jacobian,
    pcrb_step,
    process_noise,
    transition_matrix,
)
from swarm_isac.tracking.extract import ExtractedTracks
from swarm_isac.tracking.measurement import position_from_measurement
from swarm_isac.tracking.tracker import Tracker
from swarm_isac.tracking.truth import truth_path
from swarm_isac.vehicles import Motion, fly, group_norm, response_params


@dataclass(frozen=True)
class Observation:
    """What the agents see before acting in slot ``slot`` (eq. Observation), batched.

    comm_sinr: (B, N) linear, of the previous slot (0 before the first); uav_positions:
    (B, N, 3) m; rho: (B,) the objective over the targets' trace(PCRB) of the previous slot
    (of M_0 before the first); target_estimate: (B, K, 6) each tracker's predicted state
    zeta_{t|t-1}; slot: 1-based index; target_rho: (B, K) each target's trace(PCRB);
    uav_velocities: (B, N, 3) m/s as flown (``vehicle_response``; None: ideal vehicles, at
    rest at their waypoints); keep_out: the spheres about the predicted targets the UAVs
    stay out of (``min_target_standoff_m`` plus ``target_standoff_sigmas`` sigma of each
    predicted position, swept ``target_standoff_lookahead_s`` along its velocity; None: no
    standoff); target_tracked: (B, K) bool, the target slots holding a confirmed track
    (``tracker: gm-phd``; an empty slot's estimate is a prior, not a target; None: every
    slot is a target, as ekf and imm are told); uav_accelerations: (B, N, 3) m/s^2 as flown
    (in a mission: the link's where it reports them, kinematic, else the response model's
    estimate, MAVLink and MAVSDK reporting none; None: ideal vehicles); cues: the K heaviest
    GM-PHD components no confirmed track holds, predicted to this slot (``env.rfs.Cues``:
    where a target not yet confirmed may be; None: ekf and imm).
    """

    comm_sinr: np.ndarray
    uav_positions: np.ndarray
    rho: np.ndarray
    target_estimate: np.ndarray
    slot: int
    target_rho: np.ndarray
    uav_velocities: np.ndarray | None = None
    keep_out: KeepOut | None = None
    target_tracked: np.ndarray | None = None
    uav_accelerations: np.ndarray | None = None
    cues: Cues | None = None


@dataclass(frozen=True)
class Action:
    """waypoints: (B, N, 3) m, next UAV positions; beams: (B, M, N+K) complex
    [w_1..w_N, w_t1..w_tK]."""

    waypoints: np.ndarray
    beams: np.ndarray


@dataclass(frozen=True)
class SlotResult:
    """What one slot produced, batched.

    links: SINRs and fused CRBs at the true target states; pcrb_trace: (B,) rho_t, the
    objective; reward: (B,) eq. Reward; truth, estimate: (B, K, 6) zeta_t and the trackers'
    zeta_t; covariance: (B, K, 6, 6) each tracker's own error covariance of ``estimate``;
    uav_positions: (B, N, 3); beams: (B, M, N+K) as normalised; violations: (B, N) bool,
    communication SINR below gamma_min; done: last slot played; target_pcrb_trace: (B, K)
    each target's trace(PCRB); track_reinitialised: (B, K) bool, the tracks found lost this
    slot and started again from its measurement (``track_reinit``, ``tracking.tracker``);
    tracks: GOSPA and its parts, false tracks, targets tracked (``env.rfs.TrackMetrics``; for
    ekf/imm of the K estimates, for gm-phd of its confirmed tracks); confirmed: gm-phd's
    confirmed tracks, B of them (labels, states, covariances, existence weights), None for
    ekf/imm; track_labels: (B, K) the label of the track in each target slot, -1 none
    (gm-phd), None for ekf/imm.
    """

    links: LinkReport
    pcrb_trace: np.ndarray
    reward: np.ndarray
    truth: np.ndarray
    estimate: np.ndarray
    covariance: np.ndarray
    uav_positions: np.ndarray
    beams: np.ndarray
    violations: np.ndarray
    slot: int
    done: bool
    target_pcrb_trace: np.ndarray
    track_reinitialised: np.ndarray
    tracks: TrackMetrics
    confirmed: list[ExtractedTracks] | None = None
    track_labels: np.ndarray | None = None


def slot_reward(rho: np.ndarray, sinr_comm: np.ndarray, cfg: SystemConfig) -> np.ndarray:
    """Eq. Reward: -lambda_s rho + lambda_c sum_n r_n^c, r_n^c = SINR_n - gamma_min if below.

    rho: (B,); sinr_comm: (B, N) linear. The penalty is in dB by default (SPEC.md option).
    """
    if cfg.reward_comm_db:
        shortfall = np.minimum(linear_to_db(np.maximum(sinr_comm, 1e-30)) - cfg.gamma_min_db, 0.0)
    else:
        shortfall = np.minimum(sinr_comm - cfg.gamma_min, 0.0)
    return -cfg.lambda_s * rho + cfg.lambda_c * shortfall.sum(axis=-1)


def target_columns(names: list[str], n_targets: int) -> list[str]:
    """Table columns of per-target quantities: ``names`` themselves for one target (the
    single-target tables as they were), else each name once per target, suffixed
    _t0.._t{K-1}, target-major."""
    if n_targets == 1:
        return list(names)
    return [f"{name}_t{k}" for k in range(n_targets) for name in names]


def objective(traces: np.ndarray, cfg: SystemConfig) -> np.ndarray:
    """rho from the targets' trace(PCRB) (..., K): their sum, or with ``objective: max`` the
    largest. Returns (...,)."""
    return traces.max(axis=-1) if cfg.objective == "max" else traces.sum(axis=-1)


def gospa_objective(traces: np.ndarray, tracks: TrackMetrics) -> np.ndarray:
    """rho with ``objective: gospa``: the trace(PCRB) (B, K) of the targets GOSPA assigns a
    confirmed track, plus GOSPA's missed and false parts (B,) (c^p / 2 per missed target and
    per false track, ``tracks`` of the same slot): what the paper's sum is for targets whose
    tracks the tracker must find and keep. Returns (B,)."""
    held = tracks.matched_label >= 0
    return np.where(held, traces, 0.0).sum(axis=-1) + tracks.missed + tracks.false


def safety_limits(
    cfg: SystemConfig,
    box_min_m: tuple[float, float, float] | None = None,
    box_max_m: tuple[float, float, float] | None = None,
) -> SafetyLimits:
    """The paper's flight-safety constraints (eqs. OptimizationProblemb, c), the floor, the
    no-fly zones, and the geofence box given (a mission's)."""
    zones = tuple(ZoneShape.of(zone) for zone in cfg.no_fly_zones)
    return SafetyLimits(
        cfg.max_step_m, cfg.min_separation_m, cfg.altitude_floor_m, box_min_m, box_max_m,
        zones, cfg.zone_clearance_m if zones else 0.0,
    )  # fmt: skip


FLIGHTS_KEPT = 4  # reach_models: flights remembered (the standoff asks of a few waypoints)


def reach_model(
    cfg: SystemConfig,
    obs: Observation,
    limits: SafetyLimits | None = None,
    stopping: bool = False,
):
    """waypoints (B, N, 3) -> where the UAVs of ``obs`` are one slot after being sent them,
    by ``vehicle_response`` and ``waypoint_command`` (lead targets kept inside ``limits``'
    floor and box; default the configuration's); ``stopping``: where they would stop from
    there (``reach_models``). None for ideal vehicles: at the waypoints."""
    reach, stop = reach_models(cfg, obs, limits)
    return stop if stopping else reach


def reach_models(cfg: SystemConfig, obs: Observation, limits: SafetyLimits | None = None):
    """(reach, stop): waypoints (B, N, 3) -> where the UAVs of ``obs`` are one slot after
    being sent them (``reach_model``), and where they would stop from there, braking at the
    acceleration limit a once the jerk limit j has built it up (v |v| / 2a + v a / 2j,
    horizontally and vertically); both from one flight of
    the model (the last ``FLIGHTS_KEPT`` are remembered, by their waypoints). (None, None)
    for ideal vehicles. The commands are made from the positions and velocities (what
    telemetry reports); the flight starts from ``obs.uav_accelerations`` too where known."""
    params = response_params(cfg.vehicle_response)
    if params.ideal:
        return None, None
    known = Motion.at_rest(obs.uav_positions, obs.uav_velocities)
    start = known
    if obs.uav_accelerations is not None:
        start = Motion(known.position_m, known.velocity_mps, np.asarray(obs.uav_accelerations))
    duration, how = cfg.slot_duration_s, cfg.waypoint_command
    bounds = region_bounds(safety_limits(cfg) if limits is None else limits)
    accel, jerk = params.accel_mps2, params.jerk_mps3
    flights: dict[bytes, Motion] = {}  # the last FLIGHTS_KEPT flights, by their waypoints

    def end_of(waypoints: np.ndarray) -> Motion:
        key = np.ascontiguousarray(waypoints, dtype=float).tobytes()
        if key not in flights:
            if len(flights) >= FLIGHTS_KEPT:
                del flights[next(iter(flights))]
            flights[key] = fly(params, start, waypoints, duration, how, bounds, known)
        return flights[key]

    def reach(waypoints: np.ndarray) -> np.ndarray:
        return end_of(waypoints).position_m

    def stop(waypoints: np.ndarray) -> np.ndarray:
        end = end_of(waypoints)
        v = end.velocity_mps
        return end.position_m + v * (group_norm(v) / (2.0 * accel) + accel / (2.0 * jerk))

    return reach, stop


def region_bounds(limits: SafetyLimits):
    """targets (..., 3) -> the same clamped to ``limits``' altitude floor and geofence."""
    return lambda targets: clamp_region(targets, limits)


def fly_filter(
    cfg: SystemConfig, obs: Observation, candidate: np.ndarray, limits: SafetyLimits
) -> np.ndarray:
    """The waypoints (B, N, 3) m flown in the slot of ``obs`` for ``candidate`` (B, N, 3):
    ``safe_waypoints`` from the UAVs' positions, with the target standoff kept by the
    positions the vehicles reach (``vehicle_response``) and where they could stop from there,
    and the no-fly zones by where they could stop, each checked where a slot's flight at the
    vehicles' top speed, and its braking, could end inside."""
    keep_out, reach, stop = obs.keep_out, None, None
    params = response_params(cfg.vehicle_response)
    speed = max(params.speed_h_mps, params.speed_up_mps, params.speed_down_mps)
    farthest_m = speed * cfg.slot_duration_s
    if not params.ideal:  # and its braking from the top speeds
        climb = max(params.speed_up_mps, params.speed_down_mps)
        farthest_m += max(params.speed_h_mps**2 / params.accel_h_mps2,
                          climb**2 / params.accel_z_mps2) / 2.0  # fmt: skip
    near = keep_out is not None and (keep_out.distance_m(obs.uav_positions) <= farthest_m).any()
    if limits.zones:
        clearance = zones_clearance_m(limits.zones, obs.uav_positions)
        near = near or bool((clearance <= farthest_m + limits.zone_clearance_m).any())
    if near:  # a slot's flight, or the braking after it, may end inside: check both
        reach, stop = reach_models(cfg, obs, limits)
    return safe_waypoints(obs.uav_positions, candidate, limits, keep_out, reach, stop,
                          cfg.slot_duration_s)  # fmt: skip


# How far a modelled vehicle's end of slot may be from where the model, knowing only its
# position and velocity, predicts it (the autopilot's acceleration is not reported; against
# ArduCopter SITL the model is 0.19-0.27 m RMS, 0.85 m at most, per slot): the standoff's
# margin for vehicles that are not ideal.
REACH_MARGIN_M = 1.0


class IsacCore:
    """B independent episodes of the paper's system, stepped slot by slot.

    ``fading_rng`` and ``measurement_rng`` (``BatchRng``, or any numpy Generator) are public
    so that a caller (replay) can choose its own streams after ``reset``; ``fading_rng`` is
    None when fading is off (LoS only).
    """

    def __init__(
        self,
        cfg: SystemConfig,
        batch: int = 1,
        seed: Seeds = 0,
        uav_positions: np.ndarray | None = None,
    ) -> None:
        """Ready to play slot 1: ``reset(seed, uav_positions)`` is done here."""
        self.cfg = cfg
        self.batch = batch
        self.bs = np.asarray(cfg.bs_position_m, dtype=float)
        self.f = transition_matrix(cfg.slot_duration_s)
        self.q = process_noise(cfg.slot_duration_s, cfg.process_noise_intensity)
        self.response = response_params(cfg.vehicle_response)
        self._bounds = region_bounds(safety_limits(cfg))  # where lead targets may go
        self._seeds: BatchSeeds | None = None
        self.reset(seed, uav_positions)

    def reset(self, seed: Seeds = None, uav_positions: np.ndarray | None = None) -> Observation:
        """Start B new episodes; returns the observation for slot 1.

        A configuration with a ``target_family`` draws each environment's target start
        (``env.family``). seed: an int (one stream for the batch), B ints (one stream per
        environment: environment b then plays the same episode in any batch), or None (the
        next episode of the seeds given last: what an auto-reset does; fresh entropy before
        any seed).
        uav_positions: optional (B, N, 3) or (N, 3) start positions (default: the config's).
        """
        cfg, b, k = self.cfg, self.batch, self.cfg.n_targets
        if seed is not None or self._seeds is None:
            self._seeds = BatchSeeds(seed, b)
        family = cfg.target_family
        fading_rng, self.measurement_rng, init_rng = self._seeds.spawn(3)
        self.fading_rng = fading_rng if cfg.fading else None
        if family is None and cfg.intruder_family is None:
            start = np.broadcast_to(cfg.target_state0, (b, k, 6))
            acceleration = np.broadcast_to(cfg.target_acceleration0, (b, k, 3))
        elif family is not None:  # one target (the configuration refuses a list with it)
            start, acceleration = target_starts(family, cfg, self._seeds.spawn_per_environment())
            start, acceleration = start[:, None], acceleration[:, None]
        specs = cfg.target_specs
        if cfg.intruder_family is not None:  # the K slots' intruders, drawn per episode
            start, appear, leave = intruder_starts(
                cfg.intruder_family, cfg, self._seeds.spawn_per_environment()
            )
            acceleration = np.zeros((b, k, 3))
        else:
            appear = np.array([spec.appear_slot for spec in specs])
            leave = np.array([spec.leave_slot or cfg.slots for spec in specs])
        self.present = presence(appear, leave, b, cfg.slots)  # (B, T+1, K)
        # Singer's accelerations take one more stream, drawn only where it is used, so that
        # the other models' episodes are what they were before it existed
        singer = any(spec.motion.model == "singer" for spec in specs)
        motion_rng = self._seeds.spawn_per_environment() if singer else None
        detects = cfg.detection != "perfect" or cfg.clutter_rate > 0  # so too detection's
        self.detection_rng = self._seeds.spawn_per_environment() if detects else None
        paths = [
            truth_path(
                spec.motion,
                np.broadcast_to(start[:, j], (b, 6)),
                acceleration[:, j],
                cfg.slots,
                cfg.slot_duration_s,
                noise_cov=self.q if cfg.truth_process_noise else None,
                rng=init_rng,
                motion_rng=motion_rng,
            )
            for j, spec in enumerate(specs)
        ]
        self.truth_path = np.stack(paths, axis=2)  # (B, T+1, K, 6)
        starts = cfg.uav_positions0 if uav_positions is None else np.asarray(uav_positions, float)
        self.uav_positions = np.broadcast_to(starts, (b, cfg.n_uavs, 3)).copy()
        self.motion = Motion.at_rest(self.uav_positions)  # hovering at the starts
        m0 = cfg.m0_scale * np.eye(6)
        state = start.reshape(b * k, 6).copy()
        if cfg.initial_estimate_error:
            draws = init_rng.standard_normal((b, k, 6)).reshape(b * k, 6)
            state = state + draws @ np.linalg.cholesky(m0).T
        covariance = np.broadcast_to(m0, (b * k, 6, 6)).copy()
        self.m0 = covariance.reshape(b, k, 6, 6).copy()
        self.pcrb = self.m0.copy()
        if cfg.intruder_family is not None:  # told nothing of the intruders: the edge prior
            state, covariance = edge_prior(cfg.intruder_family, cfg, b)
        if cfg.tracker == "gm-phd":
            self.tracker = GmPhdBank(cfg, self.bs, self.f, self.q, state, covariance, b)
        else:
            self.tracker = Tracker(cfg, self.bs, state, covariance)
        self.estimate, self.covariance = self._per_target(state, covariance)
        self.slot = 0
        self.last_label = np.full((b, k), -1)  # the track label GOSPA last gave each target
        self.comm_sinr = np.zeros((b, cfg.n_uavs))
        self._set_rho()
        self._predict()
        return self.observation()

    def _per_target(self, state: np.ndarray, cov: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(B K, 6) and (B K, 6, 6) stacks -> (B, K, 6) and (B, K, 6, 6)."""
        b, k = self.batch, self.cfg.n_targets
        return state.reshape(b, k, 6), cov.reshape(b, k, 6, 6)

    def _set_rho(self, tracks: TrackMetrics | None = None) -> None:
        """Each target's trace(PCRB) (0 while it is not in the air) and their objective: with
        ``objective: gospa`` and the slot's ``tracks``, ``gospa_objective``."""
        self.target_rho = np.trace(self.pcrb, axis1=-2, axis2=-1)
        if not self.present.all():
            self.target_rho = np.where(self.present[:, self.slot], self.target_rho, 0.0)
        if tracks is not None and self.cfg.objective == "gospa":
            self.rho = gospa_objective(self.target_rho, tracks)
        else:
            self.rho = objective(self.target_rho, self.cfg)

    def _predict(self) -> None:
        self.tracker.predict()
        self.state_pred, self.cov_pred = self._per_target(
            self.tracker.state_pred, self.tracker.cov_pred
        )

    @property
    def truth(self) -> np.ndarray:
        """zeta_t of every target in the slot about to be played, (B, K, 6)."""
        return self.truth_path[:, min(self.slot + 1, self.cfg.slots)]

    def observation(self) -> Observation:
        return Observation(
            self.comm_sinr.copy(),
            self.uav_positions.copy(),
            self.rho.copy(),
            self.state_pred.copy(),
            self.slot + 1,
            self.target_rho.copy(),
            None if self.response.ideal else self.motion.velocity_mps.copy(),
            self._keep_out(),
            self._tracked(),
            None if self.response.ideal else self.motion.acceleration_mps2.copy(),
            self.tracker.cues(self.cfg.n_targets) if self.cfg.tracker == "gm-phd" else None,
        )

    def _tracked(self) -> np.ndarray | None:
        """(B, K) bool, the target slots that hold a confirmed track (gm-phd); None: all."""
        return self.tracker.slot_label >= 0 if self.cfg.tracker == "gm-phd" else None

    def _keep_out(self) -> KeepOut | None:
        """The standoff about each predicted target (None: no standoff); with gm-phd about
        the confirmed tracks only (an empty slot is no target to keep away from)."""
        cfg = self.cfg
        ahead = np.arange(0.0, cfg.target_standoff_lookahead_s + 1e-9, cfg.slot_duration_s)
        margin = 0.0 if self.response.ideal else REACH_MARGIN_M
        return KeepOut.around(
            self.state_pred, self.cov_pred[..., :3, :3], cfg.min_target_standoff_m,
            cfg.target_standoff_sigmas, tuple(ahead.tolist()), margin, self._tracked(),
        )  # fmt: skip

    def step(
        self,
        waypoints: np.ndarray,
        beams: np.ndarray,
        truth: np.ndarray | None = None,
        flown: Motion | None = None,
        present: np.ndarray | None = None,
    ) -> SlotResult:
        """Play one slot with the UAVs sent to ``waypoints`` (B, N, 3) and ``beams`` (B, M, N+K).

        The UAVs fly toward the waypoints for one slot as ``vehicle_response`` has them (ideal:
        they are at them), and the slot's links are those at the end of that flight.
        flown: where the UAVs really were at the slot's end and how fast they moved, (B, N, 3)
        each (a mission's telemetry), instead of the response model.
        truth: the targets' states this slot, (B, K, 6) m and m/s, where something outside the
        model knows them (a target that is itself a vehicle); None: the configuration's
        motion models (``truth_path``). Either way it is recorded in ``truth_path``.
        present: (B, K) bool, the targets in the air this slot, where something outside the
        model knows it (the target slots that target vehicles fill); None: the
        configuration's (``appear_slot``, ``leave_slot``, the intruders). Recorded in
        ``present``."""
        cfg, n = self.cfg, self.batch * self.cfg.n_targets
        if self.slot >= cfg.slots:
            raise RuntimeError("episode over: call reset()")
        self.slot += 1
        if truth is not None:
            self.truth_path[:, self.slot] = np.asarray(truth, dtype=float)
        if present is not None:
            self.present[:, self.slot] = np.asarray(present, dtype=bool)
        truth = self.truth_path[:, self.slot]
        if flown is None:
            known = Motion.at_rest(self.motion.position_m, self.motion.velocity_mps)
            flown = fly(
                self.response, self.motion, waypoints, cfg.slot_duration_s,
                cfg.waypoint_command, self._bounds, known,
            )  # fmt: skip
        self.motion = flown.copy()
        self.uav_positions = self.motion.position_m
        w = normalise_power(np.asarray(beams, dtype=complex), cfg.power_w)
        fading = Fading.draw(self.fading_rng, self.batch, cfg.n_uavs, cfg.n_targets)

        shared = uav_links(cfg, self.uav_positions, fading)  # the same at both target sets
        association = "unknown" if cfg.tracker == "gm-phd" else "known"
        at_truth = evaluate_links(
            cfg, self.uav_positions, truth[..., :3], w, fading, shared, association
        )
        crb_true = at_truth.crb_fused.reshape(n, 4)
        psi_true = _diag(crb_true)
        draws = self.measurement_rng.standard_normal((self.batch, cfg.n_targets, 4))
        noise = draws.reshape(n, 4) * np.sqrt(crb_true)
        truth_flat = truth.reshape(n, 6)
        h = measure(truth_flat, self.bs)
        y = h + noise
        if cfg.tracker == "gm-phd":  # env.rfs: measurement sets; the PCRB at the truth
            here = self.present[:, self.slot]  # (B, K): the targets in the air
            pcrb = self.tracker.sense(self.detection_rng, h, draws, at_truth, self.uav_positions,
                                      w, self.pcrb, truth, here)  # fmt: skip
            self.pcrb = np.where(here[..., None, None], pcrb, self.m0)  # M_0 again on entry
        else:
            self._update(y, truth, psi_true, w, fading, shared)
        self.estimate, self.covariance = self._per_target(
            self.tracker.estimate, self.tracker.covariance
        )
        self.comm_sinr = at_truth.sinr_comm
        estimates, mask, labels = (self.tracker.confirmed() if cfg.tracker == "gm-phd"
                                   else (self.estimate, None, None))  # fmt: skip
        here = self.present[:, self.slot]
        tracks = track_metrics(cfg, truth, estimates, mask, here, labels, self.last_label)
        self.last_label = np.where(tracks.matched_label >= 0, tracks.matched_label,
                                   self.last_label)  # fmt: skip
        self._set_rho(tracks)
        reward = slot_reward(self.rho, at_truth.sinr_comm, cfg)
        result = SlotResult(
            at_truth,
            self.rho.copy(),
            reward,
            truth.copy(),
            self.estimate.copy(),
            self.covariance.copy(),
            self.uav_positions.copy(),
            w,
            at_truth.sinr_comm < cfg.gamma_min,
            self.slot,
            self.slot >= cfg.slots,
            self.target_rho.copy(),
            self.tracker.reinitialised.reshape(self.batch, cfg.n_targets).copy(),
            tracks,
            list(self.tracker.tracks) if cfg.tracker == "gm-phd" else None,
            self.tracker.slot_label.copy() if cfg.tracker == "gm-phd" else None,
        )
        self._predict()
        return result

    def _update(self, y, truth, psi_true, w, fading, shared) -> None:
        """The EKF's (or IMM's) update and PCRB step, the association known: y (B K, 4) the
        measurements, psi_true (B K, 4, 4) their Psi; the rest as ``step`` has them."""
        cfg, n = self.cfg, self.batch * self.cfg.n_targets
        truth_flat, pred_flat = truth.reshape(n, 6), self.state_pred.reshape(n, 6)
        if cfg.pcrb_evaluate_at == "predicted":
            at_pred = evaluate_links(
                cfg, self.uav_positions, self.state_pred[..., :3], w, fading, shared
            )
            psi_hat = _diag(at_pred.crb_fused.reshape(n, 4))
        else:
            psi_hat = psi_true
        self.tracker.update(y, psi_hat)  # the paper's EKF (or IEKF), or the IMM, per target
        if self.tracker.reinitialised.any():  # lost tracks: again from y, at its own CRB
            at = position_from_measurement(y, self.bs).reshape(truth[..., :3].shape)
            at_y = evaluate_links(cfg, self.uav_positions, at, w, fading, shared)
            self.tracker.restart(y, _diag(at_y.crb_fused.reshape(n, 4)))
        if cfg.pcrb_evaluate_at == "predicted" and cfg.ekf_iterations == 1 and cfg.tracker == "ekf":
            # H and Psi at the predicted state: the EKF's own M_t
            self.pcrb = self.tracker.covariance.reshape(self.pcrb.shape)
        else:
            at = truth_flat if cfg.pcrb_evaluate_at == "true" else pred_flat
            psi = psi_true if cfg.pcrb_evaluate_at == "true" else psi_hat
            pcrb = pcrb_step(
                self.pcrb.reshape(n, 6, 6), self.f, self.q, measurement_jacobian(at, self.bs), psi
            )
            self.pcrb = pcrb.reshape(self.pcrb.shape)


def _diag(values: np.ndarray) -> np.ndarray:
    """(B, 4) -> (B, 4, 4) diagonal matrices (eq. MeasurementNoise)."""
    out = np.zeros((*values.shape, values.shape[-1]))
    idx = np.arange(values.shape[-1])
    out[..., idx, idx] = values
    return out
