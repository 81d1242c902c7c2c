"""The shipped policies: where they are, their manifests, and the best one for a mission.

They live in the repository's top-level ``policies/`` folder, which installs as the package
``swarm_isac_policies`` (pyproject.toml maps it), so an editable checkout and an installed
wheel find them the same way, through importlib.resources. Each ``NAME/manifest.json`` may
hold ``scenario`` (default ``paper``), ``n_uavs`` (default ``system_config.n_uavs``) and
``evaluation``: ``policy`` (the policy's ``summary.json``) and ``baselines`` (older
manifests: ``baselines_same_protocol``), name -> summary, under the same protocol.
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path
from typing import Any

from swarm_isac.config import DEFAULT_SCENARIO

FALLBACK_POLICY = "hover-zf"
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


def qualifying_trace(manifest: dict[str, Any]) -> float | None:
    """The policy's evaluated mean trace(PCRB) if it may be a default, else None: it breaks
    gamma_min in at most 1 % of UAV-slots, and no baseline of its evaluation that keeps that
    limit (or does not say) has a lower mean trace(PCRB)."""
    evaluation = manifest.get("evaluation") or {}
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


def best_shipped(n_uavs: int, scenario: str, root: Path | None = None) -> str | None:
    """The shipped policy for ``n_uavs`` UAVs and ``scenario`` with the lowest evaluated mean
    trace(PCRB) among those that qualify (``qualifying_trace``), or None.

    root: the folder of policies (default: the shipped ones).
    """
    scored = [
        (trace, name)
        for name, manifest in shipped_manifests(root).items()
        if manifest_n_uavs(manifest) == n_uavs
        and manifest_scenario(manifest) == scenario
        and (trace := qualifying_trace(manifest)) is not None
    ]
    return min(scored)[1] if scored else None


def default_policy(n_uavs: int, scenario: str, root: Path | None = None) -> str:
    """What flies when no policy is named: ``best_shipped``, else the model-based hover-zf."""
    return best_shipped(n_uavs, scenario, root) or FALLBACK_POLICY
