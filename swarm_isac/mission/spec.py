"""What a mission is: its specification, its states, and who listens to it.

Times: ``slot_period_s`` is the wall-clock slot period at ``time_scale`` 1 (the physics slot
stays ``SystemConfig.slot_duration_s``); at time scale X a slot lasts slot_period_s / X of
wall time. ``takeoff_timeout_s`` and ``return_timeout_s`` are mission time (divided by the
time scale too); left out (null) they follow each vehicle's speeds (its climb, landing and
return parameters, with margin). ``connect_timeout_s``, ``ready_timeout_s`` (how long to
wait for every vehicle's EKF origin, position estimate and pre-arm checks),
``command_timeout_s`` and ``heartbeat_timeout_s`` are wall-clock (radio links and a booting
autopilot do not speed up).
"""

from __future__ import annotations

import enum
import hashlib
from typing import Annotated, Any, Literal, Protocol

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from swarm_isac.config import (
    DEFAULT_SCENARIO,
    ConfigError,
    ScenarioName,
    SystemConfig,
    build_config,
    format_validation_error,
    load_scenario,
)
from swarm_isac.config.motion import TargetList
from swarm_isac.mission.links.forward import MAX_FORWARDS, ForwardTarget

Vec3 = tuple[float, float, float]
TargetVehicle = Annotated[str, Field(min_length=1, max_length=300)]
MAX_TARGET_VEHICLES = 16
# The vehicle response a link's vehicles fly by default (config.vehicle_response): the stub
# and SITL speak ArduCopter over mavlink, MAVSDK flies PX4; kinematic predicts ArduCopter.
LINK_RESPONSES = {"kinematic": "arducopter", "mavlink": "arducopter", "mavsdk": "px4"}
MISSION_STANDOFF_M = 20.0  # config.min_target_standoff_m of a mission unless it sets one
# and config.waypoint_command "lead": position targets placed so that the modelled vehicle
# ends each slot at its waypoint (measured on SITL: docs/results.md, "The flight gap")


def flight_defaults(
    link: str, scenario: str = DEFAULT_SCENARIO, config: dict[str, Any] | None = None
) -> dict[str, Any]:
    """The configuration keys a mission over ``link`` flies unless its ``config`` sets them:
    the link's autopilot response, lead targets, the 20 m standoff, and, for the trackers
    told their targets (ekf, imm: ``config``'s tracker, else ``scenario``'s), a lost track
    started again from the next measurement (said in the log and the slot record; the
    GM-PHD's tracks are born and deleted by the filter)."""
    tracker = (config or {}).get("tracker", load_scenario(scenario).get("tracker", "ekf"))
    return {
        "vehicle_response": LINK_RESPONSES[link],
        "min_target_standoff_m": MISSION_STANDOFF_M,
        "waypoint_command": "lead",
        **({"track_reinit": True} if tracker != "gm-phd" else {}),
    }


class MissionState(enum.StrEnum):
    """created -> preflight -> taking_off -> tracking -> returning -> completed; any phase may
    end in aborted (``abort`` or a lost vehicle with ``return_all``) or failed (an error)."""

    created = "created"
    preflight = "preflight"
    taking_off = "taking_off"
    tracking = "tracking"
    returning = "returning"
    completed = "completed"
    aborted = "aborted"
    failed = "failed"


class VehiclePhase(enum.StrEnum):
    """One vehicle's part of the mission, as its telemetry shows it (``telemetry.
    vehicle_phase``): preflight -> arming -> climbing -> transit -> tracking -> returning ->
    landing -> landed; or disarmed (disarmed off the ground), left (in a mode the mission did
    not give it: a failsafe or another operator), lost (silent)."""

    preflight = "preflight"
    arming = "arming"
    climbing = "climbing"
    transit = "transit"
    tracking = "tracking"
    returning = "returning"
    landing = "landing"
    landed = "landed"
    disarmed = "disarmed"
    left = "left"
    lost = "lost"


TERMINAL_STATES = frozenset({MissionState.completed, MissionState.aborted, MissionState.failed})


class MissionListener(Protocol):
    """Called from the mission's thread; must return quickly."""

    def on_state(self, state: MissionState, reason: str) -> None: ...

    def on_slot(self, record: dict) -> None: ...

    def on_vehicles(self, reports: list[dict]) -> None:
        """Every vehicle's report (``telemetry.vehicle_reports``), a few times a second while
        no slot is flown (preflight, take-off, return) and at each state change; optional."""


class MissionSpec(BaseModel):
    """One tracking mission.

    vehicles: one connection string per UAV, in the order of the configuration's UAVs:
    pymavlink form for ``mavlink`` and ``mavsdk`` (``udpout:127.0.0.1:14550``,
    ``udpin:0.0.0.0:14550``, ``tcp:127.0.0.1:5760``, a serial device ``/dev/ttyUSB0,57600``
    (mavsdk takes it as ``serial:///dev/ttyUSB0:57600``)); for ``kinematic`` any label per
    UAV, e.g. ``["kinematic"] * N``.
    scenario: the named preset of the system (``swarm_isac.config.scenario_names``).
    config: SystemConfig overrides on the scenario (its ``n_uavs`` is len(vehicles), its
    ``slots`` is ``slots``). targets: the targets to track, each its start and true motion
    (the configuration's ``targets``; null: the scenario's). signing_key: MAVLink 2 signing
    secret (64 hex digits = the 32-byte key, any other text is hashed with SHA-256); mavlink
    link only. forward:
    ``udpout:HOST:PORT`` endpoints that get a copy of the swarm's MAVLink and the targets as
    ADSB_VEHICLE (``links/forward.py``).
    """

    model_config = ConfigDict(extra="forbid")

    policy: str = Field(min_length=1)
    scenario: ScenarioName = Field(
        DEFAULT_SCENARIO, description="the named preset the system configuration starts from"
    )
    vehicles: list[str] = Field(min_length=1, max_length=64)
    link: Literal["kinematic", "mavlink", "mavsdk"] = "mavlink"
    slots: int = Field(100, ge=1, le=100000)
    slot_period_s: float = Field(1.0, gt=0, le=3600)
    time_scale: float = Field(1.0, gt=0, le=100000)
    config: dict[str, Any] = Field(default_factory=dict)
    targets: TargetList | None = Field(
        None,
        description="the targets to track, each {start_position_m, start_velocity_mps, "
        "acceleration_mps2, motion}; null: the scenario's target(s)",
    )
    heartbeat_timeout_s: float = Field(3.0, gt=0, le=600)
    on_vehicle_lost: Literal["continue", "return_all"] = "continue"
    takeoff_altitude_m: float | None = Field(
        None, gt=0, description="climb height before positioning; null = each start altitude"
    )
    geofence_min_m: Vec3 = (-1000.0, -1000.0, 0.0)
    geofence_max_m: Vec3 = (1000.0, 1000.0, 300.0)
    telemetry_rate_hz: float = Field(10.0, gt=0, le=200)
    position_tolerance_m: float = Field(0.5, gt=0, le=50)
    connect_timeout_s: float = Field(10.0, gt=0, le=600)
    command_timeout_s: float = Field(3.0, gt=0, le=600)
    ready_timeout_s: float = Field(
        60.0, gt=0, le=3600, description="wall s to wait for every vehicle to be ready to fly"
    )
    takeoff_timeout_s: float | None = Field(
        None, gt=0, le=36000, description="mission s for the climb and for the flight to the "
        "start positions; null: from the vehicles' speeds and the distances"
    )  # fmt: skip
    return_timeout_s: float | None = Field(
        None, gt=0, le=36000, description="mission s for the return and landing; null: from "
        "the vehicles' speeds, heights and distances from home"
    )  # fmt: skip
    seed: int = 0
    plan_ahead: bool = Field(
        True,
        description="plan each slot's commands before the slot's end, from the vehicles' "
        "states predicted to it by the response model (and the target vehicles' at constant "
        "velocity), so that they go out at the slot boundary instead of after the planning "
        "time, during which the vehicles would hold; the slot itself is then played on the "
        "positions reported at its end, as always. false: plan after the slot's end. The "
        "kinematic link always plans after (its vehicles do not move while it plans)",
    )
    target_vehicles: list[TargetVehicle] = Field(
        default_factory=list,
        max_length=MAX_TARGET_VEHICLES,
        json_schema_extra={"uniqueItems": True},
        description="MAVLink vehicles (pymavlink connection strings) that are the targets: "
        "each one's GLOBAL_POSITION_INT is a target's true state, instead of the "
        "configuration's motion model; only listened to, never commanded. Trackers ekf and "
        "imm take one, for a one-target mission, and are told where it starts; gm-phd takes "
        "up to its K target slots and is told nothing: it finds them",
    )
    signing_key: str | None = Field(None, min_length=1)
    forward: list[ForwardTarget] = Field(
        default_factory=list,
        max_length=MAX_FORWARDS,
        json_schema_extra={"uniqueItems": True},
        description="udpout:HOST:PORT endpoints (QGroundControl, MAVProxy) that receive a copy "
        "of every vehicle's MAVLink during the mission, and each tracked target's estimate as "
        "ADSB_VEHICLE (TGT1, ...) for their maps (watch-only; links mavlink and mavsdk)",
    )

    @classmethod
    def parse(cls, data: dict[str, Any]) -> MissionSpec:
        """Validate a mapping, raising ConfigError with one 'field: reason' per problem."""
        try:
            return cls.model_validate(data)
        except ValidationError as err:
            raise ConfigError(format_validation_error(err)) from None

    def system_config(self) -> SystemConfig:
        """The SystemConfig this mission flies; ConfigError names any bad field."""
        n = len(self.vehicles)
        given = self.config.get("n_uavs")
        if given is not None and given != n:
            raise ConfigError(f"vehicles: {n} given but config.n_uavs = {given}; they must agree")
        named = self.config.get("scenario", self.scenario)
        if named != self.scenario:
            raise ConfigError(
                f"config.scenario: {named!r} differs from scenario {self.scenario!r} (give it "
                "once, as scenario)"
            )
        fixed: dict[str, Any] = {"n_uavs": n, "slots": self.slots, "scenario": named}
        flight = flight_defaults(self.link, named, self.config)
        if self.targets is not None:
            if "targets" in self.config:
                raise ConfigError("config.targets: give the targets once, as targets")
            fixed["targets"] = [t.model_dump() for t in self.targets]
        try:
            return build_config({**flight, **self.config}, fixed)
        except ConfigError as err:  # a problem of a config key is the request's config.KEY
            raise ConfigError(
                "; ".join(
                    f"config.{part}"
                    if part.split(":")[0].split(".")[0] in self.config
                    or part.split(":")[0] in flight
                    else part
                    for part in str(err).split("; ")
                )
            ) from None

    def check(self) -> SystemConfig:
        """Everything checkable before launch; returns the SystemConfig or raises ConfigError."""
        cfg = self.system_config()
        if self.link != "kinematic" and len(set(self.vehicles)) < len(self.vehicles):
            dup = next(v for v in self.vehicles if self.vehicles.count(v) > 1)
            raise ConfigError(f"vehicles: {dup!r} is given twice; one connection per vehicle")
        lo, hi = np.asarray(self.geofence_min_m), np.asarray(self.geofence_max_m)
        if np.any(lo >= hi):
            raise ConfigError("geofence_min_m: must be below geofence_max_m on every axis")
        if hi[2] <= cfg.altitude_floor_m:
            raise ConfigError(
                f"geofence_max_m: its height must exceed altitude_floor_m = "
                f"{cfg.altitude_floor_m} m"
            )
        starts = cfg.uav_positions0
        if np.any(starts < lo) or np.any(starts > hi):
            raise ConfigError(
                "config.uav_start_positions_m: every start position must lie inside the "
                f"geofence {_point(lo)} .. {_point(hi)} m"
            )
        for k, target in enumerate(cfg.target_specs if cfg.target_family is None else []):
            start = np.asarray(target.start_position_m)
            if np.any(start < lo) or np.any(start > hi):
                where = (
                    f"targets.{k}.start_position_m" if cfg.targets is not None
                    else "config.target_start_position_m"
                )  # fmt: skip
                raise ConfigError(
                    f"{where}: the target must start inside the geofence "
                    f"{_point(lo)} .. {_point(hi)} m, got {_point(start)}"
                )
        if self.takeoff_altitude_m is not None and not (
            cfg.altitude_floor_m <= self.takeoff_altitude_m <= hi[2]
        ):
            raise ConfigError(
                f"takeoff_altitude_m: allowed range is {cfg.altitude_floor_m} .. {hi[2]} m"
            )
        if self.signing_key is not None and self.link != "mavlink":
            raise ConfigError("signing_key: MAVLink signing is supported by link 'mavlink' only")
        self._check_target_vehicles(cfg)
        self._check_forward()
        return cfg

    def _check_target_vehicles(self, cfg: SystemConfig) -> None:
        given = self.target_vehicles
        if not given:
            return
        if len(set(given)) < len(given):
            dup = next(v for v in given if given.count(v) > 1)
            raise ConfigError(f"target_vehicles: {dup!r} is given twice; one per target")
        if mine := [v for v in given if v in self.vehicles]:
            raise ConfigError(
                f"target_vehicles: {mine[0]!r} is one of the vehicles; a target must be "
                "another vehicle"
            )
        if cfg.tracker != "gm-phd" and (len(given) > 1 or cfg.n_targets > 1):
            raise ConfigError(
                f"target_vehicles: tracker {cfg.tracker!r} is told where its target starts: "
                f"one target vehicle for a one-target mission (this one has {cfg.n_targets} "
                f"targets, {len(given)} vehicles); tracker gm-phd finds several"
            )
        if len(given) > cfg.n_targets:
            raise ConfigError(
                f"target_vehicles: at most K = {cfg.n_targets} (the target slots of tracker "
                f"gm-phd), got {len(given)}"
            )

    def _check_forward(self) -> None:
        if not self.forward:
            return
        if self.link == "kinematic":
            raise ConfigError("forward: link 'kinematic' has no MAVLink traffic to forward")
        if self.link == "mavsdk" and any("://" in v for v in self.vehicles):
            raise ConfigError(
                "forward: give the mavsdk vehicles in pymavlink form (udpout:HOST:PORT, ...); "
                "the bytes of a MAVSDK URL stay inside MAVSDK"
            )
        if clash := set(self.forward) & set(self.vehicles):
            raise ConfigError(f"forward: {sorted(clash)[0]} is also a vehicle")
        if len(set(self.forward)) < len(self.forward):
            raise ConfigError("forward: each target may appear only once")

    @property
    def slot_wall_s(self) -> float:
        """Wall-clock seconds per slot."""
        return self.slot_period_s / self.time_scale

    def signing_secret(self) -> bytes | None:
        """The 32-byte signing key, or None."""
        return signing_secret(self.signing_key)


def signing_secret(key: str | None) -> bytes | None:
    """64 hex digits -> those 32 bytes; any other text -> SHA-256 of it; None -> None."""
    if key is None:
        return None
    try:
        raw = bytes.fromhex(key)
    except ValueError:
        raw = b""
    return raw if len(raw) == 32 else hashlib.sha256(key.encode()).digest()


def _point(p: np.ndarray) -> str:
    """(x, y, z) as an operator reads it: "(-1000, -1000, 0)", not numpy's reprs."""
    return "(" + ", ".join(f"{float(v):g}" for v in p) + ")"
