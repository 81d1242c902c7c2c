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
