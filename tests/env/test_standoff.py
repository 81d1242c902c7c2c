"""The target standoff: waypoints and the positions the vehicles reach stay outside the
sphere about each predicted target (and where it is heading), and a geometry that cannot be
flown is refused naming its field."""

from __future__ import annotations

import numpy as np
import pytest

from swarm_isac.config import ConfigError, build_config
from swarm_isac.env.core import IsacCore, fly_filter, reach_model, safety_limits
from swarm_isac.env.safety import KeepOut, keep_standoff, push_out
from swarm_isac.mission.spec import MissionSpec
from swarm_isac.policies import load


def _keep_out(rng, b=6, k=2) -> KeepOut:
    state = np.concatenate([rng.uniform(-50, 50, (b, k, 3)), rng.normal(0, 2, (b, k, 3))], -1)
    return KeepOut.around(state, np.broadcast_to(np.eye(3), (b, k, 3, 3)), 20.0, 3.0, (0.0, 2.0))


def test_push_out_leaves_every_point_outside_every_sphere(rng):
    keep_out = _keep_out(rng)
    points = rng.uniform(-60, 60, (6, 5, 3))
    assert (keep_out.distance_m(points) < 0).any()
    assert (keep_out.distance_m(push_out(points, keep_out)) >= 0).all()
    centres, radii = keep_out.spheres()
    assert centres.shape == (6, 4, 3) and np.allclose(radii, 20.0 + 3.0 * np.sqrt(3.0))


def test_the_standoff_is_kept_where_the_vehicles_arrive(rng):
    """With the response model the reached positions, not only the waypoints, are outside."""
    cfg = build_config({"n_uavs": 3, "vehicle_response": "arducopter",
                        "min_target_standoff_m": 20.0})  # fmt: skip
    core = IsacCore(cfg, batch=4, seed=1)
    obs = core.observation()
    moving = rng.normal(0, 0.3, (4, 3, 3))  # drifting (not so fast that they cannot stop)
    obs = type(obs)(**{**obs.__dict__, "uav_velocities": moving})
    targets = obs.target_estimate[..., :3]
    candidate = np.repeat(targets, 3, axis=1) + rng.normal(0, 1, (4, 3, 3))  # at the target
    reach = reach_model(cfg, obs)
    flown = keep_standoff(candidate, obs.keep_out, reach)
    assert (obs.keep_out.distance_m(reach(flown)) >= -1e-6).all()
    assert (obs.keep_out.distance_m(flown) >= 0).all()


def test_a_vehicle_that_would_overrun_its_waypoint_is_sent_where_it_can_still_stop():
    """Vehicles that end a slot at their waypoints but would overrun them by 6 m east while
    braking: kept out by their ends only, they would stop inside a still target's sphere;
    kept out by their stopping points too (against the next slot's spheres), they stop
    outside, and still end outside."""
    state = np.array([[[0.0, 0.0, 70.0, 0.0, 0.0, 0.0]]])
    keep_out = KeepOut.around(state, np.zeros((1, 1, 3, 3)), 20.0, 3.0, (0.0, 1.0))
    candidate = np.array([[[-15.0, 0.0, 70.0], [-12.0, 3.0, 70.0]]])  # (1, 2, 3): inside

    def reach(waypoints):
        return waypoints

    def stop(waypoints):
        return waypoints + np.array([6.0, 0.0, 0.0])

    ended_only = keep_standoff(candidate, keep_out, reach)
    assert (keep_out.distance_m(ended_only) >= -1e-6).all()
    assert (keep_out.distance_m(stop(ended_only)) < -1.0).all()
    braked = keep_standoff(candidate, keep_out, reach, stop, 1.0)
    assert (keep_out.distance_m(braked) >= -1e-6).all()
    assert (keep_out.extended(1.0).distance_m(stop(braked)) >= -1e-6).all()
    # a vehicle whose stop no waypoint brings nearer keeps the one its end needs
    np.testing.assert_array_equal(
        keep_standoff(candidate, keep_out, reach, lambda w: np.full_like(w, 3.0), 1.0),
        ended_only,
    )


def test_a_lagging_vehicle_is_pushed_out_in_a_few_model_flights():
    """A vehicle carried 10 m east by its momentum whose slot ends 40 % of the way to its
    waypoint (it lags) ends 3.6 m inside: the pushes follow the measured gain, so its end is
    out after two pushes (3 flights of the model), where pushing by the depth alone closes
    in 0.6x a round and leaves it 2 cm inside after the 10 rounds. One that barely answers
    (1 %: it brakes as hard as it can) is left after one push, not sent off after an end
    that will not come."""
    state = np.array([[[0.0, 0.0, 70.0, 0.0, 0.0, 0.0]]])
    keep_out = KeepOut.around(state, np.zeros((1, 1, 3, 3)), 20.0, 0.0)
    here = np.array([[[-30.0, 0.0, 70.0]]])
    candidate = np.array([[[-21.0, 0.0, 70.0]]])

    def counted(gain):
        flights = []

        def reach(waypoints):
            flights.append(1)
            return here + [10.0, 0.0, 0.0] + gain * (waypoints - here)

        return flights, reach

    flights, lagging = counted(0.4)
    out = keep_standoff(candidate, keep_out, lagging)
    assert len(flights) == 3 and keep_out.distance_m(lagging(out)).min() >= 0.0
    flights, stiff = counted(0.01)
    out = keep_standoff(candidate, keep_out, stiff)
    assert len(flights) == 2 and np.linalg.norm(out - candidate) < 0.2


def test_the_shipped_far_target_policy_keeps_the_standoff_offline():
    """res-happo-far-target-n2-arducopter, the far-target geometry's default at N = 2, in a
    mission's system: it came 18.6 m from the target while only the slots' ends were kept
    out (the vehicles overran their standoff while braking)."""
    spec = MissionSpec(policy="res-happo-far-target-n2-arducopter", vehicles=["k"] * 2,
                       link="kinematic", scenario="far-target", slots=60, seed=3)  # fmt: skip
    cfg = spec.check()
    from swarm_isac.experiments.rollout import rollout

    rec = rollout(load(spec.policy, cfg, spec.seed), cfg, episodes=1, seed=spec.seed)
    assert cfg.min_target_standoff_m == 20.0
    assert rec.closest_target_approach_m() >= cfg.min_target_standoff_m


def test_no_standoff_leaves_the_paper_filter_as_it_was(rng, cfg):
    core = IsacCore(cfg, batch=3, seed=2)
    obs = core.observation()
    assert obs.keep_out is None and obs.uav_velocities is None
    candidate = obs.uav_positions + rng.normal(0, 4, obs.uav_positions.shape)
    from swarm_isac.env import safe_waypoints

    np.testing.assert_array_equal(
        fly_filter(cfg, obs, candidate, safety_limits(cfg)),
        safe_waypoints(obs.uav_positions, candidate, safety_limits(cfg)),
    )


@pytest.mark.parametrize("policy", ["hover-zf", "approach-zf", "mpc-zf"])
def test_a_target_flying_straight_at_the_uavs_never_comes_inside_the_standoff(policy):
    """Offline, in a mission's system: the UAVs give way to a 3 m/s intruder."""
    spec = MissionSpec(
        policy=policy, vehicles=["k"] * 2, link="kinematic", slots=50,
        targets=[{"start_position_m": [100.0, 0.0, 70.0], "start_velocity_mps": [-3.0, 0, 0]}],
    )  # fmt: skip
    cfg = spec.check()
    from swarm_isac.experiments.rollout import rollout

    rec = rollout(load(policy, cfg, 0), cfg, episodes=1, seed=0)
    assert rec.closest_target_approach_m() >= cfg.min_target_standoff_m
    assert rec.truth[0, -1, 0, 0] < 30.0 - 50.0  # it flew through where the UAVs started


def test_geometries_that_cannot_be_flown_are_refused():
    with pytest.raises(ValueError, match=r"target_start_position_m: the target starts at -10 m"):
        build_config({"target_start_position_m": [180, 90, -10]})
    with pytest.raises(ValueError, match=r"targets\.1\.start_position_m: the target starts 3"):
        build_config({"min_target_standoff_m": 20, "targets": [
            {"start_position_m": [60, 0, 60]}, {"start_position_m": [33, 10, 70]}]})  # fmt: skip
    base = {"policy": "hover-zf", "vehicles": ["k"] * 2, "link": "kinematic"}
    with pytest.raises(
        ConfigError, match=r"inside min_target_standoff_m \(allowed range: >= 20.0 m"
    ):
        MissionSpec(**base, config={"target_start_position_m": [40, 10, 75]}).check()
    with pytest.raises(ConfigError, match="config.target_start_position_m: the target must start"):
        MissionSpec(**base, config={"target_start_position_m": [1500, 0, 70]}).check()
    # offline, the paper's own standoff of 0 takes a target near the UAVs
    assert build_config({"target_start_position_m": [40, 10, 75]}).min_target_standoff_m == 0
