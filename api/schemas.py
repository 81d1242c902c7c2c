"""The API's request and response models (pydantic); their bounds are the validation rules."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, create_model, field_validator

from swarm_isac.mission.links.connection import CONNECTION_PATTERN, check_connection
from swarm_isac.mission.spec import MAX_TARGET_VEHICLES, MissionSpec, VehiclePhase
from swarm_isac.policies import FALLBACK_RULE

MAX_VEHICLES = 16

ConnectionString = Annotated[
    str,
    Field(
        max_length=300,
        json_schema_extra={"pattern": CONNECTION_PATTERN},  # checked by check_connection
        description="pymavlink form for links mavlink and mavsdk: udpin:HOST:PORT, "
        "udpout:HOST:PORT, tcp:HOST:PORT, or a serial device /dev/ttyX,BAUD",
        examples=["udpout:127.0.0.1:14550"],
    ),
    AfterValidator(check_connection),
]


class StubVehicles(BaseModel):
    """Launch this many built-in stub vehicles for the mission (closed when it ends)."""

    model_config = ConfigDict(extra="forbid")
    stub: int = Field(ge=1, le=MAX_VEHICLES, description="number of stub vehicles")


class _MissionCreateBase(BaseModel):
    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={
            "examples": [
                {"policy": "hover-zf", "vehicles": {"stub": 2}, "slots": 30, "time_scale": 20}
            ]
        },
    )

    @field_validator("vehicles", check_fields=False)
    @classmethod
    def _distinct(cls, value: StubVehicles | list[str]) -> StubVehicles | list[str]:
        if isinstance(value, list):
            if not 1 <= len(value) <= MAX_VEHICLES:
                raise ValueError(f"needs 1..{MAX_VEHICLES} connection strings, got {len(value)}")
            if len(set(value)) != len(value):
                raise ValueError("each connection string may appear only once")
        return value

    @property
    def vehicle_count(self) -> int:
        vehicles = self.vehicles
        return vehicles.stub if isinstance(vehicles, StubVehicles) else len(vehicles)

    def to_spec(self, connection_strings: list[str]) -> MissionSpec:
        """The runtime's MissionSpec flying these vehicles."""
        fields = {name: getattr(self, name) for name in MissionSpec.model_fields}
        return MissionSpec.model_validate({**fields, "vehicles": connection_strings})

    def public(self) -> dict[str, Any]:
        """The request as stored and shown: JSON-ready, the signing key left out."""
        return self.model_dump(mode="json", exclude={"signing_key"})


def _mission_create_fields() -> dict[str, Any]:
    """MissionSpec's fields, with ``vehicles`` as the API takes them and ``policy`` optional."""
    fields: dict[str, Any] = {}
    for name, info in MissionSpec.model_fields.items():
        fields[name] = (info.annotation, info)
    fields["policy"] = (
        str | None,
        Field(
            None,
            min_length=1,
            description="a baseline or trained policy (GET /api/v1/policies); left out or null: "
            "the shipped policy for N trained for the mission's own geometry (target start, BS, "
            "UAV starts) with the lowest mean trace(PCRB), evaluated flying the mission's "
            "vehicles (its link's autopilot response), among those with <= 1 % SINR "
            "violations that no baseline of that evaluation beats, else the best one trained "
            f"for a family of geometries (any-target), else {FALLBACK_RULE}",
        ),
    )
    fields["target_vehicles"] = (
        Annotated[
            list[ConnectionString],
            Field(max_length=MAX_TARGET_VEHICLES, json_schema_extra={"uniqueItems": True}),
        ],
        Field(
            default_factory=list,
            description=MissionSpec.model_fields["target_vehicles"].description,
        ),
    )
    fields["vehicles"] = (
        StubVehicles
        | Annotated[
            list[ConnectionString],
            Field(json_schema_extra={"minItems": 1, "maxItems": MAX_VEHICLES, "uniqueItems": True}),
        ],  # as _distinct
        Field(description=f"1..{MAX_VEHICLES} distinct connection strings, or {{'stub': N}}"),
    )
    return fields


MissionCreate = create_model(
    "MissionCreate",
    __base__=_MissionCreateBase,
    __doc__="A tracking mission to start: swarm_isac.mission.MissionSpec, whose ``vehicles`` may "
    "also be {'stub': N} (built-in stub vehicles, or in-process ones for link 'kinematic').",
    **_mission_create_fields(),
)


class AbortRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")
    reason: str = Field("aborted by operator", min_length=1, max_length=500)


class VehicleState(BaseModel):
    """One vehicle as its link reports it now (``mission.telemetry.vehicle_reports``)."""

    model_config = ConfigDict(extra="allow")
    id: str | int = Field(description="its index, from 0: the one numbering of every view")
    connection: str | None = None
    connected: bool = Field(description="heard within heartbeat_timeout_s")
    link_age_s: float | None = Field(None, description="wall s since it was last heard")
    armed: bool
    mode: str
    phase: VehiclePhase | None = Field(
        None,
        description="its part of the mission: preflight, arming, climbing, transit, tracking, "
        "returning, landing, landed; or disarmed (off the ground), left (in a mode the mission "
        "did not give it), lost (silent)",
    )
    position_enu_m: list[float | None] | None = Field(None, description="mission ENU, m")
    geodetic: list[float | None] | None = Field(
        None, description="[lat deg, lon deg, altitude m] on the datum of bs_geodetic (AMSL)"
    )
    height_m: float | None = Field(None, description="above where it stood before take-off, m")
    battery_pct: float | None = Field(None, description="remaining charge, % (null: unknown)")
    battery_v: float | None = Field(None, description="battery voltage, V (null: unknown)")
    lost: bool = Field(False, description="out of the mission, whatever the cause")
    left_mission: str | None = Field(
        None,
        description="why it is out of the mission: a silent heartbeat, or the mode its "
        "autopilot (a failsafe) or another operator put it in, with its STATUSTEXT; null "
        "while it flies the mission",
    )


class TargetRecord(BaseModel):
    """One target in one slot (SI units, SINRs linear)."""

    model_config = ConfigDict(extra="allow")
    truth: list[float | None] = Field(description="[x, y, z, vx, vy, vz], m, m/s")
    estimate: list[float | None] = Field(description="the tracker's estimate of it")
    truth_geodetic: list[float | None] = Field([], description="[lat deg, lon deg, altitude m]")
    estimate_geodetic: list[float | None] = Field([], description="[lat deg, lon deg, alt. m]")
    covariance: list[list[float | None]] = Field(description="the tracker's 6 x 6 covariance")
    pcrb_trace: float | None = Field(description="its trace(PCRB), m² + (m/s)²")
    sinr_bs_sensing: float | None = None
    sinr_uav_sensing: list[float | None] = []
    crb_fused: list[float | None] = []


class SlotRecord(BaseModel):
    """One slot of a mission (SI units; SINRs linear unless the name ends in _db)."""

    model_config = ConfigDict(extra="allow")
    slot: int
    time_s: float = Field(description="mission s since tracking began")
    pcrb_trace: float | None = Field(
        description="trace(PCRB), m² + (m/s)²: the bound on the squared position error plus "
        "the squared velocity error, summed over the targets (the largest with objective: max)"
    )
    sinr_comm: list[float | None] = []
    sinr_comm_db: list[float | None] = []
    sinr_bs_sensing: float | None = None
    uav_positions: list[list[float | None]] = Field(
        [], description="N x 3 ENU, m: where the vehicles reported themselves (the physics)"
    )
    uav_geodetic: list[list[float | None]] = Field(
        [], description="N x 3 [lat deg, lon deg, altitude m] of the same positions"
    )
    tracking_error_m: list[float | None] = Field(
        [], description="N: each vehicle's distance from the waypoint it was sent, m"
    )
    target_truth: list[float | None] = Field(
        [], description="the first target's [x, y, z, vx, vy, vz], m, m/s"
    )
    target_estimate: list[float | None] = Field([], description="the first target's estimate")
    targets: list[TargetRecord] = Field(
        [], description="every target (K of them): truth, estimate, covariance, trace(PCRB)"
    )
    beam_powers_w: list[float | None] = []
    safety_interventions: int = 0
    vehicles: list[VehicleState] = []


class Transition(BaseModel):
    at: datetime
    state: str
    reason: str


class MissionOut(BaseModel):
    id: int
    state: str
    reason: str
    slot: int = Field(description="last slot flown (0 before the first)")
    slots: int
    policy: str
    scenario: str = Field(description="the named preset the system configuration starts from")
    link: str
    vehicles: list[str] = Field(description="connection strings (stubs: once launched)")
    created_at: datetime
    updated_at: datetime
    request: dict[str, Any] = Field(
        description="the MissionCreate as accepted, without its signing key"
    )


class MissionDetail(MissionOut):
    system_config: dict[str, Any] = Field(description="the SystemConfig flown (its YAML keys)")
    latest: SlotRecord | None = Field(description="the last slot record: PCRB, SINRs, vehicles")
    vehicle_states: list[VehicleState] = Field(
        description="the vehicles now while the mission flies, else as in the last slot"
    )
    transitions: list[Transition]
    summary: dict[str, Any] | None = None


class MissionPage(BaseModel):
    items: list[MissionOut]
    total: int
    offset: int
    limit: int


class TelemetryPage(BaseModel):
    items: list[SlotRecord]
    next_after: int | None = Field(description="pass as ?after= for the next page; null: none")


class PolicyOut(BaseModel):
    name: str
    kind: Literal["baseline", "trained"]
    n_uavs: int | None = Field(description="the N the policy flies; null = any N")
    scenario: str | None = Field(None, description="the scenario it was made for; null = any")
    trained_geometry: dict[str, Any] | None = Field(
        None,
        description="where its training episodes started: scenario, target_family and "
        "intruder_family (the ranges of a family, or null), the fixed target start (null "
        "under a family), BS and UAV starts, and a one-line description; null for a baseline "
        "(made for any geometry)",
    )
    manifest: dict[str, Any] | None = None


class DefaultPolicyOut(BaseModel):
    policy: str = Field(description="what the mission flies when it names no policy")
    n_uavs: int = Field(description="its N")
    vehicle_response: str = Field(description="the vehicles it was judged flying")


class MetricOut(BaseModel):
    unit: str = Field(description="e.g. m² + (m/s)², m, ms, count, share")
    meaning: str = Field(description="one line: what the number measures")


class DashboardSettingsOut(BaseModel):
    """What the dashboard page needs from the service besides the missions."""

    map_tile_url: str | None = Field(
        description="the map's tile layer, a {z}/{x}/{y} template (SWARM_ISAC_MAP_TILE_URL); "
        "null: the map draws its lat/lon grid only"
    )
    metrics: dict[str, MetricOut] = Field(
        description="each summary key's unit and meaning (the report's table says the same)"
    )


class Health(BaseModel):
    status: Literal["ok"]
    running_missions: int
