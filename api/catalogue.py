"""The policies a mission may fly: the model-based baselines and the trained checkpoints
shipped in ``policies/<name>/manifest.json`` (whose ``config.n_uavs`` fixes their N)."""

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
        n_uavs = (manifest.get("config") or {}).get("n_uavs")
        entries.append(
            PolicyEntry(path.parent.name, "trained", n_uavs if isinstance(n_uavs, int) else None,
                        manifest)
        )
    return entries


def find_policy(policies_dir: Path, name: str) -> PolicyEntry | None:
    return next((p for p in list_policies(policies_dir) if p.name == name), None)


def best_shipped_policy(policies_dir: Path, n_uavs: int) -> str:
    """The trained policy for ``n_uavs`` with the lowest ``metrics.mean_pcrb_trace`` in its
    manifest, else the model-based ``hover-zf``."""
    scored = []
    for entry in list_policies(policies_dir):
        if entry.kind == "trained" and entry.n_uavs in (None, n_uavs):
            score = (entry.manifest.get("metrics") or {}).get("mean_pcrb_trace")
            if isinstance(score, int | float):
                scored.append((score, entry.name))
    return min(scored)[1] if scored else DEMO_FALLBACK_POLICY
