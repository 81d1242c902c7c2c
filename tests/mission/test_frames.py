"""ENU (mission) <-> LOCAL_NED (vehicle) <-> geodetic round trips."""

from __future__ import annotations

import numpy as np
import pymap3d
from hypothesis import given, settings
from hypothesis import strategies as st

from swarm_isac.mission.frames import VehicleFrame, enu_to_geodetic, origin_offset_geodetic

BS = (-35.363261, 149.165230, 584.0)
coord = st.floats(-2000.0, 2000.0)
point = st.tuples(coord, coord, st.floats(-100.0, 500.0))


@settings(max_examples=50, deadline=None)
@given(point, point, st.floats(-80.0, 80.0), st.floats(-179.0, 179.0))
def test_mission_ned_round_trip(p, offset, lat, lon):
    bs = (lat, lon, 100.0)
    frame = VehicleFrame(origin_offset_geodetic(bs, np.array(offset)), bs, (1.0, -2.0, 3.0))
    ned = frame.mission_to_ned(np.array(p))
    assert np.allclose(frame.ned_to_mission(ned), p, atol=1e-6)


@settings(max_examples=50, deadline=None)
@given(point, point)
def test_frame_agrees_with_the_geodetic_route(ned, offset):
    """NED -> (lat, lon, h) about the vehicle's origin -> ENU about the BS, by pymap3d."""
    origin = origin_offset_geodetic(BS, np.array(offset))
    lat, lon, h = pymap3d.ned2geodetic(*ned, *origin)
    via_geodetic = np.array(pymap3d.geodetic2enu(lat, lon, h, *BS))
    assert np.allclose(VehicleFrame(origin, BS).ned_to_mission(np.array(ned)), via_geodetic,
                       atol=1e-5)  # fmt: skip


def test_origin_at_the_bs_is_an_axis_swap():
    frame = VehicleFrame(BS, BS)
    ned = np.array([[10.0, 20.0, -30.0], [0.0, 0.0, 0.0]])
    assert np.allclose(frame.ned_to_mission(ned), [[20.0, 10.0, 30.0], [0.0, 0.0, 0.0]], atol=1e-6)


def test_vehicle_origin_offset_places_its_frame():
    """A vehicle whose EKF origin is 50 m east and 20 m north of the BS: its NED (0, 0, 0) is
    mission (50, 20, 0), and 100 m north of it is mission (50, 120, ~0)."""
    frame = VehicleFrame(origin_offset_geodetic(BS, np.array([50.0, 20.0, 0.0])), BS)
    assert np.allclose(frame.origin_in_mission(), [50.0, 20.0, 0.0], atol=1e-6)
    north = frame.ned_to_mission(np.array([100.0, 0.0, 0.0]))
    assert np.allclose(north[:2], [50.0, 120.0], atol=1e-3)
    assert abs(north[2]) < 0.01  # Earth curvature over 100 m: < 1 mm


def test_north_moves_latitude():
    lat, lon, _ = enu_to_geodetic(np.array([0.0, 111.0, 0.0]), BS)
    assert 0.0009 < lat - BS[0] < 0.00105 and abs(lon - BS[1]) < 1e-9
