"""A scenario family: the distribution each episode's target initial state is drawn from.

A ``SystemConfig`` with ``target_family`` null flies one geometry (its
``target_start_position_m`` and ``target_start_velocity_mps``, a family of zero width); with a
``TargetFamily`` every episode draws its own target start from its seed
(``swarm_isac.env.family``). The ``any-target`` preset sets the defaults below.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, model_validator

Range = tuple[float, float]


def _check_range(name: str, bounds: Range, floor: float) -> None:
    lo, hi = bounds
    if not floor <= lo <= hi:
        raise ValueError(f"target_family.{name}: needs {floor} <= low <= high, got [{lo}, {hi}]")


class TargetFamily(BaseModel):
    """Per-episode target start (m, m/s): the horizontal distance from the BS uniform in
    ``horizontal_distance_m`` at a uniform azimuth, the altitude uniform in ``altitude_m``,
    the speed uniform in ``speed_mps`` in a uniform direction on the sphere, with the vertical
    velocity then clipped so that the target stays within ``altitude_bounds_m`` over the whole
    episode (the horizontal part keeps the drawn speed where it can); the configuration's
    ``target_acceleration_mps2`` with probability ``acceleration_probability``, else none."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    horizontal_distance_m: Range = Field(
        (30.0, 250.0), description="horizontal distance of the start from the BS, m"
    )
    altitude_m: Range = Field((40.0, 120.0), description="start altitude, m")
    speed_mps: Range = Field((0.0, 2.0), description="start speed, m/s")
    altitude_bounds_m: Range = Field(
        (20.0, 150.0), description="altitudes the target keeps over the episode, m"
    )
    acceleration_probability: float = Field(
        0.5, ge=0, le=1, description="share of episodes with the configured acceleration"
    )

    @model_validator(mode="after")
    def _check(self) -> TargetFamily:
        _check_range("horizontal_distance_m", self.horizontal_distance_m, 0.0)
        _check_range("speed_mps", self.speed_mps, 0.0)
        _check_range("altitude_bounds_m", self.altitude_bounds_m, 0.0)
        _check_range("altitude_m", self.altitude_m, self.altitude_bounds_m[0])
        if self.altitude_m[1] > self.altitude_bounds_m[1]:
            raise ValueError(
                f"target_family.altitude_m: the start altitudes must lie within "
                f"altitude_bounds_m = {list(self.altitude_bounds_m)}, got {list(self.altitude_m)}"
            )
        return self


class IntruderFamily(BaseModel):
    """Intruders (``intruder_family``, the ``intruders`` scenario): targets that appear at the
    edge of a region around the BS, fly straight across it and are gone when they leave it.

    Per episode: the number of births is Poisson with mean ``births_per_episode``, at least 1
    and at most K (the ``targets`` listed: their slots); given the number, the birth slots are
    uniform over the first ``birth_window`` share of the episode (a Poisson process's births,
    in order). Each is born on the horizontal circle of ``edge_radius_m`` about the BS at a
    uniform azimuth, at an altitude uniform in ``altitude_m``, flying level at a speed uniform
    in ``speed_mps`` on a heading within ``heading_spread_deg`` of straight at the BS's
    vertical, and leaves the region (its last slot) when its straight path crosses the circle
    again. Target slots with no birth stay empty all episode."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    edge_radius_m: float = Field(
        200.0, gt=0, le=10000, description="the region's horizontal radius about the BS, m"
    )
    altitude_m: Range = Field((40.0, 120.0), description="altitude of a birth, m")
    speed_mps: Range = Field((3.0, 8.0), description="level speed of a birth, m/s")
    heading_spread_deg: float = Field(
        30.0, ge=0, lt=90, description="a birth's heading off straight inward, deg, [0, 90)"
    )
    births_per_episode: float = Field(
        2.0, gt=0, le=100, description="Poisson mean of the births per episode (then clipped "
        "to [1, K])"
    )  # fmt: skip
    birth_window: float = Field(
        0.5, gt=0, le=1, description="births fall in this leading share of the episode, (0, 1]"
    )

    @model_validator(mode="after")
    def _check(self) -> IntruderFamily:
        for name in ("altitude_m", "speed_mps"):
            lo, hi = getattr(self, name)
            if not 0.0 < lo <= hi:
                raise ValueError(f"intruder_family.{name}: needs 0 < low <= high, got [{lo}, {hi}]")
        return self
