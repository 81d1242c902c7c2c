"""Waypoint safety: speed limit, minimum separation, altitude floor, an optional box, and a
standoff from every target.

Every limit holds for the returned waypoints whatever the candidates were, provided the
previous positions satisfied them (the invariant the environment and the mission keep).
The target standoff (``KeepOut``: a sphere about each target's predicted position, of the
standoff plus k sigma of its position covariance, swept a few seconds along the target's
velocity) is kept last, by pushing a waypoint out
along the ray from the target; given ``reach`` (where the vehicles will be at the slot's end
when sent given waypoints, from the vehicle response model), it is kept by the positions the
vehicles reach, not only by the waypoints sent, and given ``stop`` (where they could stop
from there) by that too, against the spheres of the slot after, so that a vehicle closing on
a target brakes in time.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from swarm_isac.config.zones import ZoneShape, zones_clearance_m

STANDOFF_ROUNDS = 10  # corrections of the waypoints for where the vehicles will really be
GAIN_MIN = 0.1  # the least gain (m of a vehicle's end per m of its waypoint) a push assumes
ZONE_ROUNDS = 6  # rounds of the push out of the no-fly zones, the step clip and the region


@dataclass(frozen=True)
class SafetyLimits:
    """max_step_m: Delta u_max per slot; min_separation_m: Delta d_min; altitude_floor_m:
    lowest z; box_min_m / box_max_m: optional geofence corners (3,) in the mission frame;
    zones: no-fly zones (``env.zones``), kept clear by zone_clearance_m (at least half of
    max_step_m, so that no straight leg between two kept waypoints crosses a zone)."""

    max_step_m: float
    min_separation_m: float
    altitude_floor_m: float
    box_min_m: tuple[float, float, float] | None = None
    box_max_m: tuple[float, float, float] | None = None
    zones: tuple[ZoneShape, ...] = ()
    zone_clearance_m: float = 0.0


@dataclass(frozen=True)
class KeepOut:
    """Spheres the UAVs stay out of: about each target's predicted position centres_m (B, K, 3)
    m, and where its velocity velocities_mps (B, K, 3) m/s takes it at each of ``ahead_s``
    (s from now; the sweep lets a UAV give way before a target that flies at it, as it cannot
    stop at once), of radius radii_m (B, K) m."""

    centres_m: np.ndarray
    velocities_mps: np.ndarray
    radii_m: np.ndarray
    ahead_s: tuple[float, ...] = (0.0,)

    @classmethod
    def around(
        cls, state: np.ndarray, position_cov_m2: np.ndarray, standoff_m: float, sigmas: float,
        ahead_s: tuple[float, ...] = (0.0,), margin_m: float = 0.0,
        real: np.ndarray | None = None,
    ) -> KeepOut | None:  # fmt: skip
        """The standoff ``standoff_m`` plus ``sigmas`` times sqrt(trace) of each target's
        position covariance (B, K, 3, 3) m^2, plus ``margin_m``, about its predicted ``state``
        (B, K, 6) (position m, velocity m/s), swept ``ahead_s``; None for a zero standoff.
        real: (B, K) bool, the targets to keep away from (None: all); the others get radius
        -1 m, which no point is inside."""
        if standoff_m <= 0:
            return None
        spread = np.sqrt(np.maximum(np.trace(position_cov_m2, axis1=-2, axis2=-1), 0.0))
        state = np.asarray(state, dtype=float)
        radii = standoff_m + sigmas * spread + margin_m
        if real is not None:
            radii = np.where(real, radii, -1.0)
        return cls(state[..., :3], state[..., 3:6], radii, ahead_s)

    def spheres(self) -> tuple[np.ndarray, np.ndarray]:
        """Every sphere of the sweep: centres (B, S, 3) m and radii (B, S) m, S = K len(ahead_s)."""
        centres = np.concatenate(
            [self.centres_m + t * self.velocities_mps for t in self.ahead_s], axis=1
        )
        return centres, np.tile(self.radii_m, (1, len(self.ahead_s)))

    def distance_m(self, points: np.ndarray) -> np.ndarray:
        """How far (B, N) each point (B, N, 3) is outside its nearest sphere (< 0: inside)."""
        centres, radii = self.spheres()
        gap = np.linalg.norm(points[:, :, None] - centres[:, None], axis=-1)
        return (gap - radii[:, None]).min(axis=-1)

    def extended(self, by_s: float) -> KeepOut:
        """The same spheres swept ``by_s`` further along the targets' velocities (one more
        sphere at the sweep's end plus ``by_s``): where they will be kept out of then."""
        return dataclasses.replace(self, ahead_s=(*self.ahead_s, self.ahead_s[-1] + by_s))

    def deepest(self, *points: np.ndarray) -> np.ndarray:
        """Of several candidate points (B, N, 3) for each vehicle, the one nearest a sphere's
        inside (the least ``distance_m``): (B, N, 3)."""
        stacked = np.stack(points)  # (P, B, N, 3)
        depth = np.stack([self.distance_m(p) for p in points])  # (P, B, N)
        pick = depth.argmin(axis=0)[None, ..., None]
        return np.take_along_axis(stacked, pick, axis=0)[0]


def push_out(
    points: np.ndarray,
    keep_out: KeepOut,
    ref: np.ndarray | None = None,
    gain: np.ndarray | None = None,
) -> np.ndarray:
    """Points (B, N, 3) moved out of every sphere: along the ray from its centre through the
    point ``ref`` (B, N, 3) (default the point itself), far enough that ``ref`` would be on
    the sphere if it moved ``gain`` (B, N) m per metre the point moves (default 1: with it);
    straight up for a point at a centre."""
    ref = points if ref is None else ref
    per_m = 1.0 if gain is None else gain[..., None]
    out = points.copy()
    centres, radii = keep_out.spheres()
    for k in range(radii.shape[1]):
        centre, radius = centres[:, None, k], radii[:, None, k, None] * 1.0001
        rel = ref - centre
        dist = np.linalg.norm(rel, axis=-1, keepdims=True)
        unit = np.where(dist > 1e-9, rel / np.maximum(dist, 1e-9), np.array([0.0, 0.0, 1.0]))
        shift = np.where(dist < radius, unit * (radius - dist), 0.0)
        out, ref = out + shift / per_m, ref + shift
    return out


def keep_standoff(
    waypoints: np.ndarray,
    keep_out: KeepOut,
    reach: Callable[[np.ndarray], np.ndarray] | None = None,
    stop: Callable[[np.ndarray], np.ndarray] | None = None,
    slot_s: float = 1.0,
) -> np.ndarray:
    """Waypoints (B, N, 3) outside every sphere; with ``reach`` (waypoints -> where the
    vehicles are at the slot's end, both (B, N, 3)) also the positions reached: a waypoint
    whose vehicle would end inside is pushed out (``_push_until_out``).
    With ``stop`` (the same, to where they could stop from there) the waypoints are then
    pushed on until those are outside the spheres swept on a slot of ``slot_s`` s
    (``KeepOut.extended``: next slot's) too, so that a vehicle still closing on a target can
    brake before its standoff next slot; a vehicle keeps the waypoint that keeps its end of
    slot outside where that would put its end inside, or bring its stop no nearer (already
    braking as hard as it can)."""
    out = push_out(waypoints, keep_out)
    if reach is None:
        return out
    out = _push_until_out(out, keep_out, reach)
    if stop is None:
        return out
    later = keep_out.extended(slot_s)
    braked = _push_until_out(push_out(out, later), later,
                             lambda w: later.deepest(reach(w), stop(w)))  # fmt: skip
    if np.array_equal(braked, out):
        return out
    ends_out = keep_out.distance_m(reach(braked)) >= 0.0
    better = later.distance_m(stop(braked)) > later.distance_m(stop(out)) + 1e-6
    return np.where((ends_out & better)[..., None], braked, out)


def _push_until_out(
    waypoints: np.ndarray, keep_out: KeepOut, reach: Callable[[np.ndarray], np.ndarray]
) -> np.ndarray:
    """Waypoints (B, N, 3) pushed out by the depth of where ``reach`` has their vehicles, until
    those are outside every sphere or ``STANDOFF_ROUNDS`` rounds are done. A vehicle's end
    moves less than its waypoint (it lags): from the second round each push is the depth
    over the gain the round before measured (a secant step), not the depth, which would
    only close in on the sphere geometrically. A vehicle whose gain falls under ``GAIN_MIN``
    is left where it is: a waypoint pushed further barely moves it (it brakes already as
    hard as it can)."""
    out, gain, depth_before = waypoints, np.ones(waypoints.shape[:2]), None
    stuck = np.zeros(waypoints.shape[:2], dtype=bool)
    for _ in range(STANDOFF_ROUNDS):
        reached = reach(out)
        depth = -keep_out.distance_m(reached)  # (B, N) m, > 0 inside
        if depth_before is not None:  # m the end came out per metre of the last push
            pushed = (depth_before > 0) & (depth > 0) & ~stuck
            measured = (depth_before - depth) * gain / np.where(pushed, depth_before, 1.0)
            stuck |= pushed & (measured < GAIN_MIN)
            gain = np.where(pushed, np.clip(measured, GAIN_MIN, 1.0), gain)
        move = (depth > 0) & ~stuck
        if not move.any():
            break
        moved = push_out(push_out(out, keep_out, ref=reached, gain=gain), keep_out)
        out = np.where(move[..., None], moved, out)
        depth_before = depth
    return out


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


def safe_waypoints(
    previous: np.ndarray,
    candidate: np.ndarray,
    limits: SafetyLimits,
    keep_out: KeepOut | None = None,
    reach: Callable[[np.ndarray], np.ndarray] | None = None,
    stop: Callable[[np.ndarray], np.ndarray] | None = None,
    slot_s: float = 1.0,
) -> np.ndarray:
    """The waypoints actually flown: speed clip, region clamp, separation projection, then, if
    the projection broke a limit, the largest safe fraction of the way from ``previous``;
    then the target standoff (``keep_standoff``, with ``reach`` and ``stop`` if given, on
    slots of ``slot_s`` s); last, the no-fly zones (``keep_out_of_zones``, with ``stop``,
    where the vehicles could stop, if given).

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
    if keep_out is not None:
        proposed = keep_standoff(proposed, keep_out, reach, stop, slot_s)
    if limits.zones:
        proposed = keep_out_of_zones(previous, proposed, limits, stop)
    return proposed


def _push_out_of_zones(
    points: np.ndarray, limits: SafetyLimits, ref: np.ndarray | None = None
) -> np.ndarray:
    """Points (B, N, 3) moved by what takes ``ref`` out of every grown zone, in turn."""
    ref = points if ref is None else ref
    for zone in limits.zones:
        moved = zone.push_out(ref, limits.zone_clearance_m, limits.altitude_floor_m)
        points, ref = points + (moved - ref), moved
    return points


def keep_out_of_zones(
    previous: np.ndarray,
    waypoints: np.ndarray,
    limits: SafetyLimits,
    reach: Callable[[np.ndarray], np.ndarray] | None = None,
) -> np.ndarray:
    """Waypoints (B, N, 3) that clear every no-fly zone by ``limits.zone_clearance_m``, and
    whose vehicles (where ``reach`` has them: waypoints -> points (B, N, 3), for instance
    where they could stop after the slot) do too: pushed out (sideways, over or under, the
    least move), then clipped to the step and the region again, ``ZONE_ROUNDS`` times. An
    environment whose waypoints still do not clear them, or whose separation the pushes
    broke, holds where it was (``previous``, which cleared them: the invariant)."""
    clear = limits.zone_clearance_m * (1.0 - 1e-6)

    def inside(points: np.ndarray) -> np.ndarray:
        return zones_clearance_m(limits.zones, points) < clear

    def kept(points: np.ndarray) -> np.ndarray:
        return clamp_region(clip_step(previous, points, limits.max_step_m), limits)

    out = waypoints
    for _ in range(ZONE_ROUNDS):
        reached = None if reach is None else reach(out)
        if not inside(out).any() and (reached is None or not inside(reached).any()):
            break
        out = kept(_push_out_of_zones(out, limits))
        if reach is not None:
            out = kept(_push_out_of_zones(out, limits, reach(out)))
    bad = inside(out).any(axis=-1)
    if out.shape[1] > 1 and limits.min_separation_m > 0:
        bad |= _pair_distances(out).min(axis=(1, 2)) < limits.min_separation_m * (1.0 - 1e-9)
    return np.where(bad[:, None, None], previous, out)


def count_interventions(candidate: np.ndarray, flown: np.ndarray, tol_m: float = 1e-6) -> int:
    """How many UAV waypoints the filter moved by more than ``tol_m``."""
    return int((np.linalg.norm(candidate - flown, axis=-1) > tol_m).sum())
