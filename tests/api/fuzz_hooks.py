"""Schemathesis hooks for the fuzz run (``SCHEMATHESIS_HOOKS=tests.api.fuzz_hooks``).

``before_call``: every well-formed vehicle address (network or serial), target vehicle and
forward target in a request is mapped onto its own UDP port on 127.0.0.1 before the request
is sent (equal addresses stay equal, distinct ones distinct), so that the service never
talks to an address off this machine or opens a device, and a schema-valid request stays
schema-valid. Malformed ones are sent unchanged (the service must refuse them).

``filter_failure``: JSON Schema cannot relate two fields, so a schema-valid mission request
may still break one of the cross-field rules that the schema states in words (the same
rules as docs/service.md, "A mission request"); the service answers such a request 422 naming the
rule. A 422 for a schema-valid request is accepted only when every error it names is one of
``CROSS_FIELD_RULES``; anything else is still a failure.
"""

from __future__ import annotations

import re

import schemathesis
from schemathesis.openapi.checks import RejectedPositiveData

from swarm_isac.mission.links.connection import CONNECTION_PATTERN

WELL_FORMED = re.compile(CONNECTION_PATTERN)  # network and serial; forward targets among them
FIRST_PORT = 20000

# (where the error points, a fragment of its message): the rules that tie two fields together
CROSS_FIELD_RULES = [
    ("vehicles", "flies N = "),  # a trained policy flies its own N
    ("vehicles", "link 'kinematic' flies in-process vehicles"),  # kinematic: {"stub": N}
    ("vehicles", "config.n_uavs"),  # config.n_uavs, if given, is N
    ("config", ""),  # overrides of the SystemConfig keys, checked as the CLI's --set
    ("geofence_min_m", "must be below geofence_max_m"),
    ("geofence_max_m", "must exceed altitude_floor_m"),
    ("config.uav_start_positions_m", "inside the geofence"),
    ("takeoff_altitude_m", "allowed range is"),  # altitude_floor_m .. the geofence's top
    ("signing_key", "link 'mavlink' only"),
    ("forward", "link 'kinematic' has no MAVLink traffic"),
    ("forward", "give the mavsdk vehicles in pymavlink form"),
    ("forward", "is also a vehicle"),
    ("target_vehicles", "is one of the vehicles"),
    ("target_vehicles", "is told where its target starts"),  # ekf, imm: one, for K = 1
    ("target_vehicles", "at most K ="),  # gm-phd: up to its K target slots
    ("target_vehicles", "is given twice"),
    ("targets", "must be > start_slot"),  # a turn's stop_slot and start_slot
    ("targets", "each turn must start at or after"),  # the turns of a target do not overlap
    ("targets", "a target_family draws one target"),  # no list of targets on any-target
    ("targets", "below altitude_floor_m"),  # a target starts at or above the floor
    ("targets", "inside min_target_standoff_m"),  # and outside every UAV start's standoff
    ("targets", "must start inside the geofence"),
    ("targets", "or leave (leave_slot) need tracker = 'gm-phd'"),  # ekf, imm: told every target
    ("targets", "needs leave_slot >= appear_slot"),
]


def _to_loopback(values, ports: dict[str, str]):
    if not isinstance(values, list):
        return values
    mapped = []
    for value in values:
        if isinstance(value, str) and WELL_FORMED.fullmatch(value):
            # nothing listens there: its link times out, a forward goes nowhere
            value = ports.setdefault(value, f"udpout:127.0.0.1:{FIRST_PORT + len(ports)}")
        mapped.append(value)
    return mapped


@schemathesis.hook
def before_call(context, case, kwargs):
    body = case.body
    if isinstance(body, dict) and body.keys() & {"vehicles", "forward", "target_vehicles"}:
        ports: dict[str, str] = {}  # shared, so that a vehicle given as a forward still clashes
        case.body = {
            **body,
            **{
                key: _to_loopback(body[key], ports)
                for key in ("vehicles", "forward", "target_vehicles")
                if key in body
            },
        }


def _is_cross_field(error) -> bool:
    if not isinstance(error, dict) or error.get("type") != "value_error":
        return False
    where = ".".join(str(part) for part in error.get("loc", [])[1:])
    return any(
        where.startswith(field) and fragment in str(error.get("msg", ""))
        for field, fragment in CROSS_FIELD_RULES
    )


@schemathesis.hook
def filter_failure(context, failure, case, response) -> bool:
    """False (drop it) only for a 422 whose every error is a cross-field rule."""
    if not isinstance(failure, RejectedPositiveData) or response.status_code != 422:
        return True
    try:
        errors = response.json()["detail"]
    except (ValueError, KeyError, TypeError):
        return True
    return not (isinstance(errors, list) and errors and all(map(_is_cross_field, errors)))
