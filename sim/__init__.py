"""The built-in SITL-like MAVLink stub vehicle (``sim.vehicle``) and swarm (``sim.swarm``).

``StubSwarm`` and ``Faults`` load on first use, so that a vehicle process stays light.
"""

from __future__ import annotations

import importlib

_EXPORTS = {"StubSwarm": "sim.swarm", "Faults": "sim.transport", "StubVehicle": "sim.vehicle"}


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'sim' has no attribute {name!r}")


__all__ = sorted(_EXPORTS)
