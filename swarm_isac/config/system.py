"""Typed configuration of the ISAC system (the paper's table SystemParameters).

Values in dB or dBm live only here, at the edge, in fields whose names end in ``_db`` or
``_dbm``; the code reads SI values through the properties (W, linear gains, m, s).
Every *(option)* of ``SPEC.md`` is a field with the default that SPEC.md gives.
Named scenarios are presets shipped as ``swarm_isac/data/scenarios/NAME.yaml`` (``paper``:
the table, i.e. the defaults); ``build_config`` lays the preset under the given keys.
"""

from __future__ import annotations

import copy
import functools
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import yaml
from pydantic import AfterValidator, BaseModel, ConfigDict, Field, ValidationError, model_validator

from swarm_isac.config.family import IntruderFamily, TargetFamily
from swarm_isac.config.motion import (
    ConstantAcceleration,
    ImmConfig,
    TargetList,
    TargetMotion,
    TargetSpec,
)
from swarm_isac.config.rfs import GmPhdParams
from swarm_isac.config.zones import NoFlyZone, ZoneShape
from swarm_isac.vehicles.response import ResponseName, WaypointCommand, response_params

Vec3 = tuple[float, float, float]
Interval = tuple[float, float]  # (low, high)


class ConfigError(ValueError):
    """A configuration value is invalid; the message names the field and the allowed range."""


def db_to_linear(value_db: float) -> float:
    """Power ratio in dB -> linear (5 dB -> 3.1623)."""
    return 10.0 ** (value_db / 10.0)


def dbm_to_watt(value_dbm: float) -> float:
    """Power in dBm -> W (-80 dBm -> 1e-11 W)."""
    return 10.0 ** ((value_dbm - 30.0) / 10.0)


def linear_to_db(value: np.ndarray | float) -> np.ndarray | float:
    """Linear power ratio -> dB, with 0 mapped to -inf without a warning."""
    with np.errstate(divide="ignore"):
        return 10.0 * np.log10(value)


def default_uav_positions(n_uavs: int) -> list[Vec3]:
    """The paper's start layout generalised to N UAVs, shape (N, 3) in m.

    A line at x = 30 m, z = 70 m, 20 m apart along y and centred on y = 0, so N = 2 gives the
    paper's [30, 10, 70] and [30, -10, 70].
    """
    return [(30.0, 20.0 * ((n_uavs - 1) / 2.0 - n), 70.0) for n in range(n_uavs)]


# --- named scenarios: one YAML file of SystemConfig keys each, on top of the defaults ---

DEFAULT_SCENARIO = "paper"
TARGET_START_KEYS = frozenset({"target_start_position_m", "target_start_velocity_mps"})
# the single target's keys: the K = 1 form of ``targets``
SINGLE_TARGET_KEYS = TARGET_START_KEYS | {"target_acceleration_mps2", "target_motion"}
SCENARIOS_DIR = resources.files("swarm_isac") / "data" / "scenarios"
# where each surveillance interval may lie: range m, theta rad, varphi rad, radial velocity m/s
SURVEILLANCE_DOMAINS = {
    "surveillance_range_m": (0.0, np.inf),
    "surveillance_theta_rad": (0.0, np.pi),
    "surveillance_varphi_rad": (-np.pi, np.pi),
    "surveillance_radial_velocity_mps": (-np.inf, np.inf),
}


@functools.cache
def _scenario_files() -> dict[str, str]:
    files = (f for f in SCENARIOS_DIR.iterdir() if f.name.endswith(".yaml"))
    return {f.name.removesuffix(".yaml"): f.read_text() for f in files}


def scenario_names() -> list[str]:
    """The shipped scenarios (``swarm_isac/data/scenarios/NAME.yaml``), sorted."""
    return sorted(_scenario_files())


def _known_scenario(name: str) -> str:
    if name not in _scenario_files():
        raise ValueError(f"unknown name {name!r} (known: {', '.join(scenario_names())})")
    return name


ScenarioName = Annotated[
    str, AfterValidator(_known_scenario), Field(json_schema_extra={"enum": scenario_names()})
]


def load_scenario(name: str) -> dict[str, Any]:
    """The SystemConfig keys that scenario ``name`` sets; ConfigError if there is none."""
    try:
        _known_scenario(name)
    except (ValueError, TypeError) as err:
        raise ConfigError(f"scenario: {err}") from None
    return copy.deepcopy(yaml.safe_load(_scenario_files()[name]) or {})


class SystemConfig(BaseModel):
    """The system of the paper's Sections II-III (defaults: table SystemParameters)."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True, frozen=False)

    scenario: ScenarioName = Field(
        DEFAULT_SCENARIO, description="the named preset this configuration was built from"
    )

    # geometry and motion
    bs_position_m: Vec3 = (0.0, 0.0, 0.0)
    bs_geodetic: Vec3 = Field(
        (-35.363261, 149.165230, 584.0),
        description="where the BS (the mission frame's origin) is on the Earth: latitude deg, "
        "longitude deg, altitude m on the datum of the vehicles' GPS_GLOBAL_ORIGIN (AMSL for "
        "ArduPilot and PX4); default: ArduPilot SITL's home, CMAC",
    )
    n_uavs: int = Field(2, ge=1, le=64, description="number of UAVs N")
    uav_start_positions_m: list[Vec3] | None = Field(
        None, description="N start positions; null = default_uav_positions(N)"
    )
    max_speed_mps: float = Field(5.0, gt=0, description="Delta u_max per slot duration")
    min_separation_m: float = Field(5.0, ge=0, description="Delta d_min between any two UAVs")
    altitude_floor_m: float = Field(10.0, description="lowest altitude a UAV may be sent to")
    min_target_standoff_m: float = Field(
        0.0,
        ge=0,
        le=1000,
        description="closest a UAV may come to a target's predicted position, plus "
        "target_standoff_sigmas sigma of it (0: none, the paper's; missions default to 20 m)",
    )
    target_standoff_lookahead_s: float = Field(
        3.0, ge=0, le=60, description="the standoff is kept about where each target's "
        "predicted velocity takes it within this many s too, so that a UAV gives way in time"
    )  # fmt: skip
    target_standoff_sigmas: float = Field(
        3.0, ge=0, le=10, description="k: sigmas of the target's predicted position added to "
        "min_target_standoff_m"
    )  # fmt: skip
    no_fly_zones: list[NoFlyZone] = Field(
        default_factory=list,
        max_length=64,
        description="volumes no UAV enters (config.zones.NoFlyZone): vertical cylinders "
        "(centre_m, radius_m) or polygons (vertices_m), each from floor_m to ceiling_m, "
        "mission frame",
    )
    no_fly_margin_m: float = Field(
        0.0, ge=0, le=1000, description="how far the UAVs keep from every no-fly zone, on "
        "top of half a slot's largest step (zone_clearance_m)"
    )  # fmt: skip
    target_start_position_m: Vec3 = Field(
        (60.0, 0.0, 60.0), description="the target's start; not used while target_family is set"
    )
    target_start_velocity_mps: Vec3 = Field(
        (-1.0, 1.0, -1.0), description="the target's velocity; not used while target_family is set"
    )
    target_family: TargetFamily | None = Field(
        None, description="draw each episode's target start from this family; null = the fixed "
        "start above"
    )  # fmt: skip
    intruder_family: IntruderFamily | None = Field(
        None, description="draw each episode's intruders into the K target slots of "
        "``targets`` (births at the region's edge, straight across, gone when out; "
        "config.family); needs tracker gm-phd; null = the targets as listed"
    )  # fmt: skip
    target_acceleration_mps2: Vec3 = (0.02, -0.02, 0.02)
    target_motion: TargetMotion = Field(
        default_factory=ConstantAcceleration,
        description="the target's true motion (config.motion): constant_acceleration (the "
        "paper's), coordinated_turn, singer or waypoints",
    )
    targets: TargetList | None = Field(
        None,
        description="K targets, each its start and true motion (config.motion.TargetSpec); "
        "null = one target, the target_* keys above (the K = 1 form)",
    )
    objective: Literal["sum", "max", "gospa"] = Field(
        "sum",
        description="rho over K targets: the sum of their trace(PCRB), or the largest; gospa "
        "(tracker gm-phd): the trace(PCRB) of the targets a confirmed track holds plus GOSPA's "
        "missed and false parts, c^p / 2 per missed target and per false track (env.core)",
    )
    process_noise_intensity: float = Field(0.1, ge=0, description="sigma_zeta^2 in m^2/s^3")

    # array and radio
    mx: int = Field(8, ge=1, le=64, description="BS antennas along x")
    my: int = Field(8, ge=1, le=64, description="BS antennas along y")
    bandwidth_hz: float = Field(100e6, gt=0)
    power_w: float = Field(5.0, gt=0, description="BS transmit power P")
    gamma_min_db: float = Field(5.0, ge=-30, le=60, description="communication SINR threshold")
    beta0_comm_db: float = Field(-50.0, le=0, description="comm. gain at 1 m")
    beta0_sense_db: float = Field(-50.0, le=0, description="sensing gain at 1 m")
    rician_k: float = Field(10.0, ge=0, description="Rician K-factor (linear)")
    kappa_d: float = Field(1.0, gt=0)
    kappa_theta: float = Field(1e-6, gt=0)
    kappa_varphi: float = Field(1e-6, gt=0)
    kappa_v: float = Field(1e-6, gt=0)
    fusion_weights: list[float] | None = Field(
        None, description="CI weights [BS, u_1..u_N]; null = 1/(N+1) each"
    )
    noise_dbm: float = Field(-80.0, description="sigma_0^2, AWGN")
    bs_interference_dbm: float = Field(-70.0, description="sigma_ubs^2, BS residual")
    uav_interference_dbm: float = Field(-70.0, description="sigma_un^2, UAV residual")
    rcs_target: float = Field(0.9, gt=0, description="alpha_0")
    rcs_uav: float = Field(0.9, ge=0, description="alpha_1")

    # time
    slots: int = Field(100, ge=1, le=100000, description="episode length T in slots")
    slot_duration_s: float = Field(1.0, gt=0)
    vehicle_response: ResponseName = Field(
        "ideal",
        description="how the UAVs fly to their waypoints (swarm_isac.vehicles): ideal = at "
        "each waypoint at once (the paper's); arducopter = fitted to ArduCopter SITL; px4 = "
        "fitted to PX4 SITL (SIH). Missions default to their link's autopilot",
    )
    beam_position_error_m: Annotated[float, Field(ge=0, le=20)] | Literal["fit"] = Field(
        0.0,
        description="how far (RMS, 3-D, m; 0 to 20) a UAV may be at transmit time from "
        "where the model-based beams are steered: their zero-forcing nulls widen and their "
        "power control counts the expected leakage for it. 0 = plain zero forcing (the "
        "error the ArduCopter fit leaves costs it under 0.3 dB, docs/results.md); fit = the "
        "vehicle response's fitted error (fit_rms_m: 0.242 arducopter, 0.536 px4, 0 ideal)",
    )
    waypoint_command: WaypointCommand = Field(
        "position",
        description="how each slot's waypoints are sent (vehicles.response.command): "
        "position = the waypoints; lead = position targets placed so that the modelled "
        "vehicle ends the slot at its waypoint; feedforward = with the leg's velocity (a "
        "trial: not reproduced by the model). No effect on ideal vehicles",
    )

    # reward (eq. Reward)
    lambda_s: float = Field(1.0, ge=0)
    lambda_c: float = Field(5.0, ge=0)

    # SPEC.md options
    fading: bool = Field(True, description="draw Rician g ~ CN(0,1); false = LoS only (g = 0)")
    comm_count_target_leakage: bool = False
    crb_sinr_power: float = Field(2.0, gt=0, description="exponent of SINR in eq. SensingCRB")
    pcrb_evaluate_at: Literal["predicted", "true"] = "predicted"
    truth_process_noise: bool = False
    m0_scale: float = Field(1.0, gt=0, description="M_0 = m0_scale * I_6")
    initial_estimate_error: bool = Field(
        False, description="draw the initial estimate from N(zeta_0, M_0) instead of zeta_0"
    )
    ekf_iterations: int = Field(
        1,
        ge=1,
        le=50,
        description="1 = the paper's EKF; > 1 = iterated EKF (Gauss-Newton), for the IMM's "
        "models too",
    )
    reward_comm_db: bool = Field(True, description="comm. penalty in dB (false: linear)")
    tracker: Literal["ekf", "imm", "gm-phd"] = Field(
        "ekf", description="ekf: the paper's; imm: constant velocity + coordinated turn; "
        "gm-phd: the GM-PHD filter, told neither the targets nor the association (env.rfs)"
    )  # fmt: skip
    imm: ImmConfig = Field(default_factory=ImmConfig, description="the IMM, when tracker = imm")
    gmphd: GmPhdParams = Field(
        default_factory=GmPhdParams, description="the GM-PHD, when tracker = gm-phd; GOSPA's "
        "cut-off and exponent for every tracker"
    )  # fmt: skip
    pole_guard_sigmas: float = Field(
        3.0,
        ge=0,
        le=100,
        description="the trackers read the measurement as direction cosines (no pole) where "
        "the BS's zenith is within this many sigma of the predicted horizontal position "
        "(0 to 100; 0 = never: h's azimuth atan2(y, x) everywhere, the paper's EKF); "
        "elsewhere they are the paper's, bit for bit",
    )
    track_reinit: bool = Field(
        False,
        description="start a lost track again from the slot's measurement (swarm_isac."
        "tracking.tracker: NIS over 1000 three slots in a row, a non-finite state, or a "
        "position sigma wider than the range); false = the paper's tracker, never restarted",
    )

    # detection and clutter (swarm_isac.isac.detection; tracker gm-phd, env.rfs)
    detection: Literal["perfect", "swerling1"] = Field(
        "perfect", description="perfect: every echo detected (the paper's); swerling1: each "
        "sensor detects each target with P_D = p_fa^(1 / (1 + SINR)) (Swerling 1)"
    )  # fmt: skip
    p_fa: float = Field(1e-4, gt=0, lt=1, description="false-alarm probability P_FA, (0, 1)")
    detection_gain_db: float = Field(
        0.0, ge=0, le=60, description="the detector's integration gain, dB, [0, 60]: it "
        "decides on the sensing SINR times this (the echo samples it integrates in a slot); "
        "the CRBs stay the paper's"
    )  # fmt: skip
    clutter_rate: float = Field(
        0.0, ge=0, le=1000, description="mean number of false detections per sensor per slot "
        "(Poisson), uniform over the surveillance region; 0 to 1000"
    )  # fmt: skip
    surveillance_range_m: Interval = Field(
        (0.0, 300.0), description="the region's range d, m: every shipped scenario's targets "
        "(the any-target family reaches sqrt(250^2 + 150^2) = 291.5 m from the BS)"
    )  # fmt: skip
    surveillance_theta_rad: Interval = Field(
        (0.0, np.pi / 2), description="polar angle from the zenith, rad: the upper hemisphere "
        "the BS's upward-facing array looks into"
    )  # fmt: skip
    surveillance_varphi_rad: Interval = Field(
        (-np.pi, np.pi), description="azimuth atan2(y, x), rad: all round"
    )
    search_theta_rad: Interval | None = Field(
        None, description="the polar angles search-zf's raster covers, rad, within "
        "[0, pi/2]; null: surveillance_theta_rad"
    )  # fmt: skip
    search_dwell_slots: int = Field(
        2, ge=1, le=100, description="slots search-zf keeps a beam on each raster cell, 1 to 100"
    )
    search_ring_cells: int | None = Field(
        None, ge=1, le=256, description="search-zf's raster as this many cells evenly round "
        "the ring at the middle of search_theta_rad (the fence where intruders enter), 1 to "
        "256; null: the grid of the array's resolution, 2/M apart in direction cosines"
    )  # fmt: skip
    search_cue_weight: float | None = Field(
        None, gt=0, le=1, description="search-zf's confirmation dwells: an empty slot's beam "
        "goes to an unconfirmed GM-PHD component at least this heavy (the heaviest first) "
        "instead of its raster cell, (0, 1]; null: the raster only"
    )  # fmt: skip
    surveillance_radial_velocity_mps: Interval = Field(
        (-20.0, 20.0), description="radial velocity, m/s: a small UAS's top speed either way"
    )

    @model_validator(mode="after")
    def _check_layout(self) -> SystemConfig:
        motions = {spec.motion.model for spec in self.target_specs}
        if self.truth_process_noise and motions != {"constant_acceleration"}:
            other = sorted(motions - {"constant_acceleration"})[0]
            raise ValueError(
                "truth_process_noise: adds NCV noise to the paper's constant_acceleration "
                f"truth only, not to target_motion {other!r}"
            )
        if self.intruder_family is not None and self.target_family is not None:
            raise ValueError("intruder_family: draws its own target starts; set target_family=null")
        if self.targets is not None and self.target_family is not None:
            raise ValueError(
                "targets: a target_family draws one target per episode (set "
                "target_family=null to fly a list of targets)"
            )
        lat, lon, _ = self.bs_geodetic
        if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
            raise ValueError(
                f"bs_geodetic: latitude must be in [-90, 90] deg and longitude in "
                f"[-180, 180] deg, got ({lat}, {lon})"
            )
        if self.uav_start_positions_m is not None and len(self.uav_start_positions_m) != (
            self.n_uavs
        ):
            raise ValueError(
                f"uav_start_positions_m: needs n_uavs = {self.n_uavs} rows, "
                f"got {len(self.uav_start_positions_m)}"
            )
        if self.fusion_weights is not None:
            w = np.asarray(self.fusion_weights, dtype=float)
            if w.shape != (self.n_uavs + 1,) or np.any(w < 0) or not np.isclose(w.sum(), 1.0):
                raise ValueError(
                    f"fusion_weights: needs n_uavs + 1 = {self.n_uavs + 1} non-negative "
                    "weights summing to 1"
                )
        pos = self.uav_positions0
        if np.any(pos[:, 2] < self.altitude_floor_m):
            raise ValueError(
                f"uav_start_positions_m: every altitude must be >= altitude_floor_m = "
                f"{self.altitude_floor_m} m"
            )
        self._check_surveillance_region()
        self._check_tracker()
        if self.target_family is None and self.intruder_family is None:
            self._check_target_starts(pos)
        self._check_zone_starts(pos)
        if self.n_uavs > 1:
            dist = np.linalg.norm(pos[:, None] - pos[None], axis=-1)
            closest = dist[np.triu_indices(self.n_uavs, 1)].min()
            if closest < self.min_separation_m:
                raise ValueError(
                    f"uav_start_positions_m: two UAVs start {closest:.3g} m apart, the "
                    f"allowed range is >= min_separation_m = {self.min_separation_m} m"
                )
        return self

    def _check_target_starts(self, uav_starts: np.ndarray) -> None:
        """A fixed target starts at or above the altitude floor and outside every UAV start's
        standoff (a geometry that cannot be flown is refused, naming the field)."""
        field = "targets" if self.targets is not None else "target_start_position_m"
        for k, spec in enumerate(self.target_specs):
            where = f"{field}.{k}.start_position_m" if self.targets is not None else field
            start = np.asarray(spec.start_position_m, dtype=float)
            if start[2] < self.altitude_floor_m:
                raise ValueError(
                    f"{where}: the target starts at {start[2]:.4g} m, below altitude_floor_m "
                    f"(allowed range: >= {self.altitude_floor_m} m)"
                )
            gap = np.linalg.norm(uav_starts - start, axis=-1).min()
            if gap < self.min_target_standoff_m:
                raise ValueError(
                    f"{where}: the target starts {gap:.3g} m from a UAV start, inside "
                    f"min_target_standoff_m (allowed range: >= {self.min_target_standoff_m} m "
                    "from every UAV start)"
                )

    def _check_tracker(self) -> None:
        """Missed detections, clutter and targets that come and go need the GM-PHD; the
        GM-PHD is an EKF-linearised filter that is never restarted."""
        if self.tracker != "gm-phd":
            if self.objective == "gospa":
                raise ValueError(
                    f"objective: 'gospa' scores confirmed tracks and needs tracker = 'gm-phd' "
                    f"(tracker {self.tracker!r} has no tracks to miss); allowed: 'sum', 'max'"
                )
            if self.detection != "perfect" or self.clutter_rate > 0:
                raise ValueError(
                    f"tracker: {self.tracker!r} is told which echo is which target and cannot "
                    f"miss one; detection = {self.detection!r}, clutter_rate = "
                    f"{self.clutter_rate} need tracker = 'gm-phd' (or detection = 'perfect', "
                    "clutter_rate = 0)"
                )
            coming = [j for j, t in enumerate(self.target_specs) if not t.always_present]
            if self.intruder_family is not None or coming:
                what = "intruder_family" if self.intruder_family else f"targets[{coming[0]}]"
                raise ValueError(
                    f"{what}: targets that appear (appear_slot) or leave (leave_slot) need "
                    f"tracker = 'gm-phd' (tracker {self.tracker!r} is told every target)"
                )
            return
        if self.intruder_family is not None and self.targets is None:
            raise ValueError(
                "intruder_family: list the K target slots it fills in targets (their starts "
                "are drawn; see scenario 'intruders')"
            )
        for name, bad, allowed in (
            ("track_reinit", self.track_reinit, "false"),
            ("ekf_iterations", self.ekf_iterations != 1, "1"),
        ):
            if bad:
                raise ValueError(
                    f"{name}: tracker = 'gm-phd' needs {name} = {allowed} (its tracks are born "
                    "and deleted by the filter, its update is the EKF's single linearisation)"
                )
        if self.imm != ImmConfig():
            raise ValueError("imm: set for tracker = 'imm' only, not with tracker = 'gm-phd'")

    def _check_surveillance_region(self) -> None:
        """Each surveillance interval is low < high within its coordinate's domain."""
        for name, (floor, ceiling) in SURVEILLANCE_DOMAINS.items():
            lo, hi = getattr(self, name)
            if not (floor <= lo < hi <= ceiling and np.isfinite([lo, hi]).all()):
                raise ValueError(
                    f"{name}: needs finite low < high, both in [{floor:.6g}, {ceiling:.6g}], "
                    f"got [{lo}, {hi}]"
                )
        if self.search_theta_rad is not None:
            lo, hi = self.search_theta_rad
            if not 0.0 <= lo < hi <= np.pi / 2:
                raise ValueError(
                    f"search_theta_rad: needs 0 <= low < high <= pi/2 = {np.pi / 2:.6g}, got "
                    f"[{lo}, {hi}]"
                )

    def _check_zone_starts(self, uav_starts: np.ndarray) -> None:
        """Every UAV starts clear of every no-fly zone by zone_clearance_m."""
        for k, zone in enumerate(self.no_fly_zones):
            clearance = ZoneShape.of(zone).clearance_m(uav_starts)
            if (clearance < self.zone_clearance_m).any():
                n = int(np.argmin(clearance))
                raise ValueError(
                    f"{zone.label(k)}: UAV {n} starts {clearance[n]:.3g} m from it (allowed "
                    f"range: >= zone_clearance_m = {self.zone_clearance_m:.3g} m, "
                    "no_fly_margin_m plus half of max_speed_mps x slot_duration_s)"
                )

    # SI views
    @property
    def zone_clearance_m(self) -> float:
        """How far the UAVs keep from every no-fly zone: no_fly_margin_m plus half the
        largest step (a leg between two waypoints that clear it by that cannot cross it)."""
        return self.no_fly_margin_m + 0.5 * self.max_step_m

    @property
    def n_antennas(self) -> int:
        """M = Mx * My."""
        return self.mx * self.my

    @property
    def uav_positions0(self) -> np.ndarray:
        """Start positions, shape (N, 3), m."""
        rows = self.uav_start_positions_m or default_uav_positions(self.n_uavs)
        return np.asarray(rows, dtype=float)

    @property
    def beam_position_sigma_m(self) -> float:
        """The per-axis standard deviation, m, of a UAV's position about where its beams
        are steered (``beam_position_error_m`` or the response's fit, over sqrt 3)."""
        error = self.beam_position_error_m
        if error == "fit":
            error = response_params(self.vehicle_response).fit_rms_m
        return error / np.sqrt(3.0)

    @property
    def max_step_m(self) -> float:
        """Delta u_max as a displacement per slot, m."""
        return self.max_speed_mps * self.slot_duration_s

    @property
    def gamma_min(self) -> float:
        return db_to_linear(self.gamma_min_db)

    @property
    def beta0_comm(self) -> float:
        return db_to_linear(self.beta0_comm_db)

    @property
    def beta0_sense(self) -> float:
        return db_to_linear(self.beta0_sense_db)

    @property
    def noise_w(self) -> float:
        return dbm_to_watt(self.noise_dbm)

    @property
    def bs_interference_w(self) -> float:
        return dbm_to_watt(self.bs_interference_dbm)

    @property
    def uav_interference_w(self) -> float:
        return dbm_to_watt(self.uav_interference_dbm)

    @property
    def kappas(self) -> np.ndarray:
        """[kappa_d, kappa_theta, kappa_varphi, kappa_v], shape (4,)."""
        return np.array([self.kappa_d, self.kappa_theta, self.kappa_varphi, self.kappa_v])

    @property
    def weights(self) -> np.ndarray:
        """CI fusion weights [BS, u_1..u_N], shape (N+1,)."""
        if self.fusion_weights is None:
            return np.full(self.n_uavs + 1, 1.0 / (self.n_uavs + 1))
        return np.asarray(self.fusion_weights, dtype=float)

    @property
    def target_specs(self) -> list[TargetSpec]:
        """The K targets: ``targets``, or the one target of the target_* keys."""
        if self.targets is not None:
            return list(self.targets)
        return [
            TargetSpec(
                start_position_m=self.target_start_position_m,
                start_velocity_mps=self.target_start_velocity_mps,
                acceleration_mps2=self.target_acceleration_mps2,
                motion=self.target_motion,
            )
        ]

    @property
    def n_targets(self) -> int:
        """K, the number of targets."""
        return 1 if self.targets is None else len(self.targets)

    @property
    def n_beams(self) -> int:
        """N + K: the BS's beam matrix has the UAV beams, then one beam per target."""
        return self.n_uavs + self.n_targets

    @property
    def target_state0(self) -> np.ndarray:
        """zeta_0 of every target, [x, y, z, vx, vy, vz], shape (K, 6), m and m/s."""
        return np.array(
            [[*t.start_position_m, *t.start_velocity_mps] for t in self.target_specs], float
        )

    @property
    def target_acceleration0(self) -> np.ndarray:
        """constant_acceleration's acceleration of every target, shape (K, 3), m/s^2."""
        return np.array([t.acceleration_mps2 for t in self.target_specs], dtype=float)

    # YAML and overrides
    def to_yaml(self) -> str:
        """All keys, less the fixed target start when a family draws it instead and the
        single target's keys when ``targets`` lists them."""
        unused = TARGET_START_KEYS if self.target_family is not None else set()
        if self.targets is not None:
            unused = SINGLE_TARGET_KEYS
        return yaml.safe_dump(_plain(self.model_dump(exclude=unused)), sort_keys=False)

    def save(self, path: str | Path) -> None:
        Path(path).write_text(self.to_yaml())


def _plain(value: Any) -> Any:
    """Tuples -> lists so that YAML stays plain."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


def format_validation_error(err: ValidationError) -> str:
    """One line per problem: 'field: reason'."""
    lines = []
    for e in err.errors():
        loc = ".".join(str(p) for p in e["loc"])
        msg = e["msg"].removeprefix("Value error, ")
        if e["type"] == "extra_forbidden":
            msg = "unknown key"
        lines.append(f"{loc}: {msg}" if loc else msg)
    return "; ".join(lines)


def parse_override(item: str) -> tuple[str, Any]:
    """``key=value`` -> (key, YAML-parsed value); ``n_uavs=4``, ``bs_position_m=[0,0,5]``."""
    key, sep, raw = item.partition("=")
    if not sep or not key.strip():
        raise ConfigError(f"--set {item!r}: expected key=value")
    return key.strip(), yaml.safe_load(raw)


def build_config(
    data: dict[str, Any] | None = None, overrides: dict[str, Any] | None = None
) -> SystemConfig:
    """Validate the preset named by the ``scenario`` key (default paper), then a mapping, then
    overrides, into a SystemConfig, or raise ConfigError."""
    merged = {**(data or {}), **(overrides or {})}
    merged = {**load_scenario(merged.get("scenario", DEFAULT_SCENARIO)), **merged}
    # a target start given on a preset whose family draws it (a full dump such as a run's
    # config.yaml names target_family itself, and its unused start is no request)
    given = {*(overrides or {}), *({} if "target_family" in (data or {}) else data or {})}
    fixed = sorted(TARGET_START_KEYS & given)
    if fixed and merged.get("target_family") is not None:
        raise ConfigError(
            f"{fixed[0]}: scenario {merged.get('scenario')!r} draws the target's start per "
            "episode (target_family); fix one geometry on scenario 'paper', or set "
            "target_family=null"
        )
    single = sorted(SINGLE_TARGET_KEYS & given)
    if single and merged.get("targets") is not None:
        raise ConfigError(
            f"{single[0]}: this configuration lists its targets (targets), so set each "
            "one's start and motion there, or set targets=null for the single-target keys"
        )
    try:
        return SystemConfig.model_validate(merged)
    except ValidationError as err:
        raise ConfigError(format_validation_error(err)) from None


def parse_sets(sets: list[str] | None) -> dict[str, Any]:
    """``--set key=value`` items -> overrides; the scenario is chosen with --scenario."""
    overrides = dict(parse_override(s) for s in sets or [])
    if "scenario" in overrides:
        raise ConfigError("scenario: choose it with --scenario, not --set")
    return overrides


def read_config_file(path: str | Path | None) -> dict[str, Any]:
    """The mapping a YAML configuration file holds ({} for no file); ConfigError says why
    one cannot be read."""
    if path is None:
        return {}
    try:
        loaded = yaml.safe_load(Path(path).read_text())
    except OSError as err:
        raise ConfigError(f"config: cannot read {path}: {err.strerror}") from None
    except yaml.YAMLError as err:
        raise ConfigError(f"config: {path} is not valid YAML: {err}") from None
    if loaded is not None and not isinstance(loaded, dict):
        raise ConfigError(f"config: {path} must hold a mapping of keys to values")
    return loaded or {}


def load_config(
    path: str | Path | None = None, sets: list[str] | None = None, scenario: str | None = None
) -> SystemConfig:
    """Scenario preset, then the YAML file, then ``key=value`` overrides -> SystemConfig.

    scenario None: the file's ``scenario`` key, else paper. A file that names another scenario
    is refused (its values would silently replace the preset's).
    """
    data = read_config_file(path)
    if scenario is not None:
        if data.get("scenario", scenario) != scenario:
            raise ConfigError(
                f"scenario: {scenario!r} was asked for but {path} says {data['scenario']!r} "
                "(drop one of the two)"
            )
        data = {**data, "scenario": scenario}
    return build_config(data, parse_sets(sets))
