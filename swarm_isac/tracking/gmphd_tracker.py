"""One environment's GM-PHD tracker: the components of ``gmphd``, ``birth``, ``mixture`` and
``extract`` composed into a slot.

Each slot: predict the posterior (``gmphd.phd_predict``) and add the birth intensity (the
fixed ``edge`` components and the last slot's measurement-driven ones, predicted one slot),
labelling what joins; update with the slot's measurements (``gmphd.phd_update``); reduce
(``mixture.reduce_mixture``); extract the confirmed tracks (``extract.TrackExtractor``);
and draw the next slot's measurement-driven births from this slot's measurements.

Not yet batched over environments: a batch runs one tracker per environment (the mixtures
differ in size; each slot's update is vectorised over components and measurements).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from swarm_isac.tracking.birth import measurement_birth
from swarm_isac.tracking.extract import ExtractedTracks, ExtractionRules, TrackExtractor
from swarm_isac.tracking.gmphd import phd_predict, phd_update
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
    after the last ``step``."""

    def __init__(self, config: GmPhdConfig, f: np.ndarray, q: np.ndarray,
                 bs_position: np.ndarray) -> None:  # fmt: skip
        self.config, self.f, self.q, self.bs = config, f, q, bs_position
        self.labels = LabelSource()
        self.extractor = TrackExtractor(config.rules)
        self.posterior = GaussianMixture.empty(6)
        self._births = GaussianMixture.empty(6)  # measurement-driven, for the next slot

    def _predict(self) -> GaussianMixture:
        """This slot's predicted intensity: survivors, then births (labelled)."""
        cfg = self.config
        parts = [phd_predict(self.posterior, self.f, self.q, cfg.survival_probability)]
        parts += [] if cfg.edge is None else [cfg.edge]
        parts.append(phd_predict(self._births, self.f, self.q, 1.0))
        return self.labels.label(GaussianMixture.concatenate(*parts))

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
        confirmed tracks."""
        cfg = self.config
        predicted = self._predict()
        p_d = detection_probability
        p_d = p_d(predicted) if callable(p_d) else p_d
        updated, explained = phd_update(
            predicted, measurements, meas_cov, self.bs, p_d, cfg.clutter_density
        )
        self.posterior = reduce_mixture(updated, cfg.reduction, self.labels)
        births = measurement_birth(measurements, meas_cov, self.bs, cfg.birth_weight,
                                   cfg.birth_transverse_velocity_var, explained)  # fmt: skip
        if callable(detection_probability) and len(births):
            # a detection where no sensor could detect a target is clutter's: each birth
            # weighed by p_D at its measurement under this slot's beams
            births = births.with_weights(births.weights * detection_probability(births))
        self._births = births.take(births.weights >= cfg.reduction.prune_threshold)
        return self.extractor.step(self.posterior)
