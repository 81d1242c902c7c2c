"""Vehicle links: ``kinematic`` (in-process), ``mavlink`` (pymavlink), ``mavsdk`` (MAVSDK 4)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from swarm_isac.config import SystemConfig
from swarm_isac.mission.frames import home_layout_enu_m, origin_offset_geodetic
from swarm_isac.mission.links.base import LinkError, VehicleLink, VehicleState, wait_for
from swarm_isac.mission.links.kinematic import KinematicLink

if TYPE_CHECKING:
    from swarm_isac.mission.spec import MissionSpec


def make_links(spec: MissionSpec, cfg: SystemConfig) -> list[VehicleLink]:
    """One link per ``spec.vehicles`` entry, of kind ``spec.link`` (nothing connects yet)."""
    if spec.link == "kinematic":
        homes = home_layout_enu_m(len(spec.vehicles))
        return [
            KinematicLink(conn, origin_offset_geodetic(cfg.bs_geodetic, home))
            for conn, home in zip(spec.vehicles, homes, strict=True)
        ]
    if spec.link == "mavlink":
        from swarm_isac.mission.links.mavlink import MavlinkLink

        return [MavlinkLink(conn, spec.signing_secret()) for conn in spec.vehicles]
    from swarm_isac.mission.links.mavsdk_link import MavsdkLink

    return [MavsdkLink(conn) for conn in spec.vehicles]


__all__ = ["KinematicLink", "LinkError", "VehicleLink", "VehicleState", "make_links", "wait_for"]
