"""Mission ENU <-> each vehicle's LOCAL_NED, through geodetic coordinates (SPEC.md frames).

Mission frame: ENU (x east, y north, z up) in m, with the BS at ``bs_position_m``; the BS
stands at ``bs_geodetic`` (lat deg, lon deg, WGS-84 height m). A vehicle's frame: LOCAL_NED
(x north, y east, z down) in m about its EKF origin, read from GPS_GLOBAL_ORIGIN (or
HOME_POSITION). A point goes vehicle NED -> geodetic (about the vehicle's origin) -> ENU
about the BS, with pymap3d on the WGS-84 ellipsoid; no flat-earth shortcuts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pymap3d

Geodetic = tuple[float, float, float]


def enu_to_geodetic(enu_m: np.ndarray, origin: Geodetic) -> np.ndarray:
    """Points (..., 3) ENU m about ``origin`` -> (..., 3) [lat deg, lon deg, height m]."""
    e, n, u = np.moveaxis(np.asarray(enu_m, dtype=float), -1, 0)
    return np.stack(pymap3d.enu2geodetic(e, n, u, *origin), axis=-1)


def geodetic_to_enu(geodetic: np.ndarray, origin: Geodetic) -> np.ndarray:
    """Points (..., 3) [lat deg, lon deg, height m] -> (..., 3) ENU m about ``origin``."""
    lat, lon, h = np.moveaxis(np.asarray(geodetic, dtype=float), -1, 0)
    return np.stack(pymap3d.geodetic2enu(lat, lon, h, *origin), axis=-1)


def ned_to_enu_axes(v: np.ndarray) -> np.ndarray:
    """Swap axes of vectors (..., 3): NED [n, e, d] <-> ENU [e, n, u] (its own inverse)."""
    v = np.asarray(v, dtype=float)
    return np.stack([v[..., 1], v[..., 0], -v[..., 2]], axis=-1)


@dataclass(frozen=True)
class VehicleFrame:
    """One vehicle's LOCAL_NED placed in the mission ENU frame.

    origin: the vehicle's EKF origin (lat deg, lon deg, height m); bs_geodetic: the BS's
    geodetic position; bs_position_m: the BS in the mission frame (3,) m.
    """

    origin: Geodetic
    bs_geodetic: Geodetic
    bs_position_m: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def ned_to_mission(self, ned_m: np.ndarray) -> np.ndarray:
        """Positions (..., 3) LOCAL_NED m -> (..., 3) mission ENU m."""
        geo = enu_to_geodetic(ned_to_enu_axes(ned_m), self.origin)
        return geodetic_to_enu(geo, self.bs_geodetic) + np.asarray(self.bs_position_m)

    def mission_to_ned(self, enu_m: np.ndarray) -> np.ndarray:
        """Positions (..., 3) mission ENU m -> (..., 3) LOCAL_NED m."""
        about_bs = np.asarray(enu_m, dtype=float) - np.asarray(self.bs_position_m)
        geo = enu_to_geodetic(about_bs, self.bs_geodetic)
        return ned_to_enu_axes(geodetic_to_enu(geo, self.origin))

    def origin_in_mission(self) -> np.ndarray:
        """The vehicle's EKF origin in the mission frame, (3,) m."""
        return self.ned_to_mission(np.zeros(3))


def origin_offset_geodetic(bs_geodetic: Geodetic, offset_enu_m: np.ndarray) -> Geodetic:
    """The geodetic point ``offset_enu_m`` (3,) m east/north/up of ``bs_geodetic``."""
    lat, lon, h = enu_to_geodetic(np.asarray(offset_enu_m, dtype=float), bs_geodetic)
    return float(lat), float(lon), float(h)


def home_layout_enu_m(n: int) -> np.ndarray:
    """Where the built-in vehicles stand on the ground, (n, 3) ENU m about the BS: a line at
    x = -20 m, 10 m apart along y in the order of ``default_uav_positions`` (so that the
    climbs and the flights to the start positions never cross)."""
    return np.array([(-20.0, 10.0 * ((n - 1) / 2.0 - i), 0.0) for i in range(n)])
