"""One environment's GM-PHD tracker: the components of ``gmphd``, ``birth``, ``mixture`` and
``extract`` composed into a slot.

Each slot: predict the posterior (``gmphd.phd_predict``) and add the birth intensity (the
fixed ``edge`` components and the last slot's measurement-driven ones, predicted one slot),
labelling what joins; update with the slot's measurements (``gmphd.phd_update``); reduce
(``mixture.reduce_mixture``); extract the confirmed tracks (``extract.TrackExtractor``);
and draw the next slot's measurement-driven births from this slot's measurements.

The phases (``predict``, ``update``, the reduction, ``births``, ``finish``) are public so
that a batch of trackers can run each one over every environment at once where it pays:
the prediction (``predict_all``), p_D's SINRs, the update (``update_all``), the merge and
the births (``births_all``) (``env.rfs.GmPhdBank``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from swarm_isac.tracking.birth import measurement_birth
from swarm_isac.tracking.extract import ExtractedTracks, ExtractionRules, TrackExtractor
from swarm_isac.tracking.gmphd import phd_predict, phd_update_all
from swarm_isac.tracking.mixture import (
    GaussianMixture,
    LabelSource,
    MixtureReduction,
    reduce_mixture,
)


@dataclass(frozen=True)
class GmPhdConfig:
    """The filter's parameters. survival_probability: p_S per slot; clutter_density: kappa
    (1 / (m rad^2 m/s)), the clutter rate over the measurement space's volume;
    birth_weight: a measurement-driven birth's weight (0: none); birth_transverse_velocity_var:
    its transverse velocity variance (m^2/s^2); edge: fixed birth components
    (``birth.edge_birth``) added every slot, or None."""

    survival_probability: float = 0.99
    clutter_density: float = 1e-6
    birth_weight: float = 0.05
    birth_transverse_velocity_var: float = 100.0
    edge: GaussianMixture | None = None
    reduction: MixtureReduction = field(default_factory=MixtureReduction)
    rules: ExtractionRules = field(default_factory=ExtractionRules)


class GmPhdTracker:
    """One environment's tracker (module docstring) with the tracker's F (6, 6), Q (6, 6)
    (``motion``) about the BS at ``bs_position`` (3,) m. ``posterior``: the reduced mixture
    after the last ``step``; ``pending_births``: the measurement-driven births that join the
    next slot's prediction."""

    def __init__(self, config: GmPhdConfig, f: np.ndarray, q: np.ndarray,
                 bs_position: np.ndarray) -> None:  # fmt: skip
        self.config, self.f, self.q, self.bs = config, f, q, bs_position
        self.labels = LabelSource()
        self.extractor = TrackExtractor(config.rules)
        self.posterior = GaussianMixture.empty(6)
        self.pending_births = GaussianMixture.empty(6)  # measurement-driven, for the next slot

    def predict(self) -> GaussianMixture:
        """This slot's predicted intensity: survivors, then births (labelled). ``predict_all``
        of one tracker."""
        return predict_all([self])[0]

    def update(
        self, predicted: GaussianMixture, measurements: np.ndarray, meas_cov: np.ndarray,
        p_d: float | np.ndarray,
    ) -> tuple[GaussianMixture, np.ndarray, float]:  # fmt: skip
        """Proposition 2 (``phd_update``) with p_D, a scalar or (J,) per predicted component;
        the pairs that the reduction would prune are never formed. Returns (the updated
        mixture, ``explained`` (Z,), the weight of the pairs not formed). ``update_all``
        of one tracker."""
        return update_all([self], [predicted], [(measurements, meas_cov)], [p_d])[0]

    def births(
        self, measurements: np.ndarray, meas_cov: np.ndarray, explained: np.ndarray
    ) -> GaussianMixture:
        """The next slot's measurement-driven births, before any weighing by p_D.
        ``births_all`` of one tracker."""
        return births_all([self], [(measurements, meas_cov)], [explained])[0]

    def finish(
        self, posterior: GaussianMixture, births: GaussianMixture, births_p_d: np.ndarray | None
    ) -> None:
        """Keep the reduced ``posterior`` and the ``births`` (each weighed by its p_D
        ``births_p_d`` where given: a detection where no sensor could detect a target is
        clutter's), pruned. The confirmed tracks are then the book's (``extractor``, or one
        ``extract.TrackBook`` for a batch of trackers)."""
        self.posterior = posterior
        if births_p_d is not None:
            births = births.with_weights(births.weights * births_p_d)
        self.pending_births = births.take(births.weights >= self.config.reduction.prune_threshold)

    def step(
        self,
        measurements: np.ndarray,
        meas_cov: np.ndarray,
        detection_probability: float | Callable[[GaussianMixture], np.ndarray] = 1.0,
    ) -> ExtractedTracks:
        """One slot with measurements (Z, 4) [d, theta, varphi, v] and their Psi (Z, 4, 4);
        detection_probability: p_D, a scalar or a function of the predicted mixture (J
        components) giving each component's p_D (J,) (from the SINR at its mean, say); a
        function also weighs each measurement-driven birth by its p_D. Returns the
        confirmed tracks. (``env.rfs.GmPhdBank`` runs these phases over a batch.)"""
        p_d = detection_probability
        predicted = self.predict()
        updated, explained, pruned = self.update(
            predicted, measurements, meas_cov, p_d(predicted) if callable(p_d) else p_d
        )
        posterior = reduce_mixture(updated, self.config.reduction, self.labels, pruned)
        births = self.births(measurements, meas_cov, explained)
        weigh = callable(p_d) and len(births) > 0
        self.finish(posterior, births, p_d(births) if weigh else None)
        return self.extractor.step(self.posterior)


def update_all(
    trackers: list[GmPhdTracker], predicted: list[GaussianMixture],
    measurement_sets: list[tuple[np.ndarray, np.ndarray]], p_d: list[float | np.ndarray],
) -> list[tuple[GaussianMixture, np.ndarray, float]]:  # fmt: skip
    """``GmPhdTracker.update`` of B trackers of one configuration and BS, each with its
    predicted mixture, measurement set ((Z, 4), (Z, 4, 4)) and p_D, at once
    (``phd_update_all``)."""
    cfg, bs = trackers[0].config, trackers[0].bs
    zs, psis = zip(*measurement_sets, strict=True)
    threshold = cfg.reduction.prune_threshold
    updates = phd_update_all(list(predicted), list(zs), list(psis), bs, list(p_d),
                             cfg.clutter_density, threshold)  # fmt: skip
    out = []
    for (updated, explained), prior in zip(updates, predicted, strict=True):
        detected = updated.weights[: len(updated) - len(prior)]  # then the missed copies
        out.append((updated, explained, max(float(explained.sum() - detected.sum()), 0.0)))
    return out


def _split(mixture: GaussianMixture, sizes: list[int]) -> list[GaussianMixture]:
    """``mixture``'s components in consecutive runs of ``sizes``."""
    ends = np.cumsum(sizes)
    return [mixture.take(slice(end - size, end)) for size, end in zip(sizes, ends, strict=True)]


def predict_all(trackers: list[GmPhdTracker]) -> list[GaussianMixture]:
    """``GmPhdTracker.predict`` of B trackers of one configuration: every survivor and every
    birth predicted in one call each, each tracker's then labelled by its own source."""
    cfg, f, q = trackers[0].config, trackers[0].f, trackers[0].q
    posteriors, births = [t.posterior for t in trackers], [t.pending_births for t in trackers]
    survivors = phd_predict(GaussianMixture.concatenate(*posteriors), f, q,
                            cfg.survival_probability)  # fmt: skip
    born = phd_predict(GaussianMixture.concatenate(*births), f, q, 1.0)
    edge = [] if cfg.edge is None else [cfg.edge]
    own = _split(survivors, [len(m) for m in posteriors])
    new = _split(born, [len(m) for m in births])
    return [tracker.labels.label(GaussianMixture.concatenate(mine, *edge, born_here))
            for tracker, mine, born_here in zip(trackers, own, new, strict=True)]  # fmt: skip


def births_all(
    trackers: list[GmPhdTracker], measurement_sets: list[tuple[np.ndarray, np.ndarray]],
    explained: list[np.ndarray],
) -> list[GaussianMixture]:  # fmt: skip
    """``GmPhdTracker.births`` of B trackers of one configuration and BS, each from its
    measurement set ((Z, 4), (Z, 4, 4)) and ``explained`` (Z,), in one call."""
    cfg, bs = trackers[0].config, trackers[0].bs
    zs, psis = zip(*measurement_sets, strict=True)
    born = measurement_birth(
        np.concatenate(zs), np.concatenate(psis), bs, cfg.birth_weight,
        cfg.birth_transverse_velocity_var, np.concatenate(explained),
    )  # fmt: skip
    return _split(born, [z.shape[0] for z in zs])
