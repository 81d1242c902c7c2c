"""Runs the missions: checks a request, launches its vehicles and its runner thread, records
every state and slot, fans them out live, and stops everything cleanly on shutdown."""

from __future__ import annotations

import json
import logging
import math
import threading
import time
from contextlib import ExitStack
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

import numpy as np

from api.catalogue import best_shipped_policy, find_policy
from api.flightlog import mission_folder, write_files
from api.metrics import ServiceMetrics
from api.schemas import MissionCreate, StubVehicles
from api.settings import ServiceSettings
from api.store import TERMINAL_STATES, MissionRow, Store, utc_now
from api.stream import Hub
from api.views import detail_fields
from sim import StubSwarm
from swarm_isac.config import ConfigError, SystemConfig, build_config
from swarm_isac.mission import MissionRunner
from swarm_isac.mission.spec import flight_defaults
from swarm_isac.mission.telemetry import vehicle_reports
from swarm_isac.policies import FALLBACK_POLICY

log = logging.getLogger("swarm_isac.api")

INTERRUPTED_REASON = "the service stopped while the mission was running"
SHUTDOWN_REASON = "service stopped"  # the abort of every live mission at shutdown


class MissionRejected(ValueError):
    """The request cannot fly; ``errors`` are FastAPI-style {loc, msg, type} entries (422)."""

    def __init__(self, errors: list[dict[str, Any]]) -> None:
        super().__init__("; ".join(e["msg"] for e in errors))
        self.errors = errors


class MissionConflict(RuntimeError):
    """The request is valid but cannot start now (409): capacity or vehicles in use."""


def jsonable(value: Any) -> Any:
    """numpy arrays and scalars -> lists and numbers, enums -> values, non-finite -> None."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple | np.ndarray):
        return [jsonable(v) for v in value]
    if isinstance(value, Enum):
        return value.value
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _field_error(field_path: str, message: str) -> dict[str, Any]:
    loc = ["body", *field_path.split(".")] if field_path else ["body"]
    return {"loc": loc, "msg": message, "type": "value_error"}


def config_errors(err: ConfigError, prefix: str = "") -> list[dict[str, Any]]:
    """ConfigError's 'field: reason; field: reason' -> one entry per field, under ``prefix``."""
    errors = []
    for part in str(err).split("; "):
        path, sep, _ = part.partition(": ")
        path = path if sep and " " not in path else ""
        errors.append(_field_error(".".join(p for p in (prefix, path) if p), part))
    return errors


@dataclass
class LiveMission:
    """A mission between its launch and its final state (guarded by the manager's lock)."""

    id: int
    request: MissionCreate
    system_config: dict[str, Any]
    connection_strings: list[str]
    view: dict[str, Any]  # MissionDetail's fields, kept current (under the manager's lock)
    runner: MissionRunner | None = None
    abort_reason: str | None = None
    thread: threading.Thread | None = None
    last_state: str = "created"
    swarm: StubSwarm | None = None
    ended: bool = False  # its end is recorded (by its thread, or by the shutdown)
    final: tuple[str, str, Any] | None = None  # its final (state, reason, at), stored at its end
    done: threading.Event = field(default_factory=threading.Event)


class _Recorder:
    """The MissionListener of one mission: store, count, publish."""

    def __init__(self, manager: MissionManager, live: LiveMission) -> None:
        self.manager = manager
        self.live = live

    def on_state(self, state, reason: str) -> None:
        """Store and show a state; a final one is stored with the summary (``_finish``), so
        that no reader sees a mission ended without its summary."""
        state, at = jsonable(state), utc_now()
        self.live.last_state = state
        if state in TERMINAL_STATES:
            self.live.final = (state, reason, at)
        else:
            self.manager.store.record_state(self.live.id, state, reason, at)
            transitions = [*self.live.view["transitions"], {"at": at, "state": state,
                                                            "reason": reason}]  # fmt: skip
            self.manager.update_view(
                self.live, state=state, reason=reason, updated_at=at, transitions=transitions
            )
        self.manager.hub.publish(
            self.live.id, json.dumps(state_message(self.live.id, state, reason, final=False))
        )

    def on_vehicles(self, reports: list[dict]) -> None:
        reports = jsonable(reports)
        self.manager.update_view(self.live, vehicle_states=reports)
        self.manager.hub.publish(self.live.id, json.dumps(vehicles_message(self.live.id, reports)))

    def on_slot(self, record: dict) -> None:
        record, at = jsonable(record), utc_now()
        self.manager.store.record_slot(self.live.id, record, at)
        self.manager.update_view(self.live, slot=record["slot"], latest=record, updated_at=at)
        self.manager.metrics.slots.inc()
        text = json.dumps(slot_message(self.live.id, record))
        self.manager.hub.publish(self.live.id, text, slot=record["slot"])


def slot_message(mission_id: int, record: dict[str, Any]) -> dict[str, Any]:
    return {"type": "slot", "mission_id": mission_id, "record": record}


def vehicles_message(mission_id: int, reports: list[dict[str, Any]]) -> dict[str, Any]:
    """Every vehicle's report (``telemetry.vehicle_reports``) while no slot is flown."""
    return {"type": "vehicles", "mission_id": mission_id, "vehicles": reports}


def slot_message_text(mission_id: int, record_text: str) -> str:
    """``json.dumps(slot_message(...))`` of a record stored as JSON text, without decoding it."""
    return f'{{"type": "slot", "mission_id": {mission_id}, "record": {record_text}}}'


def state_message(
    mission_id: int, state: str, reason: str, final: bool, summary: dict | None = None
) -> dict[str, Any]:
    message = {
        "type": "state",
        "mission_id": mission_id,
        "state": state,
        "reason": reason,
        "final": final,
    }
    if final:
        message["summary"] = summary
    return message


class MissionManager:
    def __init__(self, store: Store, settings: ServiceSettings, metrics: ServiceMetrics) -> None:
        self.store = store
        self.settings = settings
        self.metrics = metrics
        self.hub = Hub(settings.stream_queue_messages, metrics.stream_dropped.inc)
        self._lock = threading.Lock()
        self._live: dict[int, LiveMission] = {}
        self._stopping = False

    # checks
    def with_defaults(self, request: MissionCreate) -> MissionCreate:
        """The request with its policy filled in: a request that names none flies the best
        shipped policy for its N and its geometry (``best_shipped_policy``); one whose
        configuration is invalid gets the fallback, and ``check`` refuses its configuration."""
        if request.policy is not None:
            return request
        try:  # the system the mission flies: its link's vehicles, unless config says else
            cfg = build_config(
                {
                    "scenario": request.scenario,
                    **flight_defaults(request.link, request.scenario, request.config),
                    **request.config,
                },
                {"n_uavs": request.vehicle_count, "slots": request.slots},
            )
        except ConfigError:
            return request.model_copy(update={"policy": FALLBACK_POLICY})
        policy = best_shipped_policy(self.settings.policies_dir, cfg)
        return request.model_copy(update={"policy": policy})

    def check(self, request: MissionCreate) -> SystemConfig:
        """The SystemConfig the mission would fly; MissionRejected if it cannot. Launches
        nothing."""
        request = self.with_defaults(request)
        n = request.vehicle_count
        policy = find_policy(self.settings.policies_dir, request.policy)
        if policy is None:
            raise MissionRejected(
                [
                    _field_error(
                        "policy",
                        f"policy: unknown name {request.policy!r}; see GET /api/v1/policies",
                    )
                ]
            )
        if policy.n_uavs is not None and policy.n_uavs != n:
            raise MissionRejected(
                [
                    _field_error(
                        "vehicles",
                        f"vehicles: policy {policy.name!r} flies N = {policy.n_uavs} UAVs, got {n}",
                    )
                ]
            )
        stubbed = isinstance(request.vehicles, StubVehicles)
        if request.link == "kinematic" and not stubbed:
            raise MissionRejected(
                [
                    _field_error(
                        "vehicles",
                        "vehicles: link 'kinematic' flies in-process vehicles; give {'stub': N}",
                    )
                ]
            )
        try:  # the overrides alone first, so that their errors point into ``config``
            build_config(
                {"scenario": request.scenario, **request.config},
                {"n_uavs": n, "slots": request.slots},
            )
        except ConfigError as err:
            raise MissionRejected(config_errors(err, "config")) from None
        try:
            return request.to_spec([f"placeholder:{i}" for i in range(n)]).check()
        except ConfigError as err:
            raise MissionRejected(config_errors(err)) from None

    # launch
    def start(self, request: MissionCreate) -> MissionRow:
        """Check, record and launch a mission; MissionRejected (422) or MissionConflict (409)."""
        request = self.with_defaults(request)
        system_config = self.check(request).model_dump(mode="json")
        given = [] if isinstance(request.vehicles, StubVehicles) else list(request.vehicles)
        with self._lock:
            if self._stopping:
                raise MissionConflict("the service is shutting down")
            if len(self._live) >= self.settings.max_running_missions:
                raise MissionConflict(
                    f"{len(self._live)} missions are running, the limit is "
                    f"{self.settings.max_running_missions}; abort one or wait"
                )
            busy = {c: m.id for m in self._live.values() for c in m.connection_strings}
            if clash := [c for c in given if c in busy]:
                raise MissionConflict(f"vehicles: {clash[0]} is flying mission {busy[clash[0]]}")
            row = self.store.create_mission(request.public(), system_config)
            row, transitions, _ = self.store.detail(row.id)
            view = detail_fields(row, transitions, None)
            live = LiveMission(row.id, request, system_config, given, view)
            self._live[row.id] = live
            self.hub.open(row.id)
            live.thread = threading.Thread(
                target=self._fly, args=(live,), name=f"mission-{row.id}", daemon=True
            )
        self.metrics.missions_started.inc()
        self.metrics.missions_running.inc()
        live.thread.start()
        return row

    def _vehicles(self, live: LiveMission, stack: ExitStack) -> list[str]:
        request = live.request
        if not isinstance(request.vehicles, StubVehicles):
            return live.connection_strings
        n = request.vehicles.stub
        if request.link == "kinematic":
            return [f"kinematic:{i + 1}" for i in range(n)]
        live.swarm = stack.enter_context(
            StubSwarm(
                n,
                flavour="px4" if request.link == "mavsdk" else "ardupilot",
                speedup=request.time_scale,
                signing_key=request.signing_key,
                bs_geodetic=tuple(live.system_config["bs_geodetic"]),
            )
        )
        return list(live.swarm.connection_strings)

    def _fly(self, live: LiveMission) -> None:
        recorder = _Recorder(self, live)
        summary = vehicles = None
        try:
            with ExitStack() as stack:
                connections = self._vehicles(live, stack)
                self.store.set_connection_strings(live.id, connections)
                self.update_view(live, vehicles=list(connections))
                folder = mission_folder(self.settings.data_dir, live.id)  # its tlogs, its CSV
                runner = MissionRunner(
                    live.request.to_spec(connections), listener=recorder, log_dir=folder
                )
                with self._lock:
                    live.runner = runner
                    if live.abort_reason is not None:
                        runner.abort(live.abort_reason)
                summary = jsonable(runner.run())
                vehicles = jsonable(vehicle_reports(runner))
                write_files(folder, runner.records)
        except Exception as err:  # a mission's failure must never take the service down
            log.exception("mission %s failed", live.id)
            if live.last_state not in TERMINAL_STATES:
                recorder.on_state("failed", f"{type(err).__name__}: {err}")
        self._finish(live, summary, vehicles)

    def _finish(self, live: LiveMission, summary: dict | None, vehicles: list | None) -> None:
        """Record the end; a mission cut short by shutdown ends ``interrupted``, unless its
        vehicles all landed: then it is ``aborted``, and its reason says so."""
        with self._lock:
            if live.ended:
                return
            live.ended = True
        self.store.record_end(live.id, summary, vehicles)
        if live.final is not None:  # the summary first: a reader never sees an end without it
            self.store.record_state(live.id, *live.final)
        row = self.store.get(live.id)
        state, reason = row.state, row.reason
        landed = bool(summary and summary.get("all_vehicles_landed"))
        if self._stopping and state not in ("completed", "failed") and not landed:
            state, reason = "interrupted", INTERRUPTED_REASON
        elif state not in TERMINAL_STATES:
            state, reason = "failed", f"the runtime ended in state {state!r}"
        if state != row.state:
            self.store.record_state(live.id, state, reason)
        self._release(live, state, reason, summary)

    def _release(self, live: LiveMission, state: str, reason: str, summary: dict | None) -> None:
        with self._lock:
            self._live.pop(live.id, None)
        self.metrics.missions_running.dec()
        self.metrics.missions_finished.labels(state).inc()
        self.hub.close(live.id, json.dumps(state_message(live.id, state, reason, True, summary)))
        live.done.set()

    # control
    def abort(self, mission_id: int, reason: str) -> bool:
        """Command a live mission's vehicles to hold then return; False if it is not live."""
        with self._lock:
            live = self._live.get(mission_id)
            if live is None:
                return False
            if live.abort_reason is None:
                live.abort_reason = reason
            runner = live.runner
        if runner is not None:
            runner.abort(reason)
        return True

    def update_view(self, live: LiveMission, **fields: Any) -> None:
        """Keep a flying mission's in-memory view in step with what was just stored."""
        with self._lock:
            live.view = {**live.view, **fields}

    def live_mission(self, mission_id: int) -> LiveMission | None:
        """The flying mission ``mission_id``, else None (its ``view`` is replaced, never
        changed in place)."""
        with self._lock:
            return self._live.get(mission_id)

    def live_view(self, mission_id: int) -> dict[str, Any] | None:
        """MissionDetail's fields of a flying mission, from memory, with its vehicles as they
        are now (also while taking off and returning); None if it is not flying."""
        with self._lock:
            live = self._live.get(mission_id)
            if live is None:
                return None
            view, runner = live.view, live.runner
        if runner is not None and runner.links:
            view = {**view, "vehicle_states": jsonable(vehicle_reports(runner))}
        return view

    def running_count(self) -> int:
        with self._lock:
            return len(self._live)

    def close(self, timeout_s: float) -> None:
        """Abort every live mission (its vehicles return) and wait up to ``timeout_s`` for the
        vehicles to land; missions cut short end ``interrupted``, their stub vehicles stopped."""
        with self._lock:
            self._stopping = True
            lives = list(self._live.values())
        if lives:
            log.warning(
                "stopping: %d mission(s) aborted, waiting up to %.0f s for their vehicles to land",
                len(lives),
                timeout_s,
            )
        for live in lives:
            self.abort(live.id, SHUTDOWN_REASON)
        deadline = time.monotonic() + timeout_s
        for live in lives:
            live.done.wait(max(0.0, deadline - time.monotonic()))
        for live in lives:
            with self._lock:
                if live.ended:
                    continue
                live.ended = True
            reason = f"{INTERRUPTED_REASON}; its vehicles had not landed after {timeout_s:.0f} s"
            self.store.record_state(live.id, "interrupted", reason)
            if live.swarm is not None:
                live.swarm.close()
            self._release(live, "interrupted", reason, None)
