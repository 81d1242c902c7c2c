"""Vehicle links: ``kinematic`` (in-process), ``mavlink`` (pymavlink), ``mavsdk`` (MAVSDK 4)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from swarm_isac.config import SystemConfig
from swarm_isac.mission.frames import home_layout_enu_m, origin_offset_geodetic
from swarm_isac.mission.links.base import LinkError, VehicleLink, VehicleState, wait_for
from swarm_isac.mission.links.kinematic import KinematicLink
from swarm_isac.mission.links.tap import make_taps
from swarm_isac.vehicles import response_params

if TYPE_CHECKING:
    from swarm_isac.mission.spec import MissionSpec


def make_links(
    spec: MissionSpec, cfg: SystemConfig, log_dir: Path | None = None
) -> list[VehicleLink]:
    """One link per ``spec.vehicles`` entry, of kind ``spec.link`` (nothing connects yet).

    ``log_dir``: where each vehicle's flight log goes (``vehicle-I.tlog``, see ``tlog.py``;
    None: none); every link that carries MAVLink through Python also mirrors it to
    ``spec.forward`` (``forward.py``). LinkError if a forward target cannot be resolved.
    """
    taps = make_taps(spec, log_dir)
    if spec.link == "kinematic":
        homes = home_layout_enu_m(len(spec.vehicles))
        response = response_params(cfg.vehicle_response)
        return [
            KinematicLink(
                conn, origin_offset_geodetic(cfg.bs_geodetic, home), response, cfg.slot_duration_s
            )
            for conn, home in zip(spec.vehicles, homes, strict=True)
        ]
    if spec.link == "mavlink":
        from swarm_isac.mission.links.mavlink import MavlinkLink

        secret = spec.signing_secret()
        return [MavlinkLink(c, secret, tap) for c, tap in zip(spec.vehicles, taps, strict=True)]
    from swarm_isac.mission.links.mavsdk_link import MavsdkLink

    return [MavsdkLink(c, tap) for c, tap in zip(spec.vehicles, taps, strict=True)]


__all__ = ["KinematicLink", "LinkError", "VehicleLink", "VehicleState", "make_links", "wait_for"]
