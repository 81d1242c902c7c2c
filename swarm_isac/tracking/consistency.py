"""Does a tracker's covariance tell the truth? Its mean NEES against the chi-square mean,
and which configuration keys are measured to help.

The NEES e^T M^-1 e of a consistent tracker averages its degrees of freedom (3 for the
position). Its ratio to that mean says how far the covariance M is off: a mean NEES of 120
for the position is a covariance about 40 times too small. What is advised is what
``swarm-isac trackers`` measured (docs/results.md, "Manoeuvring targets"): the iterated
EKF (``ekf_iterations: 3``) is consistent on every case there where the paper's one-step
EKF is not (paper 5.7 -> 2.9, turning 123 -> 11.5, Singer 89 -> 5.4, waypoints 1.8e4 ->
3.3), and on the turning target the IMM brings the iterated EKF's 11.5 to 3.0.
"""

from __future__ import annotations

import math

from swarm_isac.config import SystemConfig

# a mean NEES within this factor of its degrees of freedom reads as consistent
CONSISTENT_FACTOR = 1.5


def covariance_verdict(nees_mean: float, dof: int = 3) -> tuple[str, str]:
    """What a mean NEES over ``dof`` components says of the covariance: (kind, sentence),
    kind one of consistent, overconfident (too small, the sentence says by about what
    factor), underconfident (too large) or undefined (not finite)."""
    if not math.isfinite(nees_mean):
        return "undefined", "its NEES is not finite (a singular covariance or a lost track)"
    ratio = nees_mean / dof
    if ratio > CONSISTENT_FACTOR:
        too = f"about {ratio:.2g}x too small"
        return "overconfident", f"the tracker is overconfident: its covariance is {too}"
    if ratio * CONSISTENT_FACTOR < 1.0:
        too = f"about {1.0 / ratio:.2g}x too large"
        return "underconfident", f"the tracker is underconfident: its covariance is {too}"
    return "consistent", "its covariance is consistent"


def nees_advice(nees_mean: float, cfg: SystemConfig, dof: int = 3) -> str:
    """``covariance_verdict``'s sentence and, where the covariance is too small, the keys of
    ``cfg`` to change: ``ekf_iterations: 3`` while it is 1; ``tracker: imm`` where a target
    turns (``coordinated_turn``) and the tracker is the EKF. Where no key is known to fix it
    (or the covariance is too large) the advice says so, naming the process noise as what
    sets the covariance's width."""
    kind, verdict = covariance_verdict(nees_mean, dof)
    q = cfg.process_noise_intensity
    if kind in ("consistent", "undefined"):
        return verdict
    if kind == "underconfident":
        return (
            f"{verdict}; the tracker's process noise (process_noise_intensity = {q:g} "
            "m^2/s^3) may exceed what the target's motion needs (not measured here)"
        )
    keys = []
    if cfg.ekf_iterations == 1:
        keys.append("ekf_iterations: 3")
    turning = any(spec.motion.model == "coordinated_turn" for spec in cfg.target_specs)
    if turning and cfg.tracker == "ekf":
        keys.append("tracker: imm")
    if keys:
        return f"{verdict}; consider {' and '.join(keys)}"
    return (
        f"{verdict}; no tracker key is measured to fix this case (ekf_iterations = "
        f"{cfg.ekf_iterations}, tracker = {cfg.tracker}): the target may move in a way the "
        f"process noise (process_noise_intensity = {q:g} m^2/s^3) does not cover"
    )
