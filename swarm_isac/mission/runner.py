"""The mission runtime: fly N vehicles with a policy while the BS beams, senses and tracks.

Phases (``MissionState``): preflight (connect; wait, within ``ready_timeout_s``, until every
vehicle has its EKF origin, a position estimate and passing pre-arm checks, the reason
saying what is still missing; read each origin, speeds, mode), taking_off (every vehicle at
once: arm and take off at once, so that none disarms itself on the ground while the others
are armed, a refused take-off retried a few times with a short backoff; climb; fly to the
configured start positions), tracking (the per-slot loop), returning (every vehicle flies
home and lands), then completed / aborted / failed. The climb, transit and return timeouts
follow the vehicles' own speeds (``phases``) unless the spec fixes them.

One slot t (ARCHITECTURE.md): the vehicles' positions are read at the end of slot t-1 and
converted to the mission frame; observation; policy; safety filter (speed, separation,
geofence, altitude floor -- on every command, whatever the policy says); setpoints out;
wait for the slot's end on the wall clock (then, where lead targets were sent, the waypoints
themselves: a lead target lies beyond its waypoint and is right for one slot's flight only,
so a late next command leaves the vehicles braking at their waypoints, not flying on to the
lead targets); read the positions the vehicles reached (their
distance from the waypoint sent is the slot's tracking error: wind, lag); step the
environment core (B = 1) with those reported positions, never the commanded ones, and the
slot's beams: SINRs, simulated echo
measurement, EKF and PCRB -- the same implementation as training and evaluation.

Planning ahead (``plan_ahead``, the default on the mavlink and mavsdk links): the vehicles
would hold for as long as the policy takes after a slot's end (mission time: the wall
latency times the time scale). So slot t+1 is planned during slot t instead, starting 1.5
times the recent planning time before its end: slot t is played on a copy of the core with
the vehicles where the response model has them at its end (from the latest telemetry, with
the acceleration the model gives them, and the targets they were sent) and the target
vehicles moved on at their velocities; the policy plans from that copy's observation, and
slot t+1's setpoints go out as soon as slot t's positions are read. Slot t itself is then
played on the real core with the reported positions, as above. A plan that runs past the
slot's end leaves the vehicles holding their waypoints (a timer sends them), and its
setpoints go out when it is done. Slot 1 is planned before the mission's clock starts, which
is when its setpoints go out: the vehicles do not spend part of it holding for its plan
(0.2-0.5 s of its 1 s at x5 with mpc-zf), as the simulation's never do.

A vehicle leaves the mission for good when its heartbeat has been silent for
``heartbeat_timeout_s`` (lost), or when, once flying the mission (armed in its link's
``track_mode``), it is seen disarmed or in another mode: an autopilot failsafe (GPS, battery,
GCS link) or an operator at another ground station took it. It then gets no more commands,
not even in the return (no fight over the mode), and keeps its last known position in the
physics; the departure (``departures``: cause, mode, the STATUSTEXT lines since it came under
the mission's control, slot) goes into the reason, the slot records and the summary. Before
tracking a departure fails the mission; while tracking the others continue or all return
(``on_vehicle_lost``). Nothing a vehicle does (or fails to do) raises out of ``run``.
"""

from __future__ import annotations

import contextlib
import copy
import logging
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from swarm_isac.config import SystemConfig
from swarm_isac.env import IsacCore, SlotResult
from swarm_isac.env.core import Action, Observation, fly_filter, region_bounds, safety_limits
from swarm_isac.env.safety import count_interventions
from swarm_isac.mission.frames import VehicleFrame
from swarm_isac.mission.launch import WALL_SLACK_S, LaunchPhases, _Failure, _Stop
from swarm_isac.mission.links import LinkError, VehicleLink
from swarm_isac.mission.links.base import FlightSpeeds, VehicleState
from swarm_isac.mission.links.forward import TargetReports  # ADSB_VEHICLE out
from swarm_isac.mission.phases import (
    return_timeout_s,
)
from swarm_isac.mission.spec import MissionListener, MissionSpec, MissionState, VehiclePhase
from swarm_isac.mission.telemetry import (
    all_landed,
    slot_record,
    summarise_mission,
    vehicle_reports,
)
from swarm_isac.policies import load as load_policy
from swarm_isac.vehicles import (
    Motion,
    WaypointCommand,
    advance_to_moment,
    command,
    response_params,
)

LOG = logging.getLogger(__name__)
REPORT_S = 0.5  # wall s between vehicle reports (``on_vehicles``) while no slot is flown
PLAN_WINDOW = 5  # plans whose longest sets how early the next starts (plan_ahead)
PLAN_SLACK_S = 0.005  # wall s added to that, for the send and the scheduler
PLAN_LEAD_MAX = 0.9  # of a slot: the most a plan is made ahead (a slower one comes late)
ACCELERATION_MEMORY_S = 2.0  # mission s: an older motion estimate gives no acceleration


@dataclass(frozen=True)
class _Plan:
    """One slot's action, the waypoints (1, N, 3) m the safety filter let through, and how
    many of them it changed."""

    action: Action
    flown: np.ndarray
    interventions: int


class MissionRunner(LaunchPhases):
    """Runs one ``MissionSpec`` in the calling thread; ``abort`` may come from any thread."""

    def __init__(
        self,
        spec: MissionSpec,
        listener: MissionListener | None = None,
        log_dir: Path | None = None,
    ) -> None:
        """``log_dir``: where each vehicle's flight log goes (``vehicle-I.tlog``; None: none)."""
        self.spec = spec
        self.log_dir = log_dir
        self.cfg = spec.check()
        self.policy = load_policy(spec.policy, self.cfg, spec.seed)
        self.response = response_params(self.cfg.vehicle_response)
        self.listener = listener
        self.limits = safety_limits(self.cfg, spec.geofence_min_m, spec.geofence_max_m)
        self._state = MissionState.created
        self._reason = "mission created"
        self._slot = 0
        self._abort = threading.Event()
        self._abort_reason = ""
        self.links: list[VehicleLink] = []
        self.target_reports = TargetReports(self.cfg.bs_geodetic, self.cfg.bs_position_m)
        self.target_links: list[VehicleLink] = []  # spec.target_vehicles, listened to only
        self.frames: list[VehicleFrame] = []
        self.departures: list[dict] = []  # why each left (``_leave``), in the order they did
        # texts_heard when each was first seen flying the mission's mode (None: not yet)
        self._control_began: list[int | None] = [None] * len(spec.vehicles)
        self.records: list[dict] = []
        self.latencies_s: list[float] = []  # wall s from a slot's end to the next setpoints out
        self.plan_wall_s: list[float] = []  # wall s of each plan made ahead (plan_ahead)
        # m: each vehicle's distance at a slot's end from where the plan made ahead had it
        self.ahead_errors_m: list[float] = []
        self._predicted_end_m = np.zeros((len(spec.vehicles), 3))
        self._targets_sent_m = np.zeros((len(spec.vehicles), 3))  # the last position targets
        self._motion: Motion | None = None  # while tracking: the last ``_motion_now``, and when
        self._motion_at = -np.inf
        self.missed_slots = 0
        self.interventions = 0
        self.positions_m = np.zeros((len(spec.vehicles), 3))
        self.velocities_mps = np.zeros((len(spec.vehicles), 3))  # mission ENU, as reported
        # mission ENU m/s^2 where the link reports it (kinematic), NaN where it does not
        self.accelerations_mps2 = np.full((len(spec.vehicles), 3), np.nan)
        self.homes_m: np.ndarray | None = None  # (N, 3) where each stood before take-off
        self.speeds: list[FlightSpeeds] = []
        self.takeoff_retries = [0] * len(spec.vehicles)
        self.phases = [VehiclePhase.preflight] * len(spec.vehicles)  # what each was told
        self._reported_at = -np.inf  # time.monotonic() of the last on_vehicles
        self.vehicles_landed: bool | None = None  # after the return: did every one land?

    # read-only views
    @property
    def plans_ahead(self) -> bool:
        """Whether each slot is planned before the one before it ends (``plan_ahead``; never
        on the kinematic link, whose vehicles do not move while it plans)."""
        return self.spec.plan_ahead and self.spec.link != "kinematic"

    @property
    def holds_waypoints(self) -> bool:
        """Whether the vehicles are sent their waypoints as position targets at a slot's end
        until the next slot's commands go out: a lead target is for its own slot only (the
        kinematic link flies each command as one whole slot)."""
        return self.cfg.waypoint_command != "position" and self.spec.link != "kinematic"

    @property
    def lost(self) -> list[int]:
        """The vehicles out of the mission, whatever the cause, in the order they left."""
        return [d["vehicle"] for d in self.departures]

    @property
    def state(self) -> MissionState:
        return self._state

    @property
    def reason(self) -> str:
        return self._reason

    @property
    def slot(self) -> int:
        return self._slot

    def abort(self, reason: str) -> None:
        """Ask the mission to stop: the vehicles hold, then return. Thread-safe."""
        if not self._abort.is_set():
            self._abort_reason = reason or "aborted by the operator"
            self._abort.set()

    # the mission
    def run(self) -> dict:
        """Fly the whole mission; returns its summary (see ``summarise_mission``)."""
        if self._state != MissionState.created:
            raise RuntimeError("MissionRunner.run: a runner flies one mission; make a new one")
        try:
            self._preflight()
            self._take_off()
            self._set_phase(VehiclePhase.tracking)
            self._transition(MissionState.tracking, f"tracking for {self.spec.slots} slots")
            self._track()
            self._return(MissionState.completed, self._completion_reason())
        except _Stop as stop:
            self._return(MissionState.aborted, str(stop))
        except (LinkError, _Failure) as err:
            self._return(MissionState.failed, str(err))
        except Exception as err:  # noqa: BLE001 -- a mission never crashes its host
            self._return(MissionState.failed, f"internal error: {type(err).__name__}: {err}")
        finally:
            for link in [*self.links, *self.target_links]:
                link.close()
        return summarise_mission(self)

    def _completion_reason(self) -> str:
        if self.departures:
            out = "; ".join(d["reason"] for d in self.departures)
            return f"all {self.spec.slots} slots flown; out of the mission: {out}"
        return f"all {self.spec.slots} slots flown"

    def _transition(self, state: MissionState, reason: str) -> None:
        self._state, self._reason = state, reason
        self._notify("on_state", state, reason)
        self._report_vehicles(every_s=0.0)

    def _set_phase(self, phase: VehiclePhase, vehicles: list[int] | None = None) -> None:
        """Put ``vehicles`` (None: every one still in the mission) in ``phase``."""
        out = set(self.lost)
        for i in range(len(self.phases)) if vehicles is None else vehicles:
            if i not in out:
                self.phases[i] = phase

    def _report_vehicles(self, every_s: float | None = None) -> None:
        """``on_vehicles`` with every vehicle's report, at most once per ``every_s`` wall s
        (None: REPORT_S, or each slot period where that is shorter)."""
        now = time.monotonic()
        every_s = min(REPORT_S, self.spec.slot_wall_s) if every_s is None else every_s
        if self.links and now - self._reported_at >= every_s:
            self._reported_at = now
            self._notify("on_vehicles", vehicle_reports(self))

    def _notify(self, method: str, *args) -> None:
        """Tell the listener (if it has ``method``: ``on_vehicles`` is optional); a listener
        that raises is logged, never stops the mission."""
        call = getattr(self.listener, method, None)
        if call is not None:
            try:
                call(*args)
            except Exception:  # noqa: BLE001
                LOG.exception("mission listener %s failed", method)

    def _track(self) -> None:
        spec, cfg = self.spec, self.cfg
        truth0 = self._target_truth()
        if truth0 is not None and cfg.tracker != "gm-phd":  # told its one target's start
            cfg = cfg.model_copy(
                update={
                    "target_start_position_m": tuple(truth0[0, :3]),
                    "target_start_velocity_mps": tuple(truth0[0, 3:]),
                    "target_acceleration_mps2": (0.0, 0.0, 0.0),
                    "target_family": None,
                    "targets": None,
                }
            )
        core = IsacCore(cfg, batch=1, seed=spec.seed, uav_positions=self._read_positions()[None])
        self.policy.reset(spec.seed)
        start = read_at = time.monotonic()
        pending: tuple | None = None  # slot t's result, recorded once t+1's setpoints are out
        ahead_plan: _Plan | None = None  # slot t's, planned before and sent at t-1's end
        for t in range(1, spec.slots + 1):
            self._check_abort()
            plan = ahead_plan
            if plan is None:  # planned now, from the slot's observation
                plan = self._plan(cfg, core.observation(), t)
                self._send(plan.flown[0], cfg.waypoint_command)
                self.latencies_s.append(time.monotonic() - read_at)
                if t == 1:  # the mission's clock starts as its first commands go out
                    start = time.monotonic()
            if pending is not None:
                self._emit(*pending)
            deadline = start + t * spec.slot_wall_s
            ahead_plan = None
            if self.plans_ahead and t < spec.slots:
                with self._hold_if_late(plan, deadline):
                    ahead_plan = self._plan_ahead(cfg, core, plan, t + 1, deadline)
            if time.monotonic() > deadline:
                self.missed_slots += 1
            self._sleep(deadline - time.monotonic())
            read_at = time.monotonic()  # latency: from here to the next setpoints sent
            positions = self._read_positions()
            reached = self._motion_now(positions)
            if ahead_plan is not None:  # slot t+1's commands, out at slot t's end
                self._send(ahead_plan.flown[0], cfg.waypoint_command)
                self.latencies_s.append(time.monotonic() - read_at)
                live = [i for i in range(len(positions)) if i not in set(self.lost)]
                missed_by = positions - self._predicted_end_m  # from where the plan had them
                self.ahead_errors_m.extend(np.linalg.norm(missed_by[live], axis=-1))
            elif self.holds_waypoints:
                self._send(plan.flown[0], "position")
            truth, present = self._slot_truth(core)
            result = core.step(plan.flown, plan.action.beams, truth, reached.batched(), present)
            self.interventions += plan.interventions
            self._slot = t
            missed_m = np.linalg.norm(positions - plan.flown[0], axis=-1)  # wind, lag, dead link
            pending = (result, plan.interventions, (read_at - start) * spec.time_scale, missed_m)
        if pending is not None:
            self._emit(*pending)

    def _plan(self, cfg: SystemConfig, obs: Observation, t: int) -> _Plan:
        """Slot t's action from ``obs`` through the safety filter."""
        try:
            action = self.policy.act(obs)
        except Exception as err:  # noqa: BLE001 -- reported as the mission's reason
            raise _Failure(
                f"policy {self.spec.policy} failed at slot {t}: {type(err).__name__}: {err}"
            ) from None
        flown = fly_filter(cfg, obs, action.waypoints, self.limits)
        return _Plan(action, flown, count_interventions(action.waypoints, flown))

    def _plan_ahead(
        self, cfg: SystemConfig, core: IsacCore, now: _Plan, t: int, deadline: float
    ) -> _Plan:
        """Slot t's plan, made before slot t-1 ends at ``deadline`` (monotonic s): slot t-1
        played on a copy of ``core`` with the vehicles where the response model has them at
        its end, from the latest telemetry and the targets they were sent (the real slot is
        played later, on the reported positions). Starts ``_lead_wall_s`` before the
        deadline."""
        self._sleep(deadline - self._lead_wall_s() - time.monotonic())
        self._check_abort()
        began = time.monotonic()
        known = self._motion_now(self._read_positions())
        left_s = max(deadline - began, 0.0) * self.spec.time_scale  # mission s to the end
        there = advance_to_moment(self.response, known, self._targets_sent_m, left_s)
        self._predicted_end_m = there.position_m
        truth, present = self._slot_truth(core, left_s)
        scratch = copy.deepcopy(core)
        scratch.step(now.flown, now.action.beams, truth, there.batched(), present)
        plan = self._plan(cfg, scratch.observation(), t)
        self.plan_wall_s.append(time.monotonic() - began)
        return plan

    def _motion_now(self, positions_m: np.ndarray) -> Motion:
        """The vehicles' motion now: ``positions_m`` (N, 3) and the reported velocities, with
        the reported acceleration where the link knows it (kinematic) and elsewhere the one the
        response model gives them, flown from the last such estimate to the targets sent since
        (MAVLink and MAVSDK telemetry do not report the autopilot's acceleration; an estimate
        made more than ``ACCELERATION_MEMORY_S`` of mission time ago is not used)."""
        now = time.monotonic()
        acceleration = np.zeros_like(positions_m)
        since_s = (now - self._motion_at) * self.spec.time_scale
        reported = ~np.isnan(self.accelerations_mps2)
        estimate = self._motion is not None and since_s <= ACCELERATION_MEMORY_S
        if estimate and not reported.all():
            flown = advance_to_moment(self.response, self._motion, self._targets_sent_m, since_s)
            acceleration = flown.acceleration_mps2
        acceleration = np.where(reported, self.accelerations_mps2, acceleration)
        self._motion = Motion(positions_m.copy(), self.velocities_mps.copy(), acceleration)
        self._motion_at = now
        return self._motion

    @contextlib.contextmanager
    def _hold_if_late(self, plan: _Plan, deadline: float) -> Iterator[None]:
        """While the next slot is planned ahead: should the plan run past ``deadline``
        (monotonic s), send ``plan``'s waypoints as position targets then, from a timer
        thread (lead targets are for their slot only: the vehicles hold at the waypoints, as
        when planning after the slot's end). No hold for plain position targets."""
        if not self.holds_waypoints:
            yield
            return
        failed: list[LinkError] = []

        def hold() -> None:
            try:
                self._send(plan.flown[0], "position")
            except LinkError as err:
                failed.append(err)

        timer = threading.Timer(max(deadline - time.monotonic(), 0.0), hold)
        timer.daemon = True
        timer.start()
        try:
            yield
        finally:
            timer.cancel()
            timer.join()  # a hold under way goes out before the next slot's commands
        if failed:
            raise failed[0]

    def _lead_wall_s(self) -> float:
        """How long before a slot's end its successor's planning starts (wall s): 1.5 times
        the longest of the last few plans, and 5 ms; ``PLAN_LEAD_MAX`` of a slot before the
        first and at most."""
        most = PLAN_LEAD_MAX * self.spec.slot_wall_s
        if not self.plan_wall_s:
            return most
        return min(most, 1.5 * max(self.plan_wall_s[-PLAN_WINDOW:]) + PLAN_SLACK_S)

    def _slot_truth(
        self, core: IsacCore, ahead_s: float = 0.0
    ) -> tuple[np.ndarray | None, np.ndarray | None]:
        """The slot's truth (1, K, 6) and targets in the air (1, K) for ``core.step`` from the
        V target vehicles, ``ahead_s`` s on at their velocities: slots 0..V-1 are the
        vehicles, any others stay empty (gm-phd's slots no vehicle fills); (None, None)
        without target vehicles (the models')."""
        vehicles = self._target_truth()
        if vehicles is None:
            return None, None
        vehicles[:, :3] += ahead_s * vehicles[:, 3:]
        truth = core.truth.copy()
        truth[0, : len(vehicles)] = vehicles
        return truth, (np.arange(truth.shape[1]) < len(vehicles))[None]

    def _emit(
        self, result: SlotResult, interventions: int, time_s: float, missed_m: np.ndarray
    ) -> None:
        record = slot_record(self, result, interventions, time_s, missed_m)
        for k in np.flatnonzero(result.track_reinitialised[0]):
            LOG.warning(
                "slot %d: target %d's track was lost (config.track_reinit) and started again "
                "from this slot's measurement", result.slot, k,
            )  # fmt: skip
        self.records.append(record)
        if result.confirmed is None:  # to the forward endpoints: the K estimates ...
            self.target_reports.send(self.links, result.estimate[0])
        else:  # ... or the GM-PHD's confirmed tracks, each under its label
            tracks = result.confirmed[0]
            self.target_reports.send(self.links, tracks.means, tracks.labels)
        self._notify("on_slot", record)

    def _return(self, final: MissionState, reason: str) -> None:
        """Stop every live vehicle where it is, send it home and wait (bounded) for it to land;
        the final reason says when they all did. A mission that ends before any vehicle was
        told to arm has nothing to bring back."""
        out = set(self.lost)
        started = [i for i, p in enumerate(self.phases) if p != VehiclePhase.preflight]
        live = [i for i in started if i not in out]
        if not started:
            self._transition(final, reason)
            return
        self._set_phase(VehiclePhase.returning)
        self._transition(MissionState.returning, reason)
        try:
            for i in live:
                self.links[i].hold()
            for i in live:
                self.links[i].return_home()
            timeout = self._return_timeout_s(live)
            wall = timeout / self.spec.time_scale + WALL_SLACK_S
            deadline = time.monotonic() + wall
            while any(self.links[i].state().armed for i in live):
                if time.monotonic() > deadline:
                    reason += (
                        f"; not every vehicle landed within {timeout:.0f} s (mission time, "
                        "return_timeout_s)"
                    )
                    break
                self._report_vehicles()
                time.sleep(min(0.05, self.spec.slot_wall_s))
        except Exception as err:  # noqa: BLE001 -- the return is best effort
            reason += f"; return incomplete: {err}"
        self.vehicles_landed = all_landed(vehicle_reports(self))
        if self.vehicles_landed:
            reason += "; all vehicles landed"
        self._transition(final, reason)

    def _return_timeout_s(self, live: list[int]) -> float:
        """Mission s for vehicles ``live`` to fly home from where they were last seen and land."""
        if self.spec.return_timeout_s is not None or not live:
            return self.spec.return_timeout_s or 0.0
        homes = self.positions_m if self.homes_m is None else self.homes_m
        here, home = self.positions_m[live], homes[live]
        speeds = [self.speeds[i] if self.speeds else FlightSpeeds() for i in live]
        away = np.linalg.norm(here[:, :2] - home[:, :2], axis=-1)
        return return_timeout_s(speeds, here[:, 2] - home[:, 2], away)

    # helpers
    def _check_abort(self) -> None:
        if self._abort.is_set():
            raise _Stop(self._abort_reason)

    def _sleep(self, seconds: float) -> None:
        """Sleep, waking at once on abort."""
        if seconds > 0 and self._abort.wait(seconds):
            self._check_abort()

    def _send(self, waypoints: np.ndarray, how: WaypointCommand = "position") -> None:
        """Each slot's waypoints (N, 3) mission ENU m to every live vehicle, sent as ``how``
        has it (``vehicles.command``: the waypoints, lead targets, or with feed-forward) from
        the vehicles' last reported state."""
        out = set(self.lost)
        state = Motion.at_rest(self.positions_m, self.velocities_mps)
        targets, velocities = command(
            self.response, state, waypoints, self.cfg.slot_duration_s, how,
            region_bounds(self.limits),
        )  # fmt: skip
        self._targets_sent_m = targets
        for i, link in enumerate(self.links):
            if i in out:
                continue
            frame = self.frames[i]
            velocity = None if velocities is None else velocities[i] @ frame.rotation
            link.send_position(frame.mission_to_ned(targets[i]), velocity)

    def _read_positions(self, before_tracking: bool = False) -> np.ndarray:
        """Latest positions (N, 3) mission ENU m; vehicles that went silent or left the
        mission's mode leave it (``_leave``)."""
        spec = self.spec
        now, out = time.monotonic(), set(self.lost)
        for i, link in enumerate(self.links):
            if i in out:
                continue
            st = link.state()
            if st.heartbeat_age_s(now) > spec.heartbeat_timeout_s:
                why = f"lost: no heartbeat for {spec.heartbeat_timeout_s} s"
                self._leave(i, "silent", why, st, before_tracking)
                continue
            if st.velocity_ned_mps is not None and i < len(self.frames):
                self.velocities_mps[i] = self.frames[i].ned_velocity_to_mission(st.velocity_ned_mps)
            if st.acceleration_ned_mps2 is not None and i < len(self.frames):
                frame = self.frames[i]
                self.accelerations_mps2[i] = frame.ned_velocity_to_mission(st.acceleration_ned_mps2)
            if st.position_ned_m is not None and i < len(self.frames):
                self.positions_m[i] = self.frames[i].ned_to_mission(st.position_ned_m)
            self._check_control(i, link.track_mode, st, before_tracking)
        return self.positions_m.copy()

    def _check_control(
        self, i: int, track_mode: str, st: VehicleState, before_tracking: bool
    ) -> None:
        """Vehicle i is the mission's from when it is seen armed in ``track_mode``; seen
        otherwise after that, its autopilot or another operator has taken it."""
        began = self._control_began[i]
        if st.armed and st.mode == track_mode:
            if began is None:
                self._control_began[i] = st.texts_heard
            return
        if began is None:
            return
        now_in = f"in {st.mode}" if st.armed else f"disarmed ({st.mode})"
        texts = st.texts_since(began)
        said = f"; it said: {' | '.join(texts[-3:])}" if texts else ""
        why = f"left the mission: {now_in}, not {track_mode}{said}"
        self._leave(i, "mode" if st.armed else "disarmed", why, st, before_tracking)

    def _leave(self, i: int, cause: str, why: str, st: VehicleState, before_tracking: bool) -> None:
        """Vehicle i is out of the mission for good (``cause``: silent, mode, disarmed)."""
        what = f"vehicle {i} ({self.spec.vehicles[i]}) {why}"
        began = self._control_began[i]
        texts = [] if began is None else st.texts_since(began)
        self.departures.append(
            {
                "vehicle": i,
                "connection": self.spec.vehicles[i],
                "cause": cause,
                "mode": st.mode,
                "armed": st.armed,
                "status_texts": texts,
                "slot": self._slot,
                "phase": self._state.value,
                "reason": what,
            }
        )
        if before_tracking:
            raise LinkError(what)
        if len(self.departures) == len(self.links):
            raise LinkError(f"{what}; every vehicle is out of the mission")
        if self.spec.on_vehicle_lost == "return_all":
            raise _Stop(f"{what}; all return (on_vehicle_lost = return_all)")
        self._transition(MissionState.tracking, f"{what}; the others continue")
