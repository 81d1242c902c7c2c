"""Flight-mode encodings of the two autopilot families (HEARTBEAT.custom_mode).

ArduCopter: custom_mode is the mode number. PX4: custom_mode = main << 16 | sub << 24
(px4_custom_mode), set with MAV_CMD_DO_SET_MODE(param1 = 1, param2 = main, param3 = sub).
Shared by the ground-station links and the built-in stub vehicle.
"""

from __future__ import annotations

from typing import Literal

Flavour = Literal["ardupilot", "px4"]

ARDUCOPTER_MODES = {"STABILIZE": 0, "GUIDED": 4, "LOITER": 5, "RTL": 6, "LAND": 9, "BRAKE": 17}

PX4_MODES = {  # name: (main mode, sub mode)
    "MANUAL": (1, 0),
    "ALTCTL": (2, 0),
    "POSCTL": (3, 0),
    "AUTO.READY": (4, 1),
    "AUTO.TAKEOFF": (4, 2),
    "AUTO.LOITER": (4, 3),
    "AUTO.MISSION": (4, 4),
    "AUTO.RTL": (4, 5),
    "AUTO.LAND": (4, 6),
    "OFFBOARD": (6, 0),
    "STABILIZED": (7, 0),
}

# the modes each family uses for: taking position targets, holding, returning, landing
ROLES: dict[Flavour, dict[str, str]] = {
    "ardupilot": {"track": "GUIDED", "hold": "BRAKE", "return": "RTL", "land": "LAND"},
    "px4": {"track": "OFFBOARD", "hold": "AUTO.LOITER", "return": "AUTO.RTL", "land": "AUTO.LAND"},
}


def encode_mode(flavour: Flavour, name: str) -> int:
    """Mode name -> HEARTBEAT.custom_mode. KeyError for a name the family lacks."""
    if flavour == "ardupilot":
        return ARDUCOPTER_MODES[name]
    main, sub = PX4_MODES[name]
    return main << 16 | sub << 24


def decode_mode(flavour: Flavour, custom_mode: int) -> str:
    """HEARTBEAT.custom_mode -> mode name (``MODE(n)`` when unknown)."""
    for name in ARDUCOPTER_MODES if flavour == "ardupilot" else PX4_MODES:
        if encode_mode(flavour, name) == custom_mode:
            return name
    return f"MODE({custom_mode})"


def set_mode_params(flavour: Flavour, name: str) -> tuple[float, float, float]:
    """(param1, param2, param3) of MAV_CMD_DO_SET_MODE for mode ``name``."""
    if flavour == "ardupilot":
        return 1.0, float(ARDUCOPTER_MODES[name]), 0.0
    main, sub = PX4_MODES[name]
    return 1.0, float(main), float(sub)


def mode_from_set_mode(flavour: Flavour, param2: float, param3: float) -> str | None:
    """The mode a MAV_CMD_DO_SET_MODE asks for, or None if the family has no such mode."""
    custom = int(param2) if flavour == "ardupilot" else int(param2) << 16 | int(param3) << 24
    name = decode_mode(flavour, custom)
    return None if name.startswith("MODE(") else name
