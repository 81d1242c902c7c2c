"""What acts: model-based baselines, random, (later) learned actors -- one ``Policy`` protocol."""

from __future__ import annotations

from collections.abc import Callable

from swarm_isac.config import SystemConfig
from swarm_isac.policies.base import Policy
from swarm_isac.policies.model_based import HoverPolicy, RandomPolicy

BASELINES: dict[str, Callable[[SystemConfig, int | None], Policy]] = {
    "hover-mrt": lambda cfg, seed: HoverPolicy(cfg, "mrt"),
    "hover-zf": lambda cfg, seed: HoverPolicy(cfg, "zf"),
    "random": lambda cfg, seed: RandomPolicy(cfg, seed),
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


__all__ = [
    "BASELINES",
    "HoverPolicy",
    "Policy",
    "RandomPolicy",
    "UnknownPolicyError",
    "make_policy",
]
