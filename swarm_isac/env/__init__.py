"""The multi-agent environment: the batched episode core, action decoding and safety, the
training vector env and the PettingZoo wrapper ``parallel_env()`` (imported lazily, so the
baselines do not load PettingZoo)."""

from typing import Any

from swarm_isac.env.core import Action, IsacCore, Observation, SlotResult, safety_limits
from swarm_isac.env.safety import SafetyLimits, safe_waypoints


def __getattr__(name: str) -> Any:
    if name in ("parallel_env", "IsacParallelEnv"):
        from swarm_isac.env import parallel

        return getattr(parallel, name)
    raise AttributeError(f"module 'swarm_isac.env' has no attribute {name!r}")


__all__ = [
    "Action",
    "IsacCore",
    "IsacParallelEnv",
    "Observation",
    "SafetyLimits",
    "SlotResult",
    "parallel_env",
    "safe_waypoints",
    "safety_limits",
]
