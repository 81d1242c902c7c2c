"""Waypoint safety: speed limit, minimum separation, altitude floor and an optional box.

Every limit holds for the returned waypoints whatever the candidates were, provided the
previous positions satisfied them (the invariant the environment and the mission keep).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SafetyLimits:
    """max_step_m: Delta u_max per slot; min_separation_m: Delta d_min; altitude_floor_m:
    lowest z; box_min_m / box_max_m: optional geofence corners (3,) in the mission frame."""

    max_step_m: float
    min_separation_m: float
    altitude_floor_m: float
    box_min_m: tuple[float, float, float] | None = None
    box_max_m: tuple[float, float, float] | None = None


def clip_norm(vectors: np.ndarray, max_norm: float) -> np.ndarray:
    """Vectors (..., 3) radially clipped to length <= max_norm."""
    norm = np.linalg.norm(vectors, axis=-1, keepdims=True)
    return vectors * np.minimum(1.0, max_norm / np.maximum(norm, 1e-12))


def clip_step(previous: np.ndarray, candidate: np.ndarray, max_step_m: float) -> np.ndarray:
    """Map waypoints into the ball ||Delta u|| <= max_step_m. Shapes (B, N, 3)."""
    return previous + clip_norm(candidate - previous, max_step_m)


def clamp_region(points: np.ndarray, limits: SafetyLimits) -> np.ndarray:
    """Altitude floor and geofence box (both convex). points: (B, N, 3)."""
    out = points.copy()
    out[..., 2] = np.maximum(out[..., 2], limits.altitude_floor_m)
    if limits.box_min_m is not None:
        out = np.maximum(out, np.asarray(limits.box_min_m))
    if limits.box_max_m is not None:
        out = np.minimum(out, np.asarray(limits.box_max_m))
    return out


def _pair_distances(points: np.ndarray) -> np.ndarray:
    """(B, N, N) pairwise distances with +inf on the diagonal."""
    dist = np.linalg.norm(points[:, :, None] - points[:, None], axis=-1)
    n = points.shape[1]
    dist[:, np.arange(n), np.arange(n)] = np.inf
    return dist


def push_apart(points: np.ndarray, min_separation_m: float, rounds: int = 4) -> np.ndarray:
    """Collision-avoidance projection: move each too-close pair symmetrically apart along the
    line joining them until they are ``min_separation_m`` apart (a few Jacobi rounds)."""
    out = points.copy()
    for _ in range(rounds):
        diff = out[:, :, None] - out[:, None]  # [b, i, j] = p_i - p_j
        dist = _pair_distances(out)
        deficit = np.where(dist < min_separation_m, min_separation_m * 1.001 - dist, 0.0)
        if not deficit.any():
            break
        direction = diff / np.where(np.isfinite(dist), np.maximum(dist, 1e-9), 1.0)[..., None]
        out = out + 0.5 * np.einsum("bij,bijk->bik", deficit, direction)
    return out


def _safe_fraction(previous: np.ndarray, proposed: np.ndarray, min_sep: float) -> np.ndarray:
    """Largest alpha in [0, 1] per env such that moving every UAV the fraction alpha of the way
    from ``previous`` to ``proposed`` keeps every pair >= min_sep all along. Returns (B,)."""
    dp = previous[:, :, None] - previous[:, None]
    dv = (proposed - previous)[:, :, None] - (proposed - previous)[:, None]
    a = np.einsum("bijk,bijk->bij", dv, dv)
    b = 2.0 * np.einsum("bijk,bijk->bij", dp, dv)
    c = np.einsum("bijk,bijk->bij", dp, dp) - min_sep**2
    disc = b**2 - 4.0 * a * c
    with np.errstate(divide="ignore", invalid="ignore"):
        root = (-b - np.sqrt(np.maximum(disc, 0.0))) / (2.0 * a)
    crosses = (a > 0) & (disc > 0) & (root >= 0) & (root < 1.0)
    alpha = np.where(crosses, np.maximum(root - 1e-9, 0.0), 1.0)
    # A pair already at the minimum (c <= 0 up to rounding, where the smaller root falls
    # below 0) may not close in at all.
    closing = (c <= 0.0) & (b < 0.0)
    return np.where(closing, 0.0, alpha).min(axis=(1, 2))


def safe_waypoints(previous: np.ndarray, candidate: np.ndarray, limits: SafetyLimits) -> np.ndarray:
    """The waypoints actually flown: speed clip, region clamp, separation projection, then, if
    the projection broke a limit, the largest safe fraction of the way from ``previous``.

    previous, candidate: (B, N, 3) m. Returns (B, N, 3).
    """
    proposed = clamp_region(clip_step(previous, candidate, limits.max_step_m), limits)
    if previous.shape[1] > 1 and limits.min_separation_m > 0:
        proposed = clamp_region(
            clip_step(previous, push_apart(proposed, limits.min_separation_m), limits.max_step_m),
            limits,
        )
        alpha = _safe_fraction(previous, proposed, limits.min_separation_m)
        proposed = previous + alpha[:, None, None] * (proposed - previous)
    return proposed


def count_interventions(candidate: np.ndarray, flown: np.ndarray, tol_m: float = 1e-6) -> int:
    """How many UAV waypoints the filter moved by more than ``tol_m``."""
    return int((np.linalg.norm(candidate - flown, axis=-1) > tol_m).sum())
