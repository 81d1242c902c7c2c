"""The policies a mission may fly: the model-based baselines and the trained policies in the
service's policies folder (by default the shipped ones, ``swarm_isac.policies.shipped``: their
manifest fixes N and the scenario; ``evaluation`` holds the policy's and the baselines'
scores under one protocol)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from swarm_isac.config import SystemConfig
from swarm_isac.policies import BASELINES, default_policy
from swarm_isac.policies.shipped import (
    manifest_n_uavs,
    manifest_scenario,
    shipped_manifests,
    trained_geometry,
)


@dataclass(frozen=True)
class PolicyEntry:
    name: str
    kind: str  # "baseline" or "trained"
    n_uavs: int | None  # None: flies any N
    manifest: dict[str, Any] | None = None
    scenario: str | None = None  # None: any scenario
    trained_geometry: dict[str, Any] | None = None  # None: a baseline, made for none


def list_policies(policies_dir: Path) -> list[PolicyEntry]:
    """Baselines first, then every readable trained manifest, by name."""
    entries = [PolicyEntry(name, "baseline", None) for name in sorted(BASELINES)]
    for name, manifest in shipped_manifests(policies_dir).items():
        entries.append(
            PolicyEntry(
                name,
                "trained",
                manifest_n_uavs(manifest),
                manifest,
                manifest_scenario(manifest),
                trained_geometry(manifest),
            )
        )
    return entries


def find_policy(policies_dir: Path, name: str) -> PolicyEntry | None:
    return next((p for p in list_policies(policies_dir) if p.name == name), None)


def best_shipped_policy(policies_dir: Path, cfg: SystemConfig) -> str:
    """What a mission flying ``cfg`` that names no policy flies: the best trained policy in
    ``policies_dir`` for its N and geometry (``swarm_isac.policies.best_shipped``), else
    ``policies.fallback_policy`` (the planner mpc-zf, search-zf with gm-phd)."""
    return default_policy(cfg, policies_dir)
