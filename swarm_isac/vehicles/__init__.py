"""How the vehicles move: the multirotor response model every part of the project flies."""

from swarm_isac.vehicles.response import (
    NED_TO_UP,
    RESPONSE_NAMES,
    Motion,
    ResponseClock,
    ResponseName,
    ResponseParams,
    WaypointCommand,
    advance,
    advance_to_moment,
    command,
    fly,
    group_norm,
    response_params,
)

__all__ = [
    "NED_TO_UP",
    "RESPONSE_NAMES",
    "Motion",
    "ResponseClock",
    "ResponseName",
    "ResponseParams",
    "WaypointCommand",
    "advance",
    "advance_to_moment",
    "command",
    "fly",
    "group_norm",
    "response_params",
]
