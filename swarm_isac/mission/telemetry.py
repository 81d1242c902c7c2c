"""Mission telemetry: the per-slot record, the summary, and the per-slot CSV.

Records are JSON-ready (lists and floats; a non-finite number becomes None). SINRs are
linear, with a dB copy for display; positions in the mission ENU frame, m; ``time_s`` is
mission-clock seconds since tracking began (wall-clock seconds times the time scale).

Each slot record lists every target under ``targets`` (truth, the tracker's estimate and its
6 x 6 covariance, trace(PCRB), sensing SINRs, fused CRB); the single-target keys
(``target_truth``, ``target_estimate``, ``sinr_bs_sensing``, ``sinr_uav_sensing``,
``crb_fused``) are the first target's, so that a K = 1 record reads as it always did.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Protocol, TextIO

import numpy as np

from swarm_isac.config import SystemConfig, linear_to_db
from swarm_isac.config.zones import closest_zone_m
from swarm_isac.env import SlotResult
from swarm_isac.env.core import target_columns
from swarm_isac.mission.frames import VehicleFrame, mission_to_geodetic
from swarm_isac.mission.links import VehicleLink
from swarm_isac.mission.links.base import VehicleState
from swarm_isac.mission.spec import MissionSpec, MissionState, VehiclePhase

GEODETIC_COLUMNS = ("lat_deg", "lon_deg", "alt_m")  # CSV names of a geodetic position
LANDED_HEIGHT_M = 1.0  # a disarmed vehicle this close to its take-off height has landed
OVER_HOME_M = 2.0  # a returning vehicle this close to home, horizontally, is landing
LANDING_MODES = frozenset({"LAND", "AUTO.LAND", "LAND_MODE"})  # ArduCopter, PX4 (MAVSDK name)


class MissionView(Protocol):
    """What telemetry reads of a running mission (``mission.runner.MissionRunner`` is one),
    so that this module need not import the runner."""

    spec: MissionSpec
    cfg: SystemConfig
    links: Sequence[VehicleLink]
    frames: Sequence[VehicleFrame]
    positions_m: np.ndarray
    homes_m: np.ndarray | None
    phases: list[VehiclePhase]
    lost: list[int]
    departures: list[dict]
    records: list[dict]
    latencies_s: list[float]
    plan_wall_s: list[float]
    interventions: int
    missed_slots: int
    takeoff_retries: list[int]
    vehicles_landed: bool | None

    @property
    def state(self) -> MissionState: ...

    @property
    def plans_ahead(self) -> bool: ...

    @property
    def reason(self) -> str: ...


def _num(x: float) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def _nums(values: np.ndarray) -> list:
    """Nested lists of finite floats (None for inf/nan)."""
    arr = np.asarray(values, dtype=float)
    if arr.ndim == 0:
        return _num(arr)
    return [_nums(v) for v in arr]


def vehicle_phase(
    commanded: VehiclePhase,
    st: VehicleState,
    departure: str | None,
    height_m: float | None,
    from_home_m: float | None,
) -> VehiclePhase:
    """What vehicle is doing now, from the phase the mission put it in (``commanded``) and
    its telemetry: lost (silent; ``departure`` is its departure's cause: silent, mode,
    disarmed), landed (disarmed after arming, within ``LANDED_HEIGHT_M`` of its take-off
    height; ``height_m`` above it, None before it is known), disarmed (disarmed elsewhere),
    left (flying in a mode the mission did not give it), landing (returning, in a landing mode
    or within ``OVER_HOME_M`` horizontally of home: ``from_home_m``), else ``commanded``."""
    if departure == "silent":
        return VehiclePhase.lost
    armed_before = commanded not in (VehiclePhase.preflight, VehiclePhase.arming)
    if not st.armed and (armed_before or departure is not None):
        on_ground = height_m is not None and abs(height_m) <= LANDED_HEIGHT_M
        return VehiclePhase.landed if on_ground else VehiclePhase.disarmed
    if departure is not None:
        return VehiclePhase.left
    if commanded == VehiclePhase.returning and (
        st.mode in LANDING_MODES or (from_home_m is not None and from_home_m <= OVER_HOME_M)
    ):
        return VehiclePhase.landing
    return commanded


def vehicle_reports(runner: MissionView) -> list[dict]:
    """One dict per vehicle, as its link reports it now: id (its index, the one numbering of
    every message, column and plot), connection, connected (heard within
    heartbeat_timeout_s), link_age_s (wall s since it was last heard; None: never), armed,
    mode, phase (``vehicle_phase``), position_enu_m (3,) mission m, geodetic [lat deg, lon deg,
    altitude m AMSL], height_m (above where it stood before take-off; None before that is
    known), battery_pct (%) and battery_v (V) (None: not reported), lost (out of the mission,
    whatever the cause), left_mission (why; None while in it)."""
    out, cfg = [], runner.cfg
    why = {d["vehicle"]: d["reason"] for d in runner.departures}
    cause = {d["vehicle"]: d["cause"] for d in runner.departures}
    for i, link in enumerate(runner.links):
        st = link.state()
        here = runner.positions_m[i]
        if st.position_ned_m is not None and i < len(runner.frames):
            here = runner.frames[i].ned_to_mission(st.position_ned_m)
        home = None if runner.homes_m is None else runner.homes_m[i]
        height = None if home is None else float(here[2] - home[2])
        from_home = None if home is None else float(np.linalg.norm(here[:2] - home[:2]))
        phase = vehicle_phase(runner.phases[i], st, cause.get(i), height, from_home)
        age = st.heartbeat_age_s()
        out.append(
            {
                "id": i,
                "connection": link.connection,
                "connected": age <= runner.spec.heartbeat_timeout_s,
                "link_age_s": _num(age),
                "armed": st.armed,
                "mode": st.mode,
                "phase": phase.value,
                "position_enu_m": _nums(here),
                "geodetic": _nums(mission_to_geodetic(here, cfg.bs_geodetic, cfg.bs_position_m)),
                "height_m": height,
                "battery_pct": st.battery_pct,
                "battery_v": st.battery_v,
                "lost": i in runner.lost,
                "left_mission": why.get(i),
            }
        )
    return out


def all_landed(reports: list[dict]) -> bool:
    """Whether every vehicle of ``vehicle_reports`` is ``landed``."""
    return bool(reports) and all(r["phase"] == VehiclePhase.landed for r in reports)


def slot_record(
    runner: MissionView,
    res: SlotResult,
    interventions: int,
    time_s: float,
    tracking_error_m: np.ndarray,
) -> dict:
    """The telemetry of one tracking slot (the ``MissionListener.on_slot`` payload);
    ``tracking_error_m`` (N,): each vehicle's distance, m, from the waypoint it was sent.
    Geodetic positions (``uav_geodetic`` (N, 3), each target's ``truth_geodetic`` and
    ``estimate_geodetic`` (3,)) are [lat deg, lon deg, altitude m] from the mission's
    ``bs_geodetic`` (``frames.mission_to_geodetic``). ``track_reinitialised`` (K,) bool per
    target (and each target's own): its track was found lost this slot and started again
    from the slot's measurement (``track_reinit``, ``tracking.tracker``). ``in_air`` and
    ``tracked`` per target: in the air this slot (``appear_slot``, ``leave_slot``, the
    intruders), and an estimate within GOSPA's cut-off of it; ``gospa_m`` (alpha 2, the
    ``gmphd`` cut-off and p), its ``gospa_localisation``, ``gospa_missed`` and
    ``gospa_false`` parts (m^p), ``false_tracks`` and ``label_switches`` (the targets whose
    GOSPA-assigned track label changed this slot; ``env.rfs.TrackMetrics``). With tracker
    gm-phd, ``tracks`` lists the confirmed tracks (``track_list``) and each target slot
    names the ``track_label`` it holds and that track's ``existence`` (None: no track; for
    ekf/imm ``tracks`` is None)."""
    links, cfg, tracks = res.links, runner.cfg, res.tracks

    def geodetic(points_m: np.ndarray) -> list:
        return _nums(mission_to_geodetic(points_m, cfg.bs_geodetic, cfg.bs_position_m))

    confirmed = None if res.confirmed is None else track_list(res, geodetic)
    held = {t["target_slot"]: t for t in confirmed or [] if t["target_slot"] is not None}

    targets = [
        {
            "truth": _nums(res.truth[0, k]),
            "estimate": _nums(res.estimate[0, k]),
            "truth_geodetic": geodetic(res.truth[0, k, :3]),
            "estimate_geodetic": geodetic(res.estimate[0, k, :3]),
            "covariance": _nums(res.covariance[0, k]),
            "pcrb_trace": _num(res.target_pcrb_trace[0, k]),
            "sinr_bs_sensing": _num(links.sinr_bs_sensing[0, k]),
            "sinr_uav_sensing": _nums(links.sinr_uav_sensing[0, k]),
            "crb_fused": _nums(links.crb_fused[0, k]),
            "track_reinitialised": bool(res.track_reinitialised[0, k]),
            "in_air": bool(tracks.present[0, k]),
            "tracked": bool(tracks.tracked[0, k]),
            "track_label": held[k]["label"] if k in held else None,
            "existence": held[k]["existence"] if k in held else None,
        }
        for k in range(res.truth.shape[1])
    ]
    first = targets[0]
    return {
        "slot": int(res.slot),
        "time_s": float(time_s),
        "pcrb_trace": _num(res.pcrb_trace[0]),
        "reward": _num(res.reward[0]),
        "sinr_comm": _nums(links.sinr_comm[0]),
        "sinr_comm_db": _nums(linear_to_db(links.sinr_comm[0])),
        "sinr_uav_sensing": first["sinr_uav_sensing"],
        "sinr_bs_sensing": first["sinr_bs_sensing"],
        "crb_fused": first["crb_fused"],
        "uav_positions": _nums(res.uav_positions[0]),
        "uav_geodetic": geodetic(res.uav_positions[0]),
        "tracking_error_m": _nums(tracking_error_m),
        "target_truth": first["truth"],
        "target_estimate": first["estimate"],
        "targets": targets,
        "track_reinitialised": [t["track_reinitialised"] for t in targets],
        "beam_powers_w": _nums(np.sum(np.abs(res.beams[0]) ** 2, axis=0)),
        "violations": int(res.violations[0].sum()),
        "safety_interventions": int(interventions),
        "gospa_m": _num(tracks.gospa[0]),
        "gospa_localisation": _num(tracks.localisation[0]),
        "gospa_missed": _num(tracks.missed[0]),
        "gospa_false": _num(tracks.false[0]),
        "false_tracks": int(tracks.false_tracks[0]),
        "label_switches": int(tracks.label_switches[0]),
        "tracks": confirmed,
        "vehicles": vehicle_reports(runner),
    }


def track_list(res: SlotResult, geodetic) -> list[dict]:
    """Environment 0's confirmed tracks (tracker gm-phd), in label order: each one's
    ``label``, ``state`` (6,) mission ENU m and m/s, ``geodetic`` [lat deg, lon deg, alt m]
    (``geodetic``: (3,) m -> that), ``existence`` (its label's PHD weight, at most 1 after a
    merge: read as the probability that the track is a target; capped at 1) and
    ``target_slot``, the target slot that holds it (None: more tracks than slots)."""
    tracks, slots = res.confirmed[0], res.track_labels[0].tolist()
    order = np.argsort(tracks.labels, kind="stable")
    return [
        {
            "label": int(tracks.labels[i]),
            "state": _nums(tracks.means[i]),
            "geodetic": geodetic(tracks.means[i, :3]),
            "existence": _num(min(float(tracks.weights[i]), 1.0)),
            "target_slot": slots.index(tracks.labels[i]) if tracks.labels[i] in slots else None,
        }
        for i in order
    ]


def summarise_mission(runner: MissionView) -> dict:
    """state, reason, slots_flown, mean_pcrb_trace (None before any slot), violation_rate
    (share of UAV-slots with comm. SINR under gamma_min), safety_interventions,
    lost_vehicles (indices of those out of the mission, whatever the cause), out_of_mission
    (each one's departure: vehicle, connection, cause silent / mode / disarmed, mode, armed,
    status_texts, slot, phase, reason), missed_slots, takeoff_retries (per vehicle: refused
    take-offs tried again, routine for ArduCopter just after arming), tracking_error_m mean
    and p95 (distance of each vehicle from the waypoint it was sent, at the slot's end, m),
    slot latency p50/p99 in ms (from a slot's end to the next slot's setpoints out), with
    plan_ahead the plan_ms p50/p99 (the planning made before each slot's end) and
    plan_ahead_error_m_rms (how far, RMS, the vehicles ended their slots from where those
    plans had them: the response model run from the latest telemetry); n_targets,
    and with K > 1 targets per_target_mean_pcrb_trace
    (K,); all_vehicles_landed (after the return, whether every vehicle landed and disarmed;
    None when none had been told to arm); the vehicle_response the mission predicted its
    vehicles with, its min_target_standoff_m, the geofence it kept (geofence_min_m,
    geofence_max_m: corners (3,) m) and the closest_target_approach_m (any UAV to any
    target's truth, at the slots' ends), and closest_no_fly_zone_m (the least clearance of any
    UAV from any no-fly zone, at the slots' ends; None without zones);
    track_reinitialisations (how many times a lost track was started again from a
    measurement, over the slots and targets; 0 unless ``track_reinit``); mean_gospa and its
    parts' means (``slot_record``), false_tracks_per_slot, label_switches (their sum) and the
    gospa_cutoff_m (None before any slot)."""
    records, cfg = runner.records, runner.cfg
    missed = np.array([r["tracking_error_m"] for r in records], dtype=float).ravel()
    missed = missed[np.isfinite(missed)]
    rho = [r["pcrb_trace"] for r in records if r["pcrb_trace"] is not None]
    sinr = np.array([r["sinr_comm"] for r in records], dtype=float)
    lat_ms = 1e3 * np.asarray(runner.latencies_s)
    plan_ms = 1e3 * np.asarray(runner.plan_wall_s)
    ahead_m = np.asarray(runner.ahead_errors_m)
    per_target = {}
    if cfg.n_targets > 1 and records:
        traces = np.array([[t["pcrb_trace"] for t in r["targets"]] for r in records], float)
        per_target = {"per_target_mean_pcrb_trace": _nums(np.nanmean(traces, axis=0))}
    return {
        "state": runner.state.value,
        "reason": runner.reason,
        "policy": runner.spec.policy,
        "scenario": cfg.scenario,
        "link": runner.spec.link,
        "n_vehicles": len(runner.spec.vehicles),
        "seed": runner.spec.seed,
        "m0_scale": cfg.m0_scale,
        "slots_flown": len(records),
        "n_targets": cfg.n_targets,
        "vehicle_response": cfg.vehicle_response,
        "min_target_standoff_m": cfg.min_target_standoff_m,
        "geofence_min_m": list(runner.spec.geofence_min_m),
        "geofence_max_m": list(runner.spec.geofence_max_m),
        "closest_target_approach_m": closest_approach_m(records),
        "closest_no_fly_zone_m": closest_zone_m(
            cfg.no_fly_zones, [r["uav_positions"] for r in records] or np.zeros((0, 3))
        ),
        "mean_pcrb_trace": float(np.mean(rho)) if rho else None,
        **per_target,
        "violation_rate": float(np.mean(sinr < cfg.gamma_min)) if sinr.size else None,
        "safety_interventions": int(runner.interventions),
        "lost_vehicles": sorted(runner.lost),
        "out_of_mission": [dict(d) for d in runner.departures],
        "missed_slots": int(runner.missed_slots),
        "takeoff_retries": [int(n) for n in runner.takeoff_retries],
        "track_reinitialisations": sum(sum(r["track_reinitialised"]) for r in records),
        "all_vehicles_landed": runner.vehicles_landed,
        "tracking_error_m_mean": float(missed.mean()) if missed.size else None,
        "tracking_error_m_p95": float(np.percentile(missed, 95)) if missed.size else None,
        "slot_latency_ms_p50": float(np.percentile(lat_ms, 50)) if lat_ms.size else None,
        "slot_latency_ms_p99": float(np.percentile(lat_ms, 99)) if lat_ms.size else None,
        "plan_ahead": runner.plans_ahead,
        "plan_ms_p50": float(np.percentile(plan_ms, 50)) if plan_ms.size else None,
        "plan_ms_p99": float(np.percentile(plan_ms, 99)) if plan_ms.size else None,
        "plan_ahead_error_m_rms": float(np.sqrt(np.mean(ahead_m**2))) if ahead_m.size else None,
        **gospa_means(records),
        "gospa_cutoff_m": cfg.gmphd.gospa_cutoff_m,
    }


GOSPA_KEYS = ("gospa_m", "gospa_localisation", "gospa_missed", "gospa_false", "false_tracks",
              "label_switches")  # fmt: skip


def gospa_means(records: list[dict]) -> dict:
    """mean_gospa (m), its parts' means (m^p) and false_tracks_per_slot over the slot
    records, and the label_switches of them all, each None before any slot (and
    label_switches for records stored before it was)."""
    names = ("mean_gospa", "mean_gospa_localisation", "mean_gospa_missed", "mean_gospa_false",
             "false_tracks_per_slot")  # fmt: skip
    values = np.array([[r[key] for key in GOSPA_KEYS[: len(names)]] for r in records], float)
    means = values.mean(axis=0) if records else [None] * len(names)
    out = {name: None if m is None else float(m) for name, m in zip(names, means, strict=True)}
    counted = records and all("label_switches" in r for r in records)
    return {**out, "label_switches": sum(r["label_switches"] for r in records) if counted else None}


def closest_approach_m(records: list[dict]) -> float | None:
    """The smallest distance, m, between any UAV and any target in the air (its true
    position) over the slot records (None before any slot, or with none in the air)."""
    if not records:
        return None
    uavs = np.array([r["uav_positions"] for r in records], dtype=float)  # (T, N, 3)
    targets = np.array([[t["truth"][:3] for t in r["targets"]] for r in records], float)
    in_air = np.array([[t["in_air"] for t in r["targets"]] for r in records], bool)  # (T, K)
    gaps = np.linalg.norm(uavs[:, :, None] - targets[:, None], axis=-1)
    gaps = np.where(in_air[:, None], gaps, np.nan)
    return None if np.isnan(gaps).all() else float(np.nanmin(gaps))


def write_mission_csv(records: list[dict], path: Path) -> None:
    """``mission_csv`` into the file ``path``."""
    with path.open("w", newline="") as fh:
        mission_csv(records, fh)


def mission_csv(records: list[dict], out: TextIO) -> None:
    """One row per slot: trace(PCRB) (the objective), SINRs in dB, UAV positions (mission ENU
    m, then lat deg, lon deg, altitude m) and tracking errors (m), then per target: its sensing
    SINR at the BS (dB), its trace(PCRB), truth, estimate (each in ENU, then geodetic), and
    the variances of the estimate (the tracker covariance's diagonal, m^2 and
    m^2/s^2), the label of the track it holds and that track's existence (gm-phd; empty: no
    track, or tracker ekf/imm); then the beam powers (W), the safety interventions and lost
    vehicles, and the slot's GOSPA (m), its parts (m^p), false tracks and label switches
    (``GOSPA_KEYS``).
    With K > 1 targets each per-target column is suffixed _t0.._t{K-1}
    (``env.core.target_columns``)."""
    if not records:
        return
    n, k = len(records[0]["sinr_comm"]), len(records[0]["targets"])
    axes = ("x_m", "y_m", "z_m", "vx_mps", "vy_mps", "vz_mps")
    header = ["slot", "time_s", "pcrb_trace", "reward"]
    header += [f"sinr_comm_db_u{i}" for i in range(n)]
    header += [f"uav{i}_{a}_m" for i in range(n) for a in "xyz"]
    header += [f"uav{i}_{a}" for i in range(n) for a in GEODETIC_COLUMNS]
    header += [f"tracking_error_m_u{i}" for i in range(n)]
    per_target = ["sinr_bs_sensing_db", "target_pcrb_trace"]
    per_target += [f"target_{a}" for a in axes] + [f"estimate_{a}" for a in axes]
    per_target += [f"{w}_{a}" for w in ("target", "estimate") for a in GEODETIC_COLUMNS]
    per_target += [f"estimate_var_{a}_m2" for a in "xyz"]
    per_target += [f"estimate_var_v{a}_m2ps2" for a in "xyz"]
    per_target += ["track_label", "track_existence"]
    header += target_columns(per_target, k)
    beams = [*(f"u{i}" for i in range(n)), *target_columns(["target"], k)]
    header += [f"beam_power_w_{b}" for b in beams]
    header += ["safety_interventions", "lost_vehicles", *GOSPA_KEYS]
    writer = csv.writer(out)
    writer.writerow(header)
    for r in records:
        lost = ";".join(str(v["id"]) for v in r["vehicles"] if v["lost"])
        row = [r["slot"], r["time_s"], r["pcrb_trace"], r["reward"], *r["sinr_comm_db"]]
        row += [c for p in r["uav_positions"] for c in p]
        row += [c for p in r["uav_geodetic"] for c in p]
        row += r["tracking_error_m"]
        for t in r["targets"]:
            row += [linear_to_db(t["sinr_bs_sensing"] or 0.0), t["pcrb_trace"]]
            row += [*t["truth"], *t["estimate"]]
            row += [*t["truth_geodetic"], *t["estimate_geodetic"]]
            row += [t["covariance"][i][i] for i in range(6)]
            row += [t.get("track_label"), t.get("existence")]  # stored before tracks: ""
        row += r["beam_powers_w"]
        gospa = [_fmt(r.get(key)) for key in GOSPA_KEYS]  # missions stored before GOSPA: ""
        writer.writerow([_fmt(v) for v in row] + [r["safety_interventions"], lost, *gospa])


def _fmt(v: object) -> str:
    if v is None:
        return ""
    if isinstance(v, int):
        return str(v)
    return f"{float(v):.9g}"
