"""What acts: model-based baselines, random, learned actors -- one ``Policy`` protocol."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from swarm_isac.config import SystemConfig
from swarm_isac.policies.base import Policy
from swarm_isac.policies.ga import GeneticPolicy
from swarm_isac.policies.model_based import ApproachPolicy, HoverPolicy, RandomPolicy
from swarm_isac.policies.planner import PlannerPolicy
from swarm_isac.policies.search import SearchPlannerPolicy, SearchPolicy
from swarm_isac.policies.shipped import (
    FALLBACK_POLICY,
    FALLBACK_RULE,
    SEARCH_FALLBACK,
    SHIPPED_DIR,
    best_shipped,
    default_policy,
    fallback_policy,
    shipped_manifests,
)

BASELINES: dict[str, Callable[[SystemConfig, int | None], Policy]] = {
    "hover-mrt": lambda cfg, seed: HoverPolicy(cfg, "mrt"),
    "hover-zf": lambda cfg, seed: HoverPolicy(cfg, "zf"),
    "approach-zf": lambda cfg, seed: ApproachPolicy(cfg),
    "mpc-zf": lambda cfg, seed: PlannerPolicy(cfg),  # deterministic: one table of draws
    "search-zf": lambda cfg, seed: SearchPolicy(cfg),
    "mpc-search-zf": lambda cfg, seed: SearchPlannerPolicy(cfg),
    "random": lambda cfg, seed: RandomPolicy(cfg, seed),
    "ga": lambda cfg, seed: GeneticPolicy(cfg, seed),
}


class UnknownPolicyError(ValueError):
    """The policy name is neither a baseline nor a loadable checkpoint."""


def make_policy(name: str, cfg: SystemConfig, seed: int | None = None) -> Policy:
    """A policy by name for the given system configuration."""
    try:
        factory = BASELINES[name]
    except KeyError:
        known = ", ".join(sorted(BASELINES))
        raise UnknownPolicyError(f"policy: unknown name {name!r}; known: {known}") from None
    return factory(cfg, seed)


def resolve_learned(name: str) -> Path | None:
    """The checkpoint file or shipped folder that ``name`` refers to, or None.

    A path to a file or folder is taken as is; otherwise ``policies/<name>/`` (relative to
    the working directory, then among the shipped policies, ``shipped.SHIPPED_DIR``) if it
    holds ``manifest.json``.
    """
    path = Path(name)
    if path.is_file() or (path.is_dir() and (path / "manifest.json").is_file()):
        return path
    for root in (Path("policies"), SHIPPED_DIR):
        if (root / name / "manifest.json").is_file():
            return root / name
    return None


def shipped_names() -> list[str]:
    """Names of the shipped policies (folders under ``policies/`` with a manifest)."""
    return sorted(shipped_manifests())


def load(name: str, cfg: SystemConfig | None = None, seed: int | None = None) -> Policy:
    """A policy by baseline name, shipped policy name or checkpoint path.

    cfg: the system to act in (default: the paper's for a baseline, the trained one for a
    learned policy). Learned policies are loaded with torch; the baselines are not.
    """
    if name in BASELINES:
        return make_policy(name, cfg or SystemConfig(), seed)
    path = resolve_learned(name)
    if path is None:
        known = ", ".join([*sorted(BASELINES), *shipped_names()])
        raise UnknownPolicyError(
            f"policy: {name!r} is no baseline, shipped policy or checkpoint file; known: {known}"
        )
    from swarm_isac.policies.learned import load_learned

    return load_learned(path, name, cfg)


__all__ = [
    "BASELINES",
    "FALLBACK_POLICY",
    "FALLBACK_RULE",
    "SEARCH_FALLBACK",
    "ApproachPolicy",
    "GeneticPolicy",
    "HoverPolicy",
    "PlannerPolicy",
    "Policy",
    "RandomPolicy",
    "SearchPlannerPolicy",
    "SearchPolicy",
    "UnknownPolicyError",
    "best_shipped",
    "default_policy",
    "fallback_policy",
    "load",
    "make_policy",
    "resolve_learned",
    "shipped_names",
]
