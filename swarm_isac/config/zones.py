"""No-fly zones (``no_fly_zones``): volumes no UAV may enter, in the mission frame (ENU m,
the BS at the origin, z up): a vertical cylinder about a centre, or a prism over a polygon,
each between a floor and a ceiling. The safety filter (``env.safety``) keeps every UAV out
of each zone grown by a margin (``SystemConfig.zone_clearance_m``).

``ZoneShape`` is a zone in numbers. Its clearance measure of a point is max(horizontal
signed distance, z - ceiling, floor - z): > 0 outside, < 0 inside. The zone grown by c is
where it is below c: the prism widened by c on every side and c above and below. A straight
path of length L whose two ends both clear a zone by more than L / 2 does not enter it (a
point of the path inside is within L / 2 of one end), which is why the safety filter grows
each zone by half a slot's largest step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

Vec2 = tuple[float, float]
OUTSIDE = 1.0001  # a pushed point lands this factor beyond the grown zone's boundary


class NoFlyZone(BaseModel):
    """One zone: ``centre_m`` and ``radius_m`` (a cylinder) or ``vertices_m`` (a simple
    polygon, its vertices in order, either way round), from ``floor_m`` to ``ceiling_m``."""

    model_config = ConfigDict(extra="forbid")

    name: str = Field("", max_length=64, description="how messages and the dashboard call it")
    centre_m: Vec2 | None = Field(None, description="a cylinder's axis: x, y m")
    radius_m: float | None = Field(None, gt=0, le=1e5, description="a cylinder's radius, m")
    vertices_m: list[Vec2] | None = Field(
        None, min_length=3, max_length=256, description="a polygon's corners: x, y m each"
    )
    floor_m: float = Field(-1e4, description="the zone's bottom, m (default: the ground)")
    ceiling_m: float = Field(1e5, description="the zone's top, m (default: no top)")

    @model_validator(mode="after")
    def _check(self) -> NoFlyZone:
        cylinder = self.centre_m is not None or self.radius_m is not None
        if cylinder == (self.vertices_m is not None):
            raise ValueError(
                "give either centre_m and radius_m (a cylinder) or vertices_m (a polygon)"
            )
        if cylinder and (self.centre_m is None or self.radius_m is None):
            raise ValueError("a cylinder needs both centre_m and radius_m")
        if self.ceiling_m <= self.floor_m:
            raise ValueError(
                f"ceiling_m: must be above floor_m = {self.floor_m} m, got {self.ceiling_m}"
            )
        if self.vertices_m is not None and abs(polygon_area(np.asarray(self.vertices_m))) < 1e-6:
            raise ValueError("vertices_m: the polygon has no area (its corners are in a line)")
        return self

    def label(self, index: int) -> str:
        return f"no_fly_zones.{index}" + (f" ({self.name})" if self.name else "")


def polygon_area(vertices: np.ndarray) -> float:
    """Signed area (m^2) of a polygon (V, 2): > 0 counter-clockwise."""
    x, y = vertices[:, 0], vertices[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


@dataclass(frozen=True, eq=False)
class ZoneShape:
    """One zone as arrays: a cylinder (centre (2,) m, radius m) or a polygon (vertices (V, 2)
    m, counter-clockwise), from floor_m to ceiling_m."""

    floor_m: float
    ceiling_m: float
    centre: np.ndarray | None = None
    radius_m: float = 0.0
    vertices: np.ndarray | None = None

    @classmethod
    def of(cls, zone: NoFlyZone) -> ZoneShape:
        if zone.vertices_m is None:
            return cls(zone.floor_m, zone.ceiling_m, np.asarray(zone.centre_m), zone.radius_m)
        vertices = np.asarray(zone.vertices_m, dtype=float)
        if polygon_area(vertices) < 0:
            vertices = vertices[::-1].copy()
        return cls(zone.floor_m, zone.ceiling_m, vertices=vertices)

    def horizontal(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Signed horizontal distance (...,) m of points (..., 2) from the zone's outline
        (< 0 inside) and the outward unit vector (..., 2) along which it grows fastest."""
        if self.vertices is None:
            rel = xy - self.centre
            dist = np.linalg.norm(rel, axis=-1)
            unit = np.where(dist[..., None] > 1e-9, rel / np.maximum(dist, 1e-9)[..., None],
                            np.array([1.0, 0.0]))  # fmt: skip
            return dist - self.radius_m, unit
        a = self.vertices
        edge = np.roll(a, -1, axis=0) - a  # (V, 2)
        rel = xy[..., None, :] - a  # (..., V, 2)
        t = np.clip((rel * edge).sum(-1) / (edge * edge).sum(-1), 0.0, 1.0)
        gap = rel - t[..., None] * edge  # from the nearest point of each edge
        dist = np.linalg.norm(gap, axis=-1)
        nearest = dist.argmin(axis=-1)
        pick = np.take_along_axis(gap, nearest[..., None, None], axis=-2)[..., 0, :]
        d = np.take_along_axis(dist, nearest[..., None], axis=-1)[..., 0]
        y, x = xy[..., 1:2], xy[..., 0:1]
        ay, by = a[:, 1], np.roll(a[:, 1], -1)
        crosses = (ay > y) != (by > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            at_x = a[:, 0] + edge[:, 0] * (y - ay) / (by - ay)
        inside = (crosses & (x < at_x)).sum(axis=-1) % 2 == 1
        normal = np.stack([edge[:, 1], -edge[:, 0]], axis=-1)  # outward (counter-clockwise)
        normal = normal / np.linalg.norm(normal, axis=-1, keepdims=True)
        unit = np.where(
            d[..., None] > 1e-9,
            pick / np.maximum(d, 1e-9)[..., None] * np.where(inside, -1.0, 1.0)[..., None],
            normal[nearest],
        )
        return np.where(inside, -d, d), unit

    def clearance_m(self, points: np.ndarray) -> np.ndarray:
        """How far points (..., 3) are outside the zone, by the clearance measure (...,)."""
        signed, _ = self.horizontal(points[..., :2])
        z = points[..., 2]
        return np.maximum(signed, np.maximum(z - self.ceiling_m, self.floor_m - z))

    def push_out(self, points: np.ndarray, by_m: float, lowest_m: float, ref=None) -> np.ndarray:
        """Points (..., 3) moved by what takes ``ref`` (default the points) out of the zone
        grown by ``by_m``: sideways, over the top, or (where that stays at or above
        ``lowest_m``) underneath, whichever is the least move."""
        ref = points if ref is None else ref
        signed, unit = self.horizontal(ref[..., :2])
        z = ref[..., 2]
        inside = (signed < by_m) & (z < self.ceiling_m + by_m) & (z > self.floor_m - by_m)
        side = (by_m - signed) * OUTSIDE
        up = (self.ceiling_m + by_m - z) * OUTSIDE
        down = (z - self.floor_m + by_m) * OUTSIDE
        down = np.where(z - down >= lowest_m, down, np.inf)
        shift = np.zeros_like(points)
        go_side = (side <= up) & (side <= down)
        shift[..., :2] = np.where(go_side[..., None], unit * side[..., None], 0.0)
        shift[..., 2] = np.where(go_side, 0.0, np.where(up <= down, up, -down))
        return points + np.where(inside[..., None], shift, 0.0)


def zones_clearance_m(zones: tuple[ZoneShape, ...], points: np.ndarray) -> np.ndarray:
    """The least clearance (...,) m of points (..., 3) over every zone (inf: no zones)."""
    out = np.full(points.shape[:-1], np.inf)
    for zone in zones:
        out = np.minimum(out, zone.clearance_m(points))
    return out


def closest_zone_m(zones: list[NoFlyZone], points: np.ndarray) -> float | None:
    """The least clearance, m, of points (..., 3) from any of ``zones`` (< 0: one was inside);
    None without zones."""
    if not zones:
        return None
    shapes = tuple(ZoneShape.of(zone) for zone in zones)
    return float(np.nanmin(zones_clearance_m(shapes, np.asarray(points, dtype=float))))
