"""The GM-PHD predictor, updater and reducer against Stone Soup's (the reference).

Stone Soup's measurement conventions differ from ours (elevation against the polar angle
theta, the bearing's origin and sense, the range rate's sign), so the reference runs on a
Stone Soup measurement model that wraps our h and its Jacobian exactly, its angles as
Stone Soup ``Bearing``s so that its residuals wrap as ours do; the transition model is our
F and Q in Stone Soup's ``LinearGaussianTimeInvariantTransitionModel``. The comparison
isolates the filter's math.

Two conventions differ and are bridged here, not in the filter: Stone Soup's
``PHDUpdater`` applies p_S in the update to every component not tagged "birth" (and drops a
birth component's missed copy), Vo & Ma apply p_S in the prediction to the survivors and
keep every missed copy. The reference therefore predicts the survivors with Stone Soup's
``KalmanPredictor``, takes p_S w as their weight, appends the births, and runs the
hypothesiser on an identity predictor with the updater's p_S = 1.
"""

from __future__ import annotations

import datetime

import numpy as np
import pytest

from swarm_isac.tracking.birth import measurement_birth
from swarm_isac.tracking.gmphd import phd_predict, phd_update
from swarm_isac.tracking.measurement import measure, measurement_jacobian
from swarm_isac.tracking.mixture import (
    GaussianMixture,
    LabelSource,
    MixtureReduction,
    reduce_mixture,
)
from swarm_isac.tracking.motion import process_noise, transition_matrix

pytest.importorskip("stonesoup")
from stonesoup.base import Property  # noqa: E402
from stonesoup.hypothesiser.distance import DistanceHypothesiser  # noqa: E402
from stonesoup.hypothesiser.gaussianmixture import GaussianMixtureHypothesiser  # noqa: E402
from stonesoup.measures import Euclidean  # noqa: E402
from stonesoup.mixturereducer.gaussianmixture import GaussianMixtureReducer  # noqa: E402
from stonesoup.models.measurement.nonlinear import NonLinearGaussianMeasurement  # noqa: E402
from stonesoup.models.transition.linear import (  # noqa: E402
    LinearGaussianTimeInvariantTransitionModel,
)
from stonesoup.predictor.kalman import KalmanPredictor  # noqa: E402
from stonesoup.types.angle import Bearing  # noqa: E402
from stonesoup.types.array import StateVector  # noqa: E402
from stonesoup.types.detection import Detection  # noqa: E402
from stonesoup.types.state import TaggedWeightedGaussianState  # noqa: E402
from stonesoup.updater.kalman import ExtendedKalmanUpdater  # noqa: E402
from stonesoup.updater.pointprocess import PHDUpdater  # noqa: E402

BS = np.array([0.0, 0.0, 10.0])
DT, Q_INTENSITY = 1.0, 0.5
P_S, P_D = 0.97, 0.9
PSI = np.diag([2.0**2, 0.01**2, 0.01**2, 0.5**2])
# clutter: uniform over d, theta, varphi, v in these bounds (varphi clear of the +-pi cut)
CLUTTER_BOUNDS = np.array([[100.0, 1000.0], [0.5, np.pi / 2], [0.0, np.pi / 2], [-20.0, 20.0]])
CLUTTER_RATE = 5.0
KAPPA = CLUTTER_RATE / np.prod(np.diff(CLUTTER_BOUNDS, axis=1))
REDUCTION = MixtureReduction(prune_threshold=1e-5, merge_threshold=4.0, max_components=40)
T0 = datetime.datetime(2026, 1, 1)


class BsMeasurement(NonLinearGaussianMeasurement):
    """Our h = [d, theta, varphi, v] about the BS and its Jacobian, as a Stone Soup model."""

    bs_position: np.ndarray = Property(doc="BS position (3,) m")

    @property
    def ndim_meas(self) -> int:
        return 4

    def function(self, state, noise=False, **kwargs):
        z = measure(np.asarray(state.state_vector, float)[:, 0], self.bs_position)
        return StateVector([z[0], Bearing(z[1]), Bearing(z[2]), z[3]])

    def jacobian(self, state, **kwargs):
        return measurement_jacobian(np.asarray(state.state_vector, float)[:, 0], self.bs_position)


def sensor(meas_cov: np.ndarray) -> BsMeasurement:
    return BsMeasurement(ndim_state=6, mapping=(0, 1, 2), noise_covar=meas_cov, bs_position=BS)


def slot_measurements(rng, truths: np.ndarray) -> np.ndarray:
    """The true targets' detections (each with probability P_D, noise PSI) and Poisson
    clutter: (Z, 4)."""
    detected = truths[rng.random(len(truths)) < P_D]
    z = measure(detected, BS) + rng.multivariate_normal(np.zeros(4), PSI, len(detected))
    lo, hi = CLUTTER_BOUNDS.T
    clutter = lo + (hi - lo) * rng.random((rng.poisson(CLUTTER_RATE), 4))
    return rng.permutation(np.concatenate([z, clutter]))


def to_stonesoup(mixture: GaussianMixture, timestamp) -> list[TaggedWeightedGaussianState]:
    return [
        TaggedWeightedGaussianState(
            StateVector(m), c, weight=w, tag=str(label), timestamp=timestamp
        )
        for w, m, c, label in zip(
            mixture.weights, mixture.means, mixture.covs, mixture.labels, strict=True
        )
    ]


def from_stonesoup(components) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
    weights = np.array([float(c.weight) for c in components])
    means = np.array([np.asarray(c.state_vector, float)[:, 0] for c in components])
    covs = np.array([np.asarray(c.covar, float) for c in components])
    return weights, means, covs, [str(c.tag) for c in components]


def canonical(weights: np.ndarray, means: np.ndarray) -> np.ndarray:
    """An order independent of the pipelines' (weight ties at the merge cap broken by x)."""
    return np.lexsort((np.round(means[:, 0], 6), -np.round(weights, 12)))


class Reference:
    """Stone Soup's GM-PHD pipeline (module docstring) with our F, Q and h."""

    def __init__(self, use_joseph_cov: bool) -> None:
        f, q = transition_matrix(DT), process_noise(DT, Q_INTENSITY)
        self.predictor = KalmanPredictor(LinearGaussianTimeInvariantTransitionModel(f, q))
        still = KalmanPredictor(
            LinearGaussianTimeInvariantTransitionModel(np.eye(6), np.zeros((6, 6)))
        )
        ekf = ExtendedKalmanUpdater(measurement_model=None, use_joseph_cov=use_joseph_cov)
        self.hypothesiser = GaussianMixtureHypothesiser(
            DistanceHypothesiser(still, ekf, Euclidean(mapping=[0]), missed_distance=np.inf),
            order_by_detection=True,
        )
        self.updater = PHDUpdater(
            ekf, clutter_spatial_density=KAPPA, prob_detection=P_D, prob_survival=1.0
        )
        self.reducer = GaussianMixtureReducer(
            prune_threshold=REDUCTION.prune_threshold,
            merge_threshold=REDUCTION.merge_threshold,
            max_number_components=REDUCTION.max_components,
        )

    def step(self, posterior, births: GaussianMixture, measurements, timestamp):
        predicted = []
        for component in posterior:
            pred = self.predictor.predict(component, timestamp=timestamp)
            predicted.append(
                TaggedWeightedGaussianState(
                    pred.state_vector,
                    pred.covar,
                    weight=P_S * float(component.weight),
                    tag=component.tag,
                    timestamp=timestamp,
                )
            )
        births_pred = self.predictor_births(births, timestamp)
        detections = [
            Detection(
                StateVector([z[0], Bearing(z[1]), Bearing(z[2]), z[3]]),
                timestamp=timestamp,
                measurement_model=sensor(PSI),
            )
            for z in measurements
        ]
        hypotheses = self.hypothesiser.hypothesise(predicted + births_pred, detections, timestamp)
        updated = list(self.updater.update(hypotheses))
        snapshot = from_stonesoup(updated)  # the reducer changes the weights in place
        return snapshot, self.reducer.reduce(updated)

    def predictor_births(self, births: GaussianMixture, timestamp):
        previous = timestamp - datetime.timedelta(seconds=DT)
        out = []
        for component in to_stonesoup(births, previous):
            pred = self.predictor.predict(component, timestamp=timestamp)
            out.append(
                TaggedWeightedGaussianState(
                    pred.state_vector,
                    pred.covar,
                    weight=float(component.weight),
                    tag=component.tag,
                    timestamp=timestamp,
                )
            )
        return out


def prior_mixture(rng, labels: LabelSource) -> tuple[GaussianMixture, np.ndarray]:
    """Three targets and two weak spurious components; the targets' true states (3, 6)."""
    truths = np.array(
        [
            [300.0, 250.0, 120.0, -5.0, 4.0, 0.0],
            [500.0, 150.0, 90.0, 3.0, -6.0, 1.0],
            [200.0, 600.0, 150.0, 0.0, -8.0, 0.0],
        ]
    )
    spurious = np.array(
        [[700.0, 300.0, 200.0, 0.0, 0.0, 0.0], [250.0, 260.0, 110.0, 0.0, 0.0, 0.0]]
    )
    means = np.concatenate([truths + rng.normal(0.0, 2.0, truths.shape), spurious])
    covs = np.stack([np.diag(rng.uniform(1.0, 16.0, 6)) for _ in range(5)])
    weights = np.array([0.9, 0.8, 0.95, 0.05, 0.2])
    mixture = GaussianMixture(weights, means, covs, labels.fresh(5))
    return mixture, truths


@pytest.mark.parametrize("use_joseph_cov", [True, False])
def test_gmphd_equals_stone_soup_over_slots(use_joseph_cov):
    """Eight slots with clutter and measurement-driven births: the update's components and
    the reduced mixture's weights, means and covariances equal Stone Soup's to 1e-9 (1e-9
    relative on the covariances of Stone Soup's non-Joseph form), labels too."""
    rng = np.random.default_rng(7)
    labels = LabelSource()
    ours, truths = prior_mixture(rng, labels)
    theirs = to_stonesoup(ours, T0)
    f, q = transition_matrix(DT), process_noise(DT, Q_INTENSITY)
    births = GaussianMixture.empty(6)
    reference = Reference(use_joseph_cov)
    worst = dict.fromkeys(("weight", "mean", "cov"), 0.0)
    sizes, relabelled, capped = [], 0, 0
    for slot in range(1, 9):
        timestamp = T0 + datetime.timedelta(seconds=slot * DT)
        truths = truths @ f.T
        measurements = slot_measurements(rng, truths)
        born = labels.label(births)
        predicted = GaussianMixture.concatenate(
            phd_predict(ours, f, q, P_S), phd_predict(born, f, q, 1.0)
        )
        updated, _ = phd_update(
            predicted, measurements, np.broadcast_to(PSI, (len(measurements), 4, 4)), BS, P_D, KAPPA
        )
        ours = reduce_mixture(updated, REDUCTION, labels)
        their_updated, theirs = reference.step(theirs, born, measurements, timestamp)
        for stage, (mine, ref) in {
            "update": (updated, their_updated),
            "reduced": (ours, theirs),
        }.items():
            w, m, c, tags = ref if stage == "update" else from_stonesoup(ref)
            assert len(mine) == len(w), (slot, stage)
            a, b = canonical(mine.weights, mine.means), canonical(w, m)
            dw = np.abs(mine.weights[a] - w[b]).max()
            dm = np.abs(mine.means[a] - m[b]).max()
            dc = np.abs(mine.covs[a] - c[b]).max()
            dc_rel = dc if use_joseph_cov else dc / max(1.0, np.abs(c).max())
            assert dw < 1e-9 and dm < 1e-9 and dc_rel < 1e-9, (slot, stage, dw, dm, dc)
            for name, value in zip(worst, (dw, dm, dc), strict=True):
                worst[name] = max(worst[name], value)
            original = [i for i, t in enumerate(np.array(tags)[b]) if len(t) < 36]
            assert all(str(mine.labels[a][i]) == np.array(tags)[b][i] for i in original)
        sizes.append((len(updated), len(ours)))
        relabelled += sum(len(t) >= 36 for t in from_stonesoup(theirs)[3])  # Stone Soup's uuids
        capped += int((ours.weights == 1.0).sum())
        births = measurement_birth(
            measurements, np.broadcast_to(PSI, (len(measurements), 4, 4)), BS, 0.05, 100.0
        )
    print(f"joseph={use_joseph_cov} max abs diff {worst}; (updated, reduced) sizes {sizes}")
    assert max(s for s, _ in sizes) > 50  # clutter and births give the updater real work
    assert all(s < u for u, s in sizes)  # the reducer pruned or merged every slot
    assert relabelled > 0 and capped > 0  # duplicate labels and the merge cap were exercised
