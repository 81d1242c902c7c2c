"""The environment core's GM-PHD tracker (``tracker: gm-phd``) and every tracker's GOSPA.

With ``tracker: gm-phd`` the core's tracker is told neither how many targets there are nor
which echo came from which: each slot and environment it gets a measurement set,
- one measurement per detected target: the CI fusion over the sensors that detected it
  (``isac.detection.draw_detections``; with ``detection: perfect`` every target, the EKF's
  y and Psi bit for bit);
- plus every sensor's clutter (``isac.detection.draw_clutter``, ``clutter_rate`` per sensor
  and slot, on the detection stream). A false detection is an echo at the square-law
  detector's threshold: its Psi is eq. SensingCRB at SINR = ln(1 / P_FA) (the threshold in
  noise units, 9.6 dB at P_FA 1e-4), the same for every sensor.
The filter (``tracking.gmphd_tracker``: Vo & Ma 2006 with measurement-driven births, pruning,
merging and labelled extraction) uses clutter intensity kappa = S ``clutter_intensity`` over
the region (S sensors report into one set) and, for each component, p_D = P(a weighted
sensor detects) of the detection model at the component's mean under the slot's beams
(``isac.links.point_sensing_sinrs``: line of sight, no fading, the target beam that
illuminates the point most as its signal, every other beam interference); the
measurement-driven births are weighed by the same p_D at their means (a detection where no
sensor could see a target is clutter's).

The policies observe K target slots, (B, K, 6) and (B, K, 6, 6), as with the EKF. Rule: a
newly confirmed track (labels in increasing order, i.e. order of birth) takes the free slot
whose predicted position is nearest its mean; it keeps that slot until the track is deleted.
A slot without a track holds its last estimate propagated by the motion model (F, Q: the
covariance grows), starting from the EKF's initial estimate (zeta_0, or drawn within M_0).
GOSPA counts every confirmed track, slotted or not.

The bank runs one ``GmPhdTracker`` per environment and each of its phases over the batch:
p_D's SINRs for the components of blocks of environments in one call each, the update
(``gmphd_tracker.update_all``) and the reduction's merge (``mixture.merge_all``) over
blocks of environments padded together (the mixtures differ in size), the prediction and
the births on all environments' components at once, and the track books as one table
(``extract.TrackBook``); each environment's measurement set and target slots are filled
one environment at a time. Everything around it (links, detections, clutter, the PCRB) is
batched.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm_isac.config import SystemConfig, db_to_linear
from swarm_isac.isac.crb import sensing_crb
from swarm_isac.isac.detection import (
    SurveillanceRegion,
    clutter_intensity,
    detection_probability,
    draw_clutter,
    draw_detections,
    sensor_sinrs,
)
from swarm_isac.isac.links import LinkReport, point_sensing_sinrs
from swarm_isac.tracking.ekf import covariance_update, predict_covariance
from swarm_isac.tracking.extract import ExtractedTracks, ExtractionRules, TrackBook
from swarm_isac.tracking.gmphd import PAD_OFFSET_M
from swarm_isac.tracking.gmphd_tracker import (
    GmPhdConfig,
    GmPhdTracker,
    births_all,
    predict_all,
    update_all,
)
from swarm_isac.tracking.measurement import measurement_jacobian
from swarm_isac.tracking.metrics import gospa
from swarm_isac.tracking.mixture import GaussianMixture, MixtureReduction, reduce_mixtures

P_D_BLOCK = 64  # _p_d: environments per call (at B = 1024, 15-20 % faster than one call)


@dataclass(frozen=True)
class TrackMetrics:
    """One slot's multi-target scores, batched over B: gospa (B,) m, GOSPA (alpha 2, the
    ``gmphd`` cut-off c and p) of the estimates' positions against the K true positions;
    localisation, missed, false (B,) m^p, its parts (summing to gospa^p); false_tracks (B,)
    int, estimates GOSPA leaves unassigned; tracked (B, K) bool, an estimate within c of
    target k; present (B, K) bool, the targets in the air (the others are not scored);
    matched_label (B, K) int, the label of the estimate GOSPA assigns to target k (-1: none;
    for ekf/imm estimate k's label is k); label_switches (B,) int, the targets whose
    assigned label differs from the one last assigned to them (``label_switches``)."""

    gospa: np.ndarray
    localisation: np.ndarray
    missed: np.ndarray
    false: np.ndarray
    false_tracks: np.ndarray
    tracked: np.ndarray
    present: np.ndarray
    matched_label: np.ndarray
    label_switches: np.ndarray


def track_metrics(
    cfg: SystemConfig,
    truth: np.ndarray,
    estimates: np.ndarray,
    mask: np.ndarray | None,
    present: np.ndarray,
    labels: np.ndarray | None,
    last_label: np.ndarray,
) -> TrackMetrics:
    """``TrackMetrics`` of truth (B, K, >=3) against estimates (B, M, >=3) (positions m are
    the first three), mask (B, M) bool the real estimates (None: all), present (B, K) bool
    the targets in the air, labels (B, M) int the estimates' labels (None: their indices)
    and last_label (B, K) int the label last assigned to each target (-1: none yet)."""
    c, p = cfg.gmphd.gospa_cutoff_m, cfg.gmphd.gospa_p
    t, e = truth[..., :3], estimates[..., :3]
    score = gospa(t, e, c, p, truth_mask=present, estimate_mask=mask)
    real = np.ones(e.shape[:2], bool) if mask is None else mask
    gap = np.linalg.norm(t[:, :, None] - e[:, None], axis=-1)  # (B, K, M)
    tracked = (np.where(real[:, None], gap, np.inf) < c).any(axis=-1) & present
    labels = np.broadcast_to(np.arange(e.shape[1]), e.shape[:2]) if labels is None else labels
    found = score.matched >= 0  # (B, K); the -1 column: the label of "no estimate"
    none = np.full((labels.shape[0], 1), -1)
    matched = np.take_along_axis(np.concatenate([labels, none], axis=1), score.matched, 1)
    switches = (found & (last_label >= 0) & (matched != last_label)).sum(axis=1)
    return TrackMetrics(score.distance, score.localisation, score.missed, score.false,
                        real.sum(axis=1) - score.assigned, tracked, present.copy(), matched,
                        switches)  # fmt: skip


def detected_pcrb_step(
    pcrb: np.ndarray, f: np.ndarray, q: np.ndarray, truth: np.ndarray, bs: np.ndarray,
    variance: np.ndarray,
) -> np.ndarray:  # fmt: skip
    """The PCRB conditioned on the slot's detections, at the true states: eq. PCRB with H at
    truth (R, 6) and Psi = diag(variance) (R, 4), the CI fusion of the sensors that detected
    (``Detections.variance``); a target no sensor detected gains no data information (the
    prior step only). pcrb (R, 6, 6). Independent of the tracker and its association."""
    predicted = predict_covariance(pcrb, f, q)
    seen = np.isfinite(variance).all(axis=-1)
    psi = np.zeros((*variance.shape, 4))
    psi[..., np.arange(4), np.arange(4)] = np.where(seen[:, None], variance, 1.0)
    updated = covariance_update(predicted, measurement_jacobian(truth, bs), psi)[0]
    return np.where(seen[:, None, None], updated, predicted)


def sensor_detection(cfg: SystemConfig, sinr: np.ndarray) -> np.ndarray:
    """Each sensor's P_D (``detection_probability``) at sensing SINRs ``sinr`` (B, S, K)
    linear times the detector's integration gain (``detection_gain_db``): (B, S, K)."""
    gained = sinr * db_to_linear(cfg.detection_gain_db)
    return detection_probability(gained, cfg.p_fa, cfg.detection)


def p_detect_any(cfg: SystemConfig, sinr: np.ndarray) -> np.ndarray:
    """P(some sensor with a positive CI weight detects), (B, K), at each sensor's sensing
    SINR ``sinr`` (B, S, K) (``sensor_detection``, independent draws)."""
    p = sensor_detection(cfg, sinr)
    weighted = np.asarray(cfg.weights) > 0
    return 1.0 - np.prod(1.0 - p[:, weighted], axis=1)


@dataclass(frozen=True)
class Cues:
    """Where tentative targets may be: each environment's heaviest PHD components that no
    confirmed track holds, predicted to the next slot (F). states: (B, C, 6) m, m/s;
    weights: (B, C) each one's weight, heaviest first, 0 where an environment has fewer
    than C (its state then zero)."""

    states: np.ndarray
    weights: np.ndarray


class GmPhdBank:
    """B environments' GM-PHD trackers behind the EKF's interface (module docstring): flat
    (B K, ...) ``state_pred``, ``cov_pred`` after ``predict``; ``estimate``, ``covariance``
    and ``reinitialised`` (always False) after ``sense``; ``tracks``: each environment's
    confirmed tracks; ``slot_label`` (B, K) the label in each target slot (-1: none)."""

    def __init__(self, cfg: SystemConfig, bs: np.ndarray, f: np.ndarray, q: np.ndarray,
                 state: np.ndarray, cov: np.ndarray, batch: int) -> None:  # fmt: skip
        g, self.cfg, self.bs, self.f, self.q, self.batch = cfg.gmphd, cfg, bs, f, q, batch
        self.region = SurveillanceRegion.of(cfg)
        centre = self.region.bounds.mean(axis=1)
        kappa = float(clutter_intensity(centre, cfg.clutter_rate, self.region)) * (cfg.n_uavs + 1)
        self.filter_config = GmPhdConfig(
            g.survival_probability, kappa, g.birth_weight,
            g.birth_transverse_velocity_sigma_mps**2, None,
            MixtureReduction(g.prune_threshold, g.merge_threshold, g.max_components),
            ExtractionRules(g.confirm_threshold, g.confirm_m, g.confirm_n,
                            g.delete_threshold, g.delete_slots),
        )  # fmt: skip
        self.trackers = [GmPhdTracker(self.filter_config, f, q, bs) for _ in range(batch)]
        self.book = TrackBook(self.filter_config.rules)  # every environment's tracks
        self.slot_label = np.full((batch, cfg.n_targets), -1)
        self.estimate, self.covariance = state.copy(), cov.copy()
        self.reinitialised = np.zeros(state.shape[0], dtype=bool)
        empty = ExtractedTracks(np.zeros(0, np.int64), np.zeros((0, 6)), np.zeros((0, 6, 6)),
                                np.zeros(0))  # fmt: skip
        self.tracks = [empty] * batch
        threshold = np.array(-np.log(cfg.p_fa))  # a false alarm: an echo at the threshold
        self.clutter_variance = sensing_crb(threshold, cfg.kappas, cfg.bandwidth_hz,
                                            cfg.crb_sinr_power)  # (4,)  # fmt: skip

    def predict(self) -> None:
        """Every slot's state and covariance one slot on (F, Q)."""
        self.state_pred = self.estimate @ self.f.T
        self.cov_pred = predict_covariance(self.covariance, self.f, self.q)

    def sense(self, rng, measurement: np.ndarray, noise: np.ndarray, at_truth: LinkReport,
              uav_positions: np.ndarray, beams: np.ndarray, pcrb: np.ndarray,
              truth: np.ndarray, present: np.ndarray) -> np.ndarray:  # fmt: skip
        """One slot: draw detections and clutter on ``rng`` (the detection stream, None for
        perfect detection and no clutter), build each environment's measurement set, step
        its filter, and fill the target slots. measurement: (B K, 4) h(zeta_true); noise:
        (B, K, 4) N(0, 1) (the measurement stream); at_truth: the links at the true states
        (association unknown); uav_positions (B, N, 3) m and beams (B, M, N+K) the slot's,
        for each component's p_D; pcrb (B, K, 6, 6) the last slot's; truth (B, K, 6);
        present (B, K) bool, the targets in the air (the others echo nothing).
        Returns this slot's PCRB (``detected_pcrb_step``), (B, K, 6, 6)."""
        cfg, b = self.cfg, self.batch
        measurement = measurement.reshape(noise.shape)
        crbs = sensing_crb(sensor_sinrs(at_truth), cfg.kappas, cfg.bandwidth_hz,
                           cfg.crb_sinr_power)  # (B, S, K, 4)  # fmt: skip
        p_true = sensor_detection(cfg, sensor_sinrs(at_truth)) * present[:, None, :]
        found = draw_detections(rng, measurement, noise, crbs, np.asarray(cfg.weights), p_true)
        sensors = cfg.n_uavs + 1
        clutter = (draw_clutter(rng, b, sensors, cfg.clutter_rate, self.region)
                   if cfg.clutter_rate > 0 else None)  # fmt: skip
        sets = [self._measurement_set(found, clutter, env) for env in range(b)]
        # the trackers' phases (``GmPhdTracker.step``), each over the batch
        trackers = self.trackers
        predicted = predict_all(trackers)
        p_d = self._p_d(predicted, uav_positions, beams)
        updated, explained, pruned = zip(*update_all(trackers, predicted, sets, p_d), strict=True)
        labels = [t.labels for t in trackers]
        posteriors = reduce_mixtures(list(updated), self.filter_config.reduction, labels,
                                     list(pruned))  # fmt: skip
        births = births_all(trackers, sets, list(explained))
        births_p_d = self._p_d(births, uav_positions, beams)
        for tracker, posterior, born, born_p_d in zip(trackers, posteriors, births, births_p_d,
                                                      strict=True):  # fmt: skip
            tracker.finish(posterior, born, born_p_d)
        self.tracks = self.book.step(posteriors)
        for env in range(b):
            self._fill_slots(env)
        n = truth.shape[0] * truth.shape[1]
        step = detected_pcrb_step(pcrb.reshape(n, 6, 6), self.f, self.q, truth.reshape(n, 6),
                                  self.bs, found.variance.reshape(n, 4))  # fmt: skip
        return step.reshape(pcrb.shape)

    def _measurement_set(self, found, clutter, env: int) -> tuple[np.ndarray, np.ndarray]:
        """Environment ``env``'s measurement set: its detections, then its clutter; returns
        (Z, 4) measurements and their (Z, 4, 4) Psi."""
        seen = found.detected[env]
        z, var = [found.measurement[env][seen]], [found.variance[env][seen]]
        if clutter is not None:
            false = clutter.measurement[env][clutter.mask[env]]
            z.append(false)
            var.append(np.broadcast_to(self.clutter_variance, false.shape))
        z_all, var_all = np.concatenate(z), np.concatenate(var)
        psi = np.zeros((*var_all.shape, 4))
        psi[:, np.arange(4), np.arange(4)] = var_all
        return z_all, psi

    def _p_d(self, mixtures: list[GaussianMixture], uav_positions: np.ndarray,
             beams: np.ndarray) -> list[np.ndarray]:  # fmt: skip
        """Each environment's components' p_D (``p_detect_any`` at their means under the
        slot's beams), ``P_D_BLOCK`` environments in one call (their means padded to the
        block's largest J): B arrays (J_b,)."""
        out = []
        for start in range(0, self.batch, P_D_BLOCK):
            block, rows = mixtures[start : start + P_D_BLOCK], slice(start, start + P_D_BLOCK)
            j = max(len(mx) for mx in block)
            points = np.broadcast_to(self.bs + PAD_OFFSET_M, (len(block), j, 3)).copy()
            for row, mx in enumerate(block):  # the padding: any point in the air, p_D unused
                points[row, : len(mx)] = mx.means[:, :3]
            sinrs = point_sensing_sinrs(self.cfg, uav_positions[rows], points, beams[rows])
            p_d = p_detect_any(self.cfg, sinrs)
            out.extend(p_d[row, : len(mx)] for row, mx in enumerate(block))
        return out

    def _fill_slots(self, env: int) -> None:
        """The target slots of environment ``env`` from its confirmed tracks (module rule)."""
        k = self.cfg.n_targets
        tracks, labels = self.tracks[env], self.slot_label[env]
        rows = slice(env * k, (env + 1) * k)
        est, cov = self.state_pred[rows].copy(), self.cov_pred[rows].copy()
        labels[~np.isin(labels, tracks.labels)] = -1  # deleted: the slot is free
        for i in np.argsort(tracks.labels):
            label = tracks.labels[i]
            if label in labels:
                continue
            free = np.flatnonzero(labels < 0)
            if free.size == 0:
                break  # more confirmed tracks than slots: GOSPA still counts them
            gap = np.linalg.norm(est[free, :3] - tracks.means[i, :3], axis=-1)
            labels[free[np.argmin(gap)]] = label
        for slot, label in enumerate(labels):
            if label >= 0:
                i = int(np.flatnonzero(tracks.labels == label)[0])
                est[slot], cov[slot] = tracks.means[i], tracks.covs[i]
        self.estimate[rows], self.covariance[rows] = est, cov

    def cues(self, count: int) -> Cues:
        """The ``count`` heaviest unconfirmed components of each posterior, predicted one
        slot on (``Cues``; none before the first slot)."""
        states, weights = np.zeros((self.batch, count, 6)), np.zeros((self.batch, count))
        for env, tracker in enumerate(self.trackers):
            mx = tracker.posterior
            free = np.flatnonzero(~np.isin(mx.labels, self.tracks[env].labels))
            heaviest = free[np.argsort(-mx.weights[free], kind="stable")[:count]]
            states[env, : heaviest.size] = mx.means[heaviest] @ self.f.T
            weights[env, : heaviest.size] = mx.weights[heaviest]
        return Cues(states, weights)

    def confirmed(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every environment's confirmed track means padded, (B, M, 6), their mask (B, M)
        and labels (B, M) int (-1 where padded)."""
        m = max(len(t) for t in self.tracks)
        means, mask = np.zeros((self.batch, m, 6)), np.zeros((self.batch, m), bool)
        labels = np.full((self.batch, m), -1)
        for env, tracks in enumerate(self.tracks):
            means[env, : len(tracks)], mask[env, : len(tracks)] = tracks.means, True
            labels[env, : len(tracks)] = tracks.labels
        return means, mask, labels
