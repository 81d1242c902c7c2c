"""The multi-agent environment: the batched episode core and action safety."""

from swarm_isac.env.core import Action, IsacCore, Observation, SlotResult, safety_limits
from swarm_isac.env.safety import SafetyLimits, safe_waypoints

__all__ = [
    "Action",
    "IsacCore",
    "Observation",
    "SafetyLimits",
    "SlotResult",
    "safe_waypoints",
    "safety_limits",
]
