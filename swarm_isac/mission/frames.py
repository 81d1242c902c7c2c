"""Mission ENU <-> each vehicle's LOCAL_NED, through ECEF on the WGS-84 ellipsoid (SPEC.md frames).

Mission frame: ENU (x east, y north, z up) in m, with the BS at ``bs_position_m``; the BS
stands at ``bs_geodetic`` (lat deg, lon deg, altitude m). A vehicle's frame: LOCAL_NED
(x north, y east, z down) in m about its EKF origin, read from GPS_GLOBAL_ORIGIN (or
HOME_POSITION). A point goes vehicle NED -> ECEF (about the vehicle's origin) -> ENU about
the BS, with pymap3d on the WGS-84 ellipsoid; no flat-earth shortcuts. Altitudes are taken
as heights above the ellipsoid: the BS's and the vehicles' must share one datum (MAVLink's
GPS_GLOBAL_ORIGIN altitude is AMSL, so give ``bs_geodetic`` in AMSL too; a constant geoid
offset then cancels over a mission area).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pymap3d

Geodetic = tuple[float, float, float]


def enu_to_geodetic(enu_m: np.ndarray, origin: Geodetic) -> np.ndarray:
    """Points (..., 3) ENU m about ``origin`` -> (..., 3) [lat deg, lon deg, height m]."""
    e, n, u = np.moveaxis(np.asarray(enu_m, dtype=float), -1, 0)
    return np.stack(pymap3d.enu2geodetic(e, n, u, *origin), axis=-1)


def mission_to_geodetic(
    points_m: np.ndarray, bs_geodetic: Geodetic, bs_position_m: tuple[float, float, float]
) -> np.ndarray:
    """Points (..., 3) mission ENU m -> (..., 3) [lat deg, lon deg, altitude m] (the datum of
    ``bs_geodetic``: AMSL when it is given in AMSL, as MAVLink reports altitudes)."""
    offset = np.asarray(points_m, dtype=float) - np.asarray(bs_position_m, dtype=float)
    return enu_to_geodetic(offset, bs_geodetic)


@dataclass(frozen=True)
class VehicleFrame:
    """One vehicle's LOCAL_NED placed in the mission ENU frame.

    origin: the vehicle's EKF origin (lat deg, lon deg, height m); bs_geodetic: the BS's
    geodetic position; bs_position_m: the BS in the mission frame (3,) m.

    Both frames are Cartesian tangent frames, so NED -> ECEF -> ENU is exactly a rotation
    plus an offset; pymap3d computes them once (from the images of 1 km axis vectors), and
    each conversion is then one small matrix product.
    """

    origin: Geodetic
    bs_geodetic: Geodetic
    bs_position_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotation: np.ndarray = field(init=False, repr=False, compare=False)
    offset_m: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        axes = np.vstack([np.zeros(3), 1000.0 * np.eye(3)])  # NED points (4, 3), m
        x, y, z = pymap3d.ned2ecef(axes[:, 0], axes[:, 1], axes[:, 2], *self.origin)
        enu = np.stack(pymap3d.ecef2enu(x, y, z, *self.bs_geodetic), axis=-1)
        enu += np.asarray(self.bs_position_m, dtype=float)
        object.__setattr__(self, "offset_m", enu[0])
        object.__setattr__(self, "rotation", (enu[1:] - enu[0]).T / 1000.0)

    def ned_to_mission(self, ned_m: np.ndarray) -> np.ndarray:
        """Positions (..., 3) LOCAL_NED m -> (..., 3) mission ENU m."""
        return np.asarray(ned_m, dtype=float) @ self.rotation.T + self.offset_m

    def ned_velocity_to_mission(self, ned_mps: np.ndarray) -> np.ndarray:
        """Velocities (..., 3) LOCAL_NED m/s -> (..., 3) mission ENU m/s (the rotation alone)."""
        return np.asarray(ned_mps, dtype=float) @ self.rotation.T

    def mission_to_ned(self, enu_m: np.ndarray) -> np.ndarray:
        """Positions (..., 3) mission ENU m -> (..., 3) LOCAL_NED m (the rotation's inverse is
        its transpose)."""
        return (np.asarray(enu_m, dtype=float) - self.offset_m) @ self.rotation

    def origin_in_mission(self) -> np.ndarray:
        """The vehicle's EKF origin in the mission frame, (3,) m."""
        return self.offset_m.copy()


def origin_offset_geodetic(bs_geodetic: Geodetic, offset_enu_m: np.ndarray) -> Geodetic:
    """The geodetic point ``offset_enu_m`` (3,) m east/north/up of ``bs_geodetic``."""
    lat, lon, h = enu_to_geodetic(np.asarray(offset_enu_m, dtype=float), bs_geodetic)
    return float(lat), float(lon), float(h)


def home_layout_enu_m(n: int) -> np.ndarray:
    """Where the built-in vehicles stand on the ground, (n, 3) ENU m about the BS: a line at
    x = -20 m, 10 m apart along y in the order of ``default_uav_positions`` (so that the
    climbs and the flights to the start positions never cross)."""
    return np.array([(-20.0, 10.0 * ((n - 1) / 2.0 - i), 0.0) for i in range(n)])
