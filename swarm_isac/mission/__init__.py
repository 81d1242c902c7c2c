"""The ground station: mission spec and runtime, vehicle links, frames.

Exports are loaded on first use, so that light users (the stub vehicle reads the mode
tables) do not import the physics and the policies.
"""

from __future__ import annotations

import importlib

_EXPORTS = {
    "MissionSpec": "swarm_isac.mission.spec",
    "MissionState": "swarm_isac.mission.spec",
    "MissionListener": "swarm_isac.mission.spec",
    "MissionRunner": "swarm_isac.mission.runner",
    "VehicleFrame": "swarm_isac.mission.frames",
}


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'swarm_isac.mission' has no attribute {name!r}")


__all__ = sorted(_EXPORTS)
