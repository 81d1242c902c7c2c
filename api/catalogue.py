"""The policies a mission may fly: the model-based baselines and the trained checkpoints
shipped in ``policies/<name>/manifest.json`` (see ``swarm_isac.policies.learned.ship``:
``system_config.n_uavs`` fixes their N; ``evaluation`` holds the policy's and the baselines'
scores under one protocol)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from swarm_isac.policies import BASELINES

DEMO_FALLBACK_POLICY = "hover-zf"


@dataclass(frozen=True)
class PolicyEntry:
    name: str
    kind: str  # "baseline" or "trained"
    n_uavs: int | None  # None: flies any N
    manifest: dict[str, Any] | None = None


def list_policies(policies_dir: Path) -> list[PolicyEntry]:
    """Baselines first, then every readable trained manifest, by name."""
    entries = [PolicyEntry(name, "baseline", None) for name in sorted(BASELINES)]
    for path in sorted(policies_dir.glob("*/manifest.json")):
        try:
            manifest = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError):
            continue  # an unreadable manifest is not a policy
        if not isinstance(manifest, dict):
            continue
        n_uavs = (manifest.get("system_config") or {}).get("n_uavs")
        entries.append(
            PolicyEntry(path.parent.name, "trained", n_uavs if isinstance(n_uavs, int) else None,
                        manifest)
        )
    return entries


def find_policy(policies_dir: Path, name: str) -> PolicyEntry | None:
    return next((p for p in list_policies(policies_dir) if p.name == name), None)


def _evaluated_trace(evaluation: dict[str, Any], key: str | None) -> float | None:
    """mean_pcrb_trace of the policy (key None) or of a baseline in a manifest's evaluation."""
    block = evaluation.get("policy") if key is None else (
        evaluation.get("baselines_same_protocol") or {}
    ).get(key)
    score = (block or {}).get("mean_pcrb_trace")
    return float(score) if isinstance(score, int | float) else None


def best_shipped_policy(policies_dir: Path, n_uavs: int) -> str:
    """The trained policy for ``n_uavs`` with the lowest evaluated mean trace(PCRB) among
    those that beat ``hover-zf`` under the same evaluation protocol (their manifest's
    ``evaluation``), else the model-based ``hover-zf``."""
    scored = []
    for entry in list_policies(policies_dir):
        if entry.kind == "trained" and entry.n_uavs in (None, n_uavs):
            evaluation = entry.manifest.get("evaluation") or {}
            own = _evaluated_trace(evaluation, None)
            baseline = _evaluated_trace(evaluation, DEMO_FALLBACK_POLICY)
            if own is not None and baseline is not None and own < baseline:
                scored.append((own, entry.name))
    return min(scored)[1] if scored else DEMO_FALLBACK_POLICY
