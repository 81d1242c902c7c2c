"""No-fly zones: the geometry's clearance against brute force, the safety filter that never
lets a waypoint (or the position a vehicle reaches) into a grown zone, a policy whose path
runs through a zone flying round it, and the refusals that name the field."""

from __future__ import annotations

import numpy as np
import pytest

from swarm_isac.config import build_config
from swarm_isac.config.zones import NoFlyZone, ZoneShape, zones_clearance_m
from swarm_isac.env.core import REACH_MARGIN_M, reach_model, safety_limits
from swarm_isac.env.safety import _pair_distances, safe_waypoints
from swarm_isac.experiments.rollout import rollout
from swarm_isac.policies import load

# an L (concave: a point in its notch is nearer the inner corner than any convex hull says)
L_SHAPE = [(0.0, 0.0), (40.0, 0.0), (40.0, 10.0), (10.0, 10.0), (10.0, 40.0), (0.0, 40.0)]


def _outline_distance(vertices: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Brute force: the distance from points (P, 2) to a polygon's outline sampled every
    millimetre."""
    edges = []
    for a, b in zip(vertices, np.roll(vertices, -1, axis=0), strict=True):
        t = np.linspace(0.0, 1.0, int(np.linalg.norm(b - a) * 1000) + 2)
        edges.append(a + t[:, None] * (b - a))
    outline = np.concatenate(edges)
    return np.linalg.norm(xy[:, None] - outline[None], axis=-1).min(axis=1)


@pytest.mark.parametrize("order", [1, -1], ids=["ccw", "cw"])
def test_a_polygon_s_clearance_is_the_distance_to_its_outline(rng, order):
    vertices = np.array(L_SHAPE)[::order]
    zone = ZoneShape.of(NoFlyZone(vertices_m=vertices.tolist(), floor_m=20.0, ceiling_m=90.0))
    xy = rng.uniform(-15, 55, (300, 2))
    points = np.concatenate([xy, np.full((300, 1), 50.0)], axis=1)
    signed, unit = zone.horizontal(xy)
    inside = ((xy[:, 0] < 10) & (xy[:, 1] < 40) | (xy[:, 0] < 40) & (xy[:, 1] < 10)) & (
        xy.min(axis=1) > 0
    )
    np.testing.assert_allclose(np.abs(signed), _outline_distance(vertices, xy), atol=1e-3)
    np.testing.assert_array_equal(signed < 0, inside)
    np.testing.assert_allclose(np.linalg.norm(unit, axis=-1), 1.0)
    np.testing.assert_allclose(zone.clearance_m(points), signed)  # within the band: sideways
    above = points + np.array([0.0, 0.0, 60.0])  # 20 m over the ceiling
    np.testing.assert_allclose(zone.clearance_m(above), np.maximum(signed, 20.0))


def test_a_cylinder_s_clearance_and_the_least_move_out():
    zone = ZoneShape.of(NoFlyZone(centre_m=(50.0, 0.0), radius_m=10.0, ceiling_m=60.0))
    points = np.array([[55.0, 0.0, 30.0], [50.0, 3.0, 58.0], [80.0, 0.0, 30.0]])
    np.testing.assert_allclose(zone.clearance_m(points), [-5.0, -2.0, 20.0])
    moved = zone.push_out(points, 2.5, lowest_m=10.0)
    np.testing.assert_allclose(moved[0], [62.5 * 1.0 + 7.5 * 0.0001, 0.0, 30.0])  # sideways
    assert moved[1, :2].tolist() == [50.0, 3.0] and moved[1, 2] == pytest.approx(62.5, abs=1e-3)
    np.testing.assert_array_equal(moved[2], points[2])  # clear already: not moved
    assert (zone.clearance_m(moved) >= 2.5).all()


def _zones() -> list[dict]:
    return [
        {"name": "mast", "centre_m": [70.0, 0.0], "radius_m": 12.0},
        {"vertices_m": [[p[0] + 40, p[1] - 60] for p in L_SHAPE], "floor_m": 0, "ceiling_m": 80},
    ]


@pytest.mark.parametrize("response", ["ideal", "arducopter"])
def test_the_filter_keeps_every_waypoint_and_every_arrival_clear_of_the_zones(rng, response):
    """Random candidates from random clear positions: the waypoints, and with the response
    model the ends of slot, clear every zone by zone_clearance_m, within the step and apart."""
    cfg = build_config({"n_uavs": 4, "no_fly_zones": _zones(), "no_fly_margin_m": 1.0,
                        "vehicle_response": response, "waypoint_command": "lead"})  # fmt: skip
    limits = safety_limits(cfg)
    assert cfg.zone_clearance_m == pytest.approx(1.0 + 2.5)
    b = 64
    previous = rng.uniform([20, -80, 15], [120, 40, 100], (b, 4, 3))
    clear = zones_clearance_m(limits.zones, previous).min(axis=1) >= cfg.zone_clearance_m
    apart = _pair_distances(previous).min(axis=(1, 2)) >= cfg.min_separation_m
    previous = previous[clear & apart]
    candidate = previous + rng.normal(0, 6, previous.shape)
    from swarm_isac.env.core import Observation

    zeros = np.zeros((len(previous), 4))
    obs = Observation(
        zeros,
        previous,
        zeros[:, 0],
        np.zeros((len(previous), 1, 6)),
        1,
        zeros[:, :1],
        None if response == "ideal" else np.zeros_like(previous),
    )
    reach = reach_model(cfg, obs, limits)
    flown = safe_waypoints(previous, candidate, limits, reach=reach)
    tight = cfg.zone_clearance_m * (1 - 1e-6)
    assert (zones_clearance_m(limits.zones, flown) >= tight).all()
    if reach is not None:
        assert (zones_clearance_m(limits.zones, reach(flown)) >= tight).all()
    assert (np.linalg.norm(flown - previous, axis=-1) <= cfg.max_step_m + 1e-9).all()
    assert (_pair_distances(flown).min(axis=(1, 2)) >= cfg.min_separation_m * (1 - 1e-9)).all()
    moved = np.linalg.norm(flown - candidate, axis=-1) > 1e-9
    assert moved.any() and not moved.all()  # the zones moved some, not every one


@pytest.mark.parametrize("policy", ["approach-zf", "mpc-zf"])
def test_uavs_whose_way_to_the_target_crosses_a_zone_fly_round_it(policy):
    """The target is beyond a mast 20 m across that stands between it and the UAVs: the
    UAVs, ideal and modelled alike, never come inside it grown by its clearance, and still
    close in on the target."""
    zone = [{"name": "mast", "centre_m": [75.0, 0.0], "radius_m": 10.0}]
    for response in ("ideal", "arducopter"):
        cfg = build_config({"target_start_position_m": [150.0, 0.0, 70.0], "slots": 40,
                            "target_start_velocity_mps": [0.0, 0.0, 0.0], "no_fly_zones": zone,
                            "vehicle_response": response, "waypoint_command": "lead"})  # fmt: skip
        rec = rollout(load(policy, cfg, 0), cfg, episodes=2, seed=0)
        limits = safety_limits(cfg)
        # modelled vehicles: the model predicts from position and velocity only (telemetry
        # has no acceleration), which REACH_MARGIN_M allows for, as for the standoff
        slack = 1e-5 if response == "ideal" else REACH_MARGIN_M
        clearance = zones_clearance_m(limits.zones, rec.uav_positions).min()
        assert clearance >= cfg.zone_clearance_m - slack and clearance > 0
        free = build_config({**cfg.model_dump(), "no_fly_zones": []})
        unzoned = rollout(load(policy, free, 0), free, episodes=2, seed=0)
        # without it the UAVs fly straight through the mast's place
        assert zones_clearance_m(limits.zones, unzoned.uav_positions).min() < 0
        start_gap = np.linalg.norm(rec.uav_positions[:, 0] - rec.truth[:, 0, None, 0, :3], axis=-1)
        end_gap = np.linalg.norm(rec.uav_positions[:, -1] - rec.truth[:, -1, None, 0, :3], axis=-1)
        assert (end_gap < start_gap - 30.0).all()  # round it, on to the target


def test_zones_that_cannot_be_flown_or_read_are_refused_naming_the_field():
    with pytest.raises(ValueError, match=r"no_fly_zones\.0 \(mast\): UAV 0 starts -7 m from it"):
        build_config({"no_fly_zones": [{"name": "mast", "centre_m": [30, 10], "radius_m": 7}]})
    grown = r"no_fly_zones\.0: UAV 1 starts 1.5 m from it.*zone_clearance_m = 2.5 m"
    with pytest.raises(ValueError, match=grown):
        build_config({"no_fly_zones": [{"centre_m": [30, -21.5], "radius_m": 10}]})
    with pytest.raises(ValueError, match="give either centre_m and radius_m"):
        build_config({"no_fly_zones": [{"centre_m": [0, 90], "radius_m": 5,
                                        "vertices_m": [[0, 0], [1, 0], [0, 1]]}]})  # fmt: skip
    with pytest.raises(ValueError, match="a cylinder needs both"):
        build_config({"no_fly_zones": [{"centre_m": [0, 90]}]})
    with pytest.raises(ValueError, match=r"ceiling_m: must be above floor_m = 50"):
        build_config({"no_fly_zones": [{"centre_m": [0, 90], "radius_m": 5, "floor_m": 50,
                                        "ceiling_m": 40}]})  # fmt: skip
    with pytest.raises(ValueError, match="vertices_m: the polygon has no area"):
        build_config({"no_fly_zones": [{"vertices_m": [[0, 90], [10, 90], [20, 90]]}]})
    ok = build_config({"no_fly_zones": [{"centre_m": [30, 10], "radius_m": 7, "floor_m": 80}]})
    assert ok.no_fly_zones[0].floor_m == 80  # under it: the starts at 70 m clear it by 10 m
