"""Detection and clutter on the paper's physics: which echoes each sensor detects, what a
detected target's measurement is, and the false detections (clutter) besides.

Sensors s = 0..N are [BS, u_1..u_N], the order of the CI fusion weights (eq. FusedCRB). Every
sensor estimates the same parameters about the BS, [d, theta, varphi, v] (eq.
CartesianTosphericalTransformation, ``tracking.measurement.measure``), so all of them share
one measurement space and one surveillance region.

- Detection (``detection``): sensor s detects target k in a slot with probability
  P_D = ``detection_probability(SINR_sk)``, independently of the other sensors, targets and
  slots. ``swerling1``: a Swerling 1 target (Rayleigh amplitude, drawn afresh each slot) seen
  by a square-law detector whose threshold gives the false-alarm probability P_FA (``p_fa``)
  in noise, P_D = P_FA^(1 / (1 + SINR)); ``perfect``: P_D = 1 (the paper's).
- A detected target's measurement is the core's today, y = h(zeta) + N(0, Psi), with Psi
  the CI fusion of the CRBs (eq. SensingCRB) of the sensors that detected it, their weights
  renormalised to sum to 1. When all sensors detect, Psi is today's fused CRB bit for bit, so
  ``perfect`` is today's model. The measurement is one per target, fused, and not one per
  sensor, because that is how the core makes it: one N(0, Psi_fused) draw per target. There
  are no per-sensor measurements to fuse, and fusing per-sensor draws by CI would not have
  the covariance Psi_fused.
- Clutter (``clutter_rate``): each sensor reports a Poisson number of false detections per
  slot, with mean ``clutter_rate``, uniform over the ``SurveillanceRegion`` in measurement
  space. The PHD filter's clutter intensity per sensor is ``clutter_intensity``,
  rate / volume.

Random draws take a ``BatchRng`` (``env.seeding``), or any numpy Generator, with (B, ...)
draws. Their stream is one of its own, spawned by ``BatchSeeds.spawn_per_environment()``
only when ``detection`` is not ``perfect`` or ``clutter_rate`` > 0, as Singer's stream is.
The streams that exist today then draw what they drew, so ``perfect`` with no clutter stays
bit for bit. Each environment's draws have a fixed shape (clutter positions are drawn up to
``clutter_cap``), so with per-environment streams environment b detects the same in a batch
of any size.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np

from swarm_isac.config import SystemConfig
from swarm_isac.isac.crb import fused_crb
from swarm_isac.isac.links import LinkReport

DetectionModel = Literal["perfect", "swerling1"]

# Tail probability of the Poisson count beyond ``clutter_cap``: counts are truncated there
CLUTTER_TAIL = 1e-12


class Draws(Protocol):
    """What the draws here need of a random stream: ``BatchRng`` or ``numpy.random.Generator``."""

    def random(self, size: tuple[int, ...]) -> np.ndarray: ...


def detection_probability(sinr: np.ndarray, p_fa: float, model: DetectionModel) -> np.ndarray:
    """P_D of an echo with sensing SINR ``sinr`` (..., linear) for false-alarm probability
    ``p_fa`` in (0, 1). ``swerling1``: P_FA^(1 / (1 + SINR)), so it is P_FA at SINR 0, rises
    monotonically, and goes to 1 as SINR grows. ``perfect``: 1. Returns (...,)."""
    sinr = np.asarray(sinr, dtype=float)
    if model == "perfect":
        return np.ones_like(sinr)
    if model == "swerling1":
        return np.power(p_fa, 1.0 / (1.0 + sinr))
    raise ValueError(f"detection: unknown model {model!r} (known: perfect, swerling1)")


def sensor_sinrs(report: LinkReport) -> np.ndarray:
    """Each sensor's sensing SINR (linear) for each target, (B, S, K) with sensors
    [BS, u_1..u_N], from a slot's ``LinkReport`` (sinr_bs_sensing (B, K), sinr_uav_sensing
    (B, K, N))."""
    uav = np.moveaxis(report.sinr_uav_sensing, 2, 1)
    return np.concatenate([report.sinr_bs_sensing[:, None, :], uav], axis=1)


@dataclass(frozen=True)
class Detections:
    """One slot's detections of the K targets by S sensors, batched over B.

    sensor_detected: (B, S, K) bool, sensor s detected target k. detected: (B, K) bool, a
    sensor with a positive fusion weight detected it. measurement: (B, K, 4) y = h(zeta) +
    N(0, Psi) [m, rad, rad, m/s], NaN where not detected. variance: (B, K, 4) diag(Psi) [m^2,
    rad^2, rad^2, (m/s)^2], the CI fusion over the sensors that detected, inf where none did.
    """

    sensor_detected: np.ndarray
    detected: np.ndarray
    measurement: np.ndarray
    variance: np.ndarray


def detected_fusion(
    sensor_crbs: np.ndarray, weights: np.ndarray, detected: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Eq. FusedCRB over the sensors that detected each target only.

    sensor_crbs: (B, S, K, 4) each sensor's CRBs (eq. SensingCRB, ``sensing_crb`` of
    ``sensor_sinrs``); weights: (S,) the CI weights [BS, u_1..u_N]; detected: (B, S, K) bool.
    The weights of the detecting sensors are renormalised to sum to 1. When all detect, the
    result is ``fused_crb`` of all, bit for bit. Returns (variance (B, K, 4), inf where no
    weighted sensor detected; seen (B, K) bool). The tracker's Psi at its predicted state
    is this same call on the predicted state's CRBs.
    """
    masked = np.where(detected[..., None], sensor_crbs, np.inf)  # 1/inf = 0: left out
    with np.errstate(divide="ignore"):
        fused = fused_crb(np.moveaxis(masked, 1, 2), weights)  # (B, K, 4)
    share = np.einsum("s,bsk->bk", weights, detected.astype(float))
    seen = share > 0.0
    scale = np.where(detected.all(axis=1) | ~seen, 1.0, share)  # CI: weights sum to 1
    return np.where(seen[..., None], fused * scale[..., None], np.inf), seen


def draw_detections(
    rng: Draws | None,
    measurement: np.ndarray,
    noise: np.ndarray,
    sensor_crbs: np.ndarray,
    weights: np.ndarray,
    p_detect: np.ndarray,
) -> Detections:
    """Which sensor detects which target this slot, and the targets' measurements.

    rng: the detection stream, one U[0, 1) draw per sensor and target; None draws nothing
    and detects where P_D >= 1 (``perfect``). measurement: (B, K, 4) h(zeta_true) without
    noise; noise: (B, K, 4) N(0, 1) draws (the core's measurement stream, as today);
    sensor_crbs: (B, S, K, 4); weights: (S,); p_detect: (B, S, K) P_D, from
    ``detection_probability`` of ``sensor_sinrs``. y = measurement + noise sqrt(variance),
    the core's y today when every sensor detects.
    """
    p_detect = np.asarray(p_detect, dtype=float)
    hit = p_detect >= 1.0 if rng is None else rng.random(p_detect.shape) < p_detect
    variance, seen = detected_fusion(sensor_crbs, weights, hit)
    with np.errstate(invalid="ignore"):
        y = measurement + noise * np.sqrt(variance)
    return Detections(hit, seen, np.where(seen[..., None], y, np.nan), variance)


@dataclass(frozen=True)
class SurveillanceRegion:
    """A box in measurement space [d, theta, varphi, v]: range_m (m), theta_rad (polar angle
    from the zenith, rad), varphi_rad (azimuth atan2(y, x), rad), radial_velocity_mps (m/s),
    each (low, high). Defaults (``SystemConfig``'s surveillance_* keys): d in [0, 300] m, the
    farthest any shipped scenario's target starts (any-target: sqrt(250^2 + 150^2) = 291.5 m),
    rounded up; theta in [0, pi/2], the upper hemisphere the upward-facing array sees; varphi
    in [-pi, pi], all round; v in [-20, 20] m/s, a small UAS's top speed."""

    range_m: tuple[float, float]
    theta_rad: tuple[float, float]
    varphi_rad: tuple[float, float]
    radial_velocity_mps: tuple[float, float]

    @classmethod
    def of(cls, cfg: SystemConfig) -> SurveillanceRegion:
        """The region of a configuration's surveillance_* keys."""
        return cls(
            cfg.surveillance_range_m,
            cfg.surveillance_theta_rad,
            cfg.surveillance_varphi_rad,
            cfg.surveillance_radial_velocity_mps,
        )

    @property
    def bounds(self) -> np.ndarray:
        """(4, 2): [low, high] of d, theta, varphi, v."""
        return np.array([self.range_m, self.theta_rad, self.varphi_rad, self.radial_velocity_mps])

    @property
    def volume(self) -> float:
        """The box's volume in measurement space, m rad^2 m/s."""
        return float(np.prod(np.diff(self.bounds, axis=1)))

    def contains(self, z: np.ndarray) -> np.ndarray:
        """(...,) bool: measurements z (..., 4) inside the box, bounds included."""
        lo, hi = self.bounds.T
        return np.all((z >= lo) & (z <= hi), axis=-1)


@dataclass(frozen=True)
class Clutter:
    """One slot's false detections, padded: measurement (B, S, C, 4) [m, rad, rad, m/s], NaN
    past each sensor's count; mask (B, S, C) bool, the real ones (the first count of each
    row). C is the largest count in the batch (0: none)."""

    measurement: np.ndarray
    mask: np.ndarray

    @property
    def count(self) -> np.ndarray:
        """(B, S) the number of false detections of each sensor."""
        return self.mask.sum(axis=-1)


def _poisson_pmf(rate: float) -> np.ndarray:
    """P(N = k) of N ~ Poisson(rate) for k = 0..~rate + 20 sqrt(rate) + 50, far past any
    mass above 1e-300 (computed in logs, so no rate underflows)."""
    k = np.arange(int(np.ceil(rate + 20.0 * np.sqrt(rate) + 50.0)))
    log_factorial = np.concatenate([[0.0], np.cumsum(np.log(k[1:]))])
    return np.exp(k * np.log(rate) - rate - log_factorial)


def clutter_cap(rate: float) -> int:
    """The most false detections a sensor reports per slot at Poisson mean ``rate``: the
    smallest c with P(N > c) < ``CLUTTER_TAIL`` (0 for rate 0). Counts above it are cut to
    it, so each slot draws a fixed (B, S, c, 4) positions whatever the counts."""
    if rate <= 0.0:
        return 0
    pmf = _poisson_pmf(rate)
    above = np.append(np.cumsum(pmf[::-1])[::-1][1:], 0.0)  # above[k] = P(N > k)
    return int(np.argmax(above < CLUTTER_TAIL))


def poisson_counts(uniform: np.ndarray, rate: float, cap: int) -> np.ndarray:
    """Poisson(``rate``) counts by inversion of its CDF at U[0, 1) draws ``uniform`` (...,),
    cut to at most ``cap``: int (...,)."""
    cdf = np.cumsum(_poisson_pmf(rate)[: cap + 1])
    return np.minimum(np.searchsorted(cdf, uniform, side="right"), cap)


def draw_clutter(
    rng: Draws, batch: int, sensors: int, rate: float, region: SurveillanceRegion
) -> Clutter:
    """Each sensor's false detections this slot: N ~ Poisson(``rate``) per sensor (by
    inversion of its CDF from one U[0, 1) draw, truncated at ``clutter_cap``), each uniform
    over ``region`` in [d, theta, varphi, v].

    rng: the detection stream; draws U (batch, sensors), then (batch, sensors, cap, 4),
    nothing when ``rate`` is 0. Returns ``Clutter`` with C = the largest count drawn.
    """
    cap = clutter_cap(rate)
    if cap == 0:
        return Clutter(np.zeros((batch, sensors, 0, 4)), np.zeros((batch, sensors, 0), bool))
    counts = poisson_counts(rng.random((batch, sensors)), rate, cap)
    lo, hi = region.bounds.T
    points = lo + (hi - lo) * rng.random((batch, sensors, cap, 4))
    width = int(counts.max())
    mask = np.arange(width) < counts[..., None]
    return Clutter(np.where(mask[..., None], points[:, :, :width], np.nan), mask)


def clutter_intensity(z: np.ndarray, rate: float, region: SurveillanceRegion) -> np.ndarray:
    """The PHD filter's clutter intensity kappa(z) of one sensor at measurements z (..., 4):
    rate / volume inside ``region``, 0 outside, per m rad^2 m/s. Its integral over the
    measurement space is ``rate``. S sensors reporting into one set give S kappa."""
    return np.where(region.contains(z), rate / region.volume, 0.0)
