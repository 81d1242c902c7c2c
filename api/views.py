"""A mission as the API shows it (the dicts behind MissionOut and MissionDetail), built from
its stored row; the manager keeps the same view current in memory while a mission flies."""

from __future__ import annotations

from typing import Any

from api.store import MissionRow
from swarm_isac.config import DEFAULT_SCENARIO


def mission_fields(row: MissionRow) -> dict[str, Any]:
    """MissionOut's fields."""
    request = row.request
    return {
        "id": row.id,
        "state": row.state,
        "reason": row.reason,
        "slot": row.slot,
        "slots": request["slots"],
        "policy": request["policy"],
        "scenario": request.get("scenario", DEFAULT_SCENARIO),
        "link": request["link"],
        "vehicles": list(row.connection_strings or []),
        "created_at": row.created_at,
        "updated_at": row.updated_at,
        "request": request,
    }


def detail_fields(
    row: MissionRow, transitions: list[dict[str, Any]], latest: dict[str, Any] | None
) -> dict[str, Any]:
    """MissionDetail's fields; vehicle_states as the mission ended (or in its last slot)."""
    vehicles = row.final_vehicle_states or (latest["vehicles"] if latest else [])
    return {
        **mission_fields(row),
        "system_config": row.system_config,
        "latest": latest,
        "vehicle_states": vehicles,
        "transitions": transitions,
        "summary": row.summary,
    }
