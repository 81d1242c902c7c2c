"""Missions over the in-process kinematic link: the same physics as the simulation."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from swarm_isac.experiments.rollout import rollout
from swarm_isac.mission.runner import MissionRunner
from swarm_isac.mission.spec import MissionSpec, MissionState
from swarm_isac.policies import make_policy

REQUIRED = {
    "slot", "time_s", "pcrb_trace", "sinr_comm", "sinr_comm_db", "sinr_bs_sensing",
    "uav_positions", "target_truth", "target_estimate", "beam_powers_w",
    "safety_interventions", "vehicles",
}  # fmt: skip


class Recorder:
    def __init__(self) -> None:
        self.states: list[tuple[MissionState, str]] = []
        self.slots: list[dict] = []

    def on_state(self, state, reason):
        self.states.append((state, reason))

    def on_slot(self, record):
        self.slots.append(record)


@pytest.mark.parametrize("policy", ["hover-zf", "hover-mrt"])
def test_kinematic_mission_equals_the_simulation(policy):
    """Hovering at the start positions, a mission is the simulation's episode, same seed,
    in the mission's own system (its link's vehicle response, its target standoff)."""
    spec = MissionSpec(
        policy=policy, vehicles=["kinematic"] * 3, link="kinematic", slots=20,
        time_scale=1e5, seed=4, position_tolerance_m=1e-3,
    )  # fmt: skip
    summary = MissionRunner(spec).run()
    cfg = spec.check()
    assert (cfg.vehicle_response, cfg.min_target_standoff_m) == ("arducopter", 20.0)
    sim = rollout(make_policy(policy, cfg, 4), cfg, episodes=1, seed=4)
    assert summary["state"] == "completed" and summary["slots_flown"] == 20
    assert summary["mean_pcrb_trace"] == pytest.approx(sim.pcrb_trace.mean(), rel=1e-6)
    assert summary["violation_rate"] == pytest.approx(float(np.mean(sim.sinr_comm < cfg.gamma_min)))


def test_states_records_and_json():
    import json

    rec = Recorder()
    spec = MissionSpec(policy="random", vehicles=["kinematic"] * 2, link="kinematic", slots=8,
                       time_scale=1e5)  # fmt: skip
    summary = MissionRunner(spec, rec).run()
    states = [s for s, _ in rec.states]
    assert states[0] == MissionState.preflight and states[-1] == MissionState.completed
    for needed in (MissionState.taking_off, MissionState.tracking, MissionState.returning):
        assert needed in states
    assert [r["slot"] for r in rec.slots] == list(range(1, 9))
    for r in rec.slots:
        assert set(r) >= REQUIRED
        assert np.asarray(r["uav_positions"]).shape == (2, 3)
        assert len(r["beam_powers_w"]) == 3 and len(r["target_truth"]) == 6
        assert {"id", "connected", "armed", "mode", "position_enu_m", "lost"} <= set(
            r["vehicles"][0]
        )
        json.dumps(r, allow_nan=False)
    json.dumps(summary, allow_nan=False)
    assert summary["safety_interventions"] == sum(r["safety_interventions"] for r in rec.slots)


def test_abort_from_another_thread():
    rec = Recorder()
    spec = MissionSpec(policy="hover-zf", vehicles=["kinematic"] * 2, link="kinematic",
                       slots=10000, time_scale=200)  # fmt: skip
    runner = MissionRunner(spec, rec)
    started = threading.Event()
    rec.on_slot = lambda r: started.set()
    worker = threading.Thread(target=runner.run)
    worker.start()
    assert started.wait(30)
    runner.abort("operator says stop")
    worker.join(30)
    assert not worker.is_alive()
    assert runner.state == MissionState.aborted and "operator says stop" in runner.reason
    assert [s for s, _ in rec.states][-2:] == [MissionState.returning, MissionState.aborted]
    assert 0 < runner.slot < 10000


class Reckless:
    """Sends every UAV into the ground at one point far outside the geofence."""

    name = "reckless"

    def __init__(self, inner):
        self.inner = inner

    def reset(self, seed=None):
        self.inner.reset(seed)

    def act(self, obs):
        from swarm_isac.env import Action

        action = self.inner.act(obs)
        return Action(np.full_like(action.waypoints, [5000.0, 0.0, -50.0]), action.beams)


def test_the_safety_filter_overrides_a_reckless_policy():
    spec = MissionSpec(policy="hover-zf", vehicles=["kinematic"] * 3, link="kinematic",
                       slots=100, time_scale=1e5, geofence_max_m=(200.0, 200.0, 150.0))  # fmt: skip
    runner = MissionRunner(spec)
    runner.policy = Reckless(runner.policy)
    summary = runner.run()
    assert summary["state"] == "completed"
    assert summary["safety_interventions"] == 3 * 100
    path = np.array([r["uav_positions"] for r in runner.records])  # (T, N, 3)
    steps = np.linalg.norm(np.diff(path, axis=0), axis=-1)
    assert steps.max() <= runner.cfg.max_step_m + 1e-6
    gaps = np.linalg.norm(path[:, :, None] - path[:, None], axis=-1)[:, *np.triu_indices(3, 1)]
    assert gaps.min() >= runner.cfg.min_separation_m - 1e-6
    assert path[..., 2].min() >= runner.cfg.altitude_floor_m - 1e-6
    # the waypoints stop at the fence; an autopilot braking onto one overshoots by a few dm
    # (ArduCopter SITL: 0.35 m on a 10 m step, tests/fixtures/sitl/arducopter/steps.tlog)
    assert 199.0 < path[..., 0].max() <= 200.0 + 0.5


def test_a_shipped_learned_policy_flies_a_mission():
    """The mission loads shipped policies like ``evaluate`` does, and flies the simulation's
    episode: the learned UAVs move, and the flown positions are the vehicles' (not exactly
    the waypoints). The vehicles start their first slot at rest on their start positions,
    as the simulation's do (a 1 mm position tolerance: the default 0.5 m lets the transit
    end 0.11 m short and still moving, which this policy's 10 slots turned into 7 % of
    trace)."""
    from swarm_isac.policies import load

    spec = MissionSpec(
        policy="c-happo-n2",
        vehicles=["kinematic"] * 2,
        link="kinematic",
        slots=10,
        time_scale=1e5,
        seed=2,
        position_tolerance_m=1e-3,
    )
    summary = MissionRunner(spec).run()
    cfg = spec.check()
    sim = rollout(load("c-happo-n2", cfg, 2), cfg, episodes=1, seed=2)
    assert summary["state"] == "completed" and summary["slots_flown"] == 10
    assert summary["mean_pcrb_trace"] == pytest.approx(sim.pcrb_trace.mean(), rel=0.01)


def test_a_mission_tracks_a_turning_target_with_the_imm():
    """The mission spec's config carries the truth model and the tracker: on the turning
    target the mission is the simulation's episode, IMM and all."""
    rec = Recorder()
    spec = MissionSpec(
        policy="hover-zf", vehicles=["kinematic"] * 3, link="kinematic", slots=30,
        time_scale=1e5, seed=2, scenario="turning-target", config={"tracker": "imm"},
        position_tolerance_m=1e-3,
    )  # fmt: skip
    summary = MissionRunner(spec, rec).run()
    cfg = spec.check()
    sim = rollout(make_policy("hover-zf", cfg, 2), cfg, episodes=1, seed=2)
    assert summary["state"] == "completed"
    assert summary["mean_pcrb_trace"] == pytest.approx(sim.pcrb_trace.mean(), rel=1e-5)
    truth = np.array([r["target_truth"] for r in rec.slots])
    estimate = np.array([r["target_estimate"] for r in rec.slots])
    np.testing.assert_allclose(estimate, sim.estimate[0, 1:, 0], rtol=1e-5, atol=1e-5)
    heading = np.degrees(
        np.arctan2(truth[-1, 4], truth[-1, 3]) - np.arctan2(truth[9, 4], truth[9, 3])
    )
    assert heading == pytest.approx(60.0)  # slots 11..30 of the 3 deg/s turn
    assert np.max(np.linalg.norm(estimate[:, :3] - truth[:, :3], axis=1)) < 1.0
