"""The shipped policies: where they are, their manifests, and the best one for a mission.

They live in the repository's top-level ``policies/`` folder, which installs as the package
``swarm_isac_policies`` (pyproject.toml maps it), so an editable checkout and an installed
wheel find them the same way, through importlib.resources. Each ``NAME/manifest.json`` may
hold ``scenario`` (default ``paper``), ``n_uavs`` (default ``system_config.n_uavs``) and
``evaluation``: ``policy`` (the policy's ``summary.json``) and ``baselines`` (older
manifests: ``baselines_same_protocol``), name -> summary, under the same protocol; and
``flight_evaluations``: vehicle response -> such an evaluation in a mission's system (those
vehicles, lead targets, the 20 m standoff).

A policy is trained for one geometry (the target start, the BS and the UAV starts of its
``system_config``) or for a family of them (its ``target_family``, the ``any-target``
preset). What flies when a mission names no policy (``best_shipped``): a policy trained for
the mission's own geometry, else one trained for a family, else ``fallback_policy``: the
planner ``FALLBACK_POLICY``, or with ``tracker: gm-phd`` (targets to find) ``SEARCH_FALLBACK``.
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path
from typing import Any

from swarm_isac.config import DEFAULT_SCENARIO, ConfigError, SystemConfig, build_config
from swarm_isac.config.system import TARGET_START_KEYS

# what flies where no shipped policy qualifies: the receding-horizon planner keeps gamma_min
# and tracks in every held-out geometry (docs/results.md), within 31 ms a slot at N = 8
FALLBACK_POLICY = "mpc-zf"
# with targets to find (gm-phd): the planner never searches; search-zf with its confirmation
# dwells has the lowest GOSPA of the model-based allocators on intruders (docs/results.md)
SEARCH_FALLBACK = "search-zf"
FALLBACK_RULE = f"{FALLBACK_POLICY} ({SEARCH_FALLBACK} with tracker gm-phd)"  # for help texts
MAX_VIOLATION_RATE = 0.01


def _shipped_dir() -> Path:
    try:
        return Path(str(resources.files("swarm_isac_policies")))
    except ModuleNotFoundError:  # an editable install made before the package was mapped
        return Path(__file__).resolve().parents[2] / "policies"


SHIPPED_DIR = _shipped_dir()


def shipped_manifests(root: Path | None = None) -> dict[str, dict[str, Any]]:
    """name -> manifest of every readable ``NAME/manifest.json`` under ``root`` (default: the
    shipped policies), by name; unreadable ones are no policy."""
    manifests = {}
    for path in sorted((root or SHIPPED_DIR).glob("*/manifest.json")):
        try:
            manifest = json.loads(path.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError):
            continue
        if isinstance(manifest, dict):
            manifests[path.parent.name] = manifest
    return manifests


def manifest_n_uavs(manifest: dict[str, Any]) -> int | None:
    """The N a manifest's policy flies: ``n_uavs``, else ``system_config.n_uavs``."""
    n = manifest.get("n_uavs", (manifest.get("system_config") or {}).get("n_uavs"))
    return n if isinstance(n, int) else None


def manifest_scenario(manifest: dict[str, Any]) -> str:
    """The scenario a manifest's policy is for: ``scenario``, else ``system_config.scenario``,
    else paper (manifests from before scenarios existed)."""
    name = manifest.get("scenario", (manifest.get("system_config") or {}).get("scenario"))
    return name if isinstance(name, str) else DEFAULT_SCENARIO


def _score(summary: Any, key: str) -> float | None:
    value = summary.get(key) if isinstance(summary, dict) else None
    return float(value) if isinstance(value, int | float) and not isinstance(value, bool) else None


def evaluation_for(manifest: dict[str, Any], vehicle_response: str = "ideal") -> dict | None:
    """The manifest's evaluation in a system of ``vehicle_response``: its ``evaluation``
    where that is the system it was trained and evaluated in (``system_config``'s
    ``vehicle_response``, default ideal), else ``flight_evaluations[vehicle_response]`` (the
    same protocol in a mission's system: ``benchmarks/learning.py --flight``); None where it
    was never evaluated there."""
    trained = (manifest.get("system_config") or {}).get("vehicle_response", "ideal")
    if vehicle_response == trained:
        return manifest.get("evaluation")
    flights = manifest.get("flight_evaluations")
    return flights.get(vehicle_response) if isinstance(flights, dict) else None


def qualifying_trace(manifest: dict[str, Any], vehicle_response: str = "ideal") -> float | None:
    """The policy's evaluated mean trace(PCRB) in a system of ``vehicle_response``
    (``evaluation_for``) if it may be a default there, else None: it breaks gamma_min in at
    most 1 % of UAV-slots, and no baseline of that evaluation that keeps that limit (or does
    not say) has a lower mean trace(PCRB). Not evaluated there: None."""
    evaluation = evaluation_for(manifest, vehicle_response) or {}
    own = evaluation.get("policy")
    trace, violations = _score(own, "mean_pcrb_trace"), _score(own, "violation_rate")
    if trace is None or violations is None or violations > MAX_VIOLATION_RATE:
        return None
    baselines = evaluation.get("baselines", evaluation.get("baselines_same_protocol")) or {}
    for summary in baselines.values() if isinstance(baselines, dict) else []:
        rival = _score(summary, "mean_pcrb_trace")
        rival_violations = _score(summary, "violation_rate")
        keeps_limit = rival_violations is None or rival_violations <= MAX_VIOLATION_RATE
        if rival is not None and keeps_limit and rival < trace:
            return None
    return trace


GEOMETRY_KEYS = (
    "bs_position_m",
    "uav_start_positions_m",
    "target_start_position_m",
    "target_start_velocity_mps",
    "target_acceleration_mps2",
    "targets",
)


def geometry(cfg: SystemConfig) -> dict[str, Any]:
    """Where a configuration's episodes start: ``scenario``, ``target_family`` and
    ``intruder_family`` (their ranges, or None), the ``GEOMETRY_KEYS`` (the target start keys
    None under a target family) and a one-line ``description``."""
    family, dump = cfg.target_family, cfg.model_dump(mode="json")
    out: dict[str, Any] = {"scenario": cfg.scenario, "target_family": dump["target_family"],
                           "intruder_family": dump["intruder_family"]}  # fmt: skip
    for key in GEOMETRY_KEYS:
        out[key] = None if family is not None and key in TARGET_START_KEYS else dump[key]
    if cfg.intruder_family is not None:
        births = cfg.intruder_family
        (z0, z1), (v0, v1) = births.altitude_m, births.speed_mps
        out["description"] = (
            f"intruders: up to {cfg.n_targets} targets born on a {births.edge_radius_m:g} m "
            f"circle round the BS, {z0:g}-{z1:g} m up, at {v0:g}-{v1:g} m/s inward "
            f"(scenario {cfg.scenario})"
        )
    elif cfg.targets is not None:
        starts = "; ".join(f"{list(t.start_position_m)} m" for t in cfg.targets)
        out["description"] = (
            f"one geometry: {cfg.n_targets} targets, from {starts} (scenario {cfg.scenario})"
        )
    elif family is None:
        pos, vel = out["target_start_position_m"], out["target_start_velocity_mps"]
        out["description"] = (
            f"one geometry: the target from {pos} m at {vel} m/s (scenario {cfg.scenario})"
        )
    else:
        (d0, d1), (z0, z1) = family.horizontal_distance_m, family.altitude_m
        v0, v1 = family.speed_mps
        out["description"] = (
            f"a family: the target from {d0:g}-{d1:g} m of the BS at any azimuth, {z0:g}-{z1:g} "
            f"m up, at {v0:g}-{v1:g} m/s in any direction (scenario {cfg.scenario})"
        )
    return out


def manifest_config(manifest: dict[str, Any]) -> SystemConfig | None:
    """The system a manifest's policy was trained in (its ``system_config`` on its scenario's
    preset), or None where that no longer validates."""
    data = {**(manifest.get("system_config") or {}), "scenario": manifest_scenario(manifest)}
    try:
        return build_config(data)
    except (ConfigError, TypeError):
        return None


def trained_geometry(manifest: dict[str, Any]) -> dict[str, Any] | None:
    """``geometry`` of the system a manifest's policy was trained in (None: unknown)."""
    cfg = manifest_config(manifest)
    return None if cfg is None else geometry(cfg)


def flies_geometry(manifest: dict[str, Any], cfg: SystemConfig) -> str | None:
    """``own`` if the manifest's policy was trained for exactly ``cfg``'s geometry (the same
    fixed start or starts, or the same family), ``family`` if it was trained for a family (so
    for any geometry of one target), else None."""
    trained = trained_geometry(manifest)
    if trained is None:
        return None
    own = geometry(cfg)
    if all(trained[k] == own[k] for k in ("target_family", "intruder_family", *GEOMETRY_KEYS)):
        return "own"
    one_target = own["targets"] is None
    return "family" if trained["target_family"] is not None and one_target else None


def best_shipped(cfg: SystemConfig, root: Path | None = None) -> str | None:
    """The shipped policy for ``cfg`` (its N, its geometry and its vehicles) with the lowest
    evaluated mean trace(PCRB) among those that qualify (``qualifying_trace`` in a system of
    ``cfg.vehicle_response``: a mission's vehicles are not the paper's, and a policy is a
    default for them only where it was evaluated flying them): one trained for ``cfg``'s own
    geometry if any qualifies, else one trained for a family; else None.

    root: the folder of policies (default: the shipped ones).
    """
    scored: dict[str, list[tuple[float, str]]] = {"own": [], "family": []}
    for name, manifest in shipped_manifests(root).items():
        if manifest_n_uavs(manifest) != cfg.n_uavs:
            continue
        fit = flies_geometry(manifest, cfg)
        trace = qualifying_trace(manifest, cfg.vehicle_response)
        if fit is not None and trace is not None:
            scored[fit].append((trace, name))
    for fit in ("own", "family"):
        if scored[fit]:
            return min(scored[fit])[1]
    return None


def fallback_policy(cfg: SystemConfig) -> str:
    """What flies ``cfg`` where no shipped policy qualifies: ``SEARCH_FALLBACK`` with
    ``tracker: gm-phd``, else ``FALLBACK_POLICY``."""
    return SEARCH_FALLBACK if cfg.tracker == "gm-phd" else FALLBACK_POLICY


def default_policy(cfg: SystemConfig, root: Path | None = None) -> str:
    """What flies when no policy is named: ``best_shipped``, else ``fallback_policy``."""
    return best_shipped(cfg, root) or fallback_policy(cfg)
