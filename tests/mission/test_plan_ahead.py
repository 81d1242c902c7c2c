"""Planning ahead (``MissionSpec.plan_ahead``): each slot's commands are planned before the
slot before it ends, from the vehicles' predicted states, and go out at the boundary."""

from __future__ import annotations

import time

import numpy as np
import pytest

from swarm_isac.mission.runner import MissionRunner
from tests.mission.helpers import fly, stub_spec

SPEEDUP = 10.0  # a slot of 0.1 s wall: mpc-zf's planning is a good part of it


class SlowPolicy:
    """The mission's policy, taking ``delay_s`` wall s more over each action from its call
    ``from_call`` on (1: the first slot's)."""

    def __init__(self, policy, delay_s: float, from_call: int = 2) -> None:
        self.policy, self.delay_s, self.from_call, self.calls = policy, delay_s, from_call, 0

    def reset(self, seed):
        self.policy.reset(seed)

    def act(self, obs):
        self.calls += 1
        if self.calls >= self.from_call:
            time.sleep(self.delay_s)
        return self.policy.act(obs)


def sends_of(runner: MissionRunner) -> list[tuple[float, str, list]]:
    """Wrap the runner's ``_send``: (monotonic s, how, waypoints) of every send."""
    sent, send = [], runner._send

    def recorded(waypoints, how="position"):
        sent.append((time.monotonic(), how, waypoints.round(6).tolist()))
        send(waypoints, how)

    runner._send = recorded
    return sent


def test_commands_planned_ahead_go_out_at_the_slot_boundary(stub_swarm):
    """mpc-zf planning a slot takes tens of ms; planned ahead, the commands leave within a
    fraction of that after each slot's end, every slot is flown, holds go out only for the
    plans that missed their slot's end (none on an idle host), and the vehicles end each slot
    near where the plan had them (the stub flies the model the plans predict with: what is
    left is the acceleration and the part step the ground station estimates)."""
    swarm = stub_swarm(2, speedup=SPEEDUP)
    spec = stub_spec(swarm.connection_strings, policy="mpc-zf", slots=12, time_scale=SPEEDUP)
    runner = MissionRunner(spec)
    sent = sends_of(runner)
    summary = runner.run()
    assert summary["state"] == "completed", summary["reason"]
    assert summary["slots_flown"] == 12 and summary["plan_ahead"] is True
    assert len(runner.plan_wall_s) == 11 and summary["plan_ms_p50"] > 0
    # from a slot's end to its successor's commands: a send, not a plan
    assert summary["slot_latency_ms_p50"] < summary["plan_ms_p50"], summary
    # against the vehicles' 2.7-3.7 m lag behind a plain position target (what a plan that
    # ignored their response would be off by), and the 5 m a slot they may fly. The median,
    # not the RMS, carries the verdict: a plan that comes late (a loaded host: a plan starts
    # up to 0.8 s of mission time ahead, a late one later still) is off by more. Alone here
    # at x10: median 0.14-0.17 m (RMS 0.15-0.20); with two CPU burners beside it median
    # 0.21-0.49 m (RMS 0.21-0.73, up to 11 slots missed); under make test's load median
    # 1.25 m once, RMS 2.59 m another time
    errors = np.asarray(runner.ahead_errors_m)
    assert np.median(errors) < 2.0 and summary["plan_ahead_error_m_rms"] < 5.0, summary
    leads = [i for i, (_, how, _) in enumerate(sent) if how == "lead"]
    assert len(leads) == 12
    holds = [s for s in sent[leads[0] : leads[-1]] if s[1] == "position"]
    assert len(holds) <= summary["missed_slots"], (holds, summary["missed_slots"])


def test_a_late_plan_leaves_the_vehicles_holding_their_waypoints(stub_swarm):
    """A plan still running at the slot's end: the slot's waypoints go out as plain position
    targets then (a lead target is for its own slot only), and the late lead targets after."""
    swarm = stub_swarm(2, speedup=SPEEDUP)
    spec = stub_spec(swarm.connection_strings, policy="approach-zf", slots=4, time_scale=SPEEDUP)
    runner = MissionRunner(spec)
    assert runner.cfg.waypoint_command == "lead"
    runner.policy = SlowPolicy(runner.policy, 1.5 * spec.slot_wall_s)
    sent = sends_of(runner)
    summary = runner.run()
    assert summary["state"] == "completed", summary["reason"]
    tracking = [s for s in sent if s[1] in ("lead", "position")]
    leads = [i for i, s in enumerate(tracking) if s[1] == "lead"]
    assert len(leads) == 4  # one per slot
    for before, after in zip(leads, leads[1:], strict=False):
        holds = [s for s in tracking[before + 1 : after] if s[1] == "position"]
        assert holds, f"no hold between lead targets {before} and {after}: {tracking}"
        assert holds[0][2] == tracking[before][2]  # the slot's own waypoints
    assert summary["missed_slots"] >= 3


@pytest.mark.parametrize("ahead", [True, False])
def test_the_kinematic_link_always_plans_after(ahead):
    """Its vehicles fly each command as one whole slot: the mission is the same either way."""
    spec = stub_spec(["k"] * 2, link="kinematic", policy="mpc-zf", slots=8, time_scale=1e5)
    base = fly(spec)
    summary = fly(spec.model_copy(update={"plan_ahead": ahead}))
    assert summary["plan_ahead"] is False and summary["plan_ms_p50"] is None
    assert summary["mean_pcrb_trace"] == base["mean_pcrb_trace"]


def test_the_first_slot_is_whole_however_long_its_plan_takes(stub_swarm):
    """Slot 1 is planned before the mission's clock starts: with a policy that takes 0.4 of
    a slot, slot 2's commands still go out a whole slot after slot 1's (before, the vehicles
    held for the plan and flew slot 1 in 0.6 of its time)."""
    swarm = stub_swarm(2, speedup=SPEEDUP)
    spec = stub_spec(swarm.connection_strings, policy="approach-zf", slots=3, time_scale=SPEEDUP)
    runner = MissionRunner(spec)
    runner.policy = SlowPolicy(runner.policy, 0.4 * spec.slot_wall_s, from_call=1)
    sent = sends_of(runner)
    summary = runner.run()
    assert summary["state"] == "completed", summary["reason"]
    leads = [when for when, how, _ in sent if how == "lead"]
    assert leads[1] - leads[0] > 0.8 * spec.slot_wall_s, (leads, spec.slot_wall_s)
