"""GET /missions/{id}'s encodings (api/details.py): a flying mission's is shared until its view
changes or its vehicles' states age; an ended one's is read from the store once; both are
the response model's JSON."""

from __future__ import annotations

import json
import time
from datetime import UTC, datetime
from types import SimpleNamespace

from api.details import VEHICLE_STATES_MAX_AGE_S, MissionDetails
from api.schemas import MissionDetail
from api.store import MissionRow
from api.views import detail_fields

REQUEST = {"policy": "hover-zf", "slots": 30, "link": "kinematic", "scenario": "paper"}


def row(mission_id: int, state: str) -> MissionRow:
    at = datetime(2026, 1, 1, tzinfo=UTC)
    return MissionRow(
        id=mission_id,
        state=state,
        reason="r",
        slot=3,
        request=REQUEST,
        system_config={"n_uavs": 2},
        connection_strings=["kinematic:1"],
        created_at=at,
        updated_at=at,
        summary=None,
        final_vehicle_states=None,
    )


class Manager:
    def __init__(self) -> None:
        self.live: dict[int, SimpleNamespace] = {}

    def live_mission(self, mission_id: int):
        return self.live.get(mission_id)

    def live_view(self, mission_id: int):
        live = self.live.get(mission_id)
        return None if live is None else {**live.view, "vehicle_states": []}


class Store:
    def __init__(self, rows: dict[int, MissionRow]) -> None:
        self.rows, self.reads = rows, 0

    def detail(self, mission_id: int):
        self.reads += 1
        found = self.rows.get(mission_id)
        return None if found is None else (found, [], None)


def test_a_flying_mission_is_encoded_once_per_view_and_vehicle_state_age():
    manager = Manager()
    details = MissionDetails(manager, Store({}))
    view = detail_fields(row(1, "tracking"), [], None)
    manager.live[1] = SimpleNamespace(view=view)
    first = details.live(1)
    assert json.loads(first) == MissionDetail.model_validate(view).model_dump(mode="json")
    assert details.live(1) is first  # shared by every poller
    manager.live[1].view = {**view, "slot": 4}  # the next slot: a new view
    assert json.loads(details.live(1))["slot"] == 4
    again = details.live(1)
    time.sleep(VEHICLE_STATES_MAX_AGE_S * 1.5)
    assert details.live(1) is not again  # re-encoded: the vehicles' states may have moved
    assert details.live(2) is None


def test_an_ended_mission_is_read_once_and_a_running_one_every_time():
    store = Store({1: row(1, "completed"), 2: row(2, "tracking")})
    manager = Manager()
    details = MissionDetails(manager, store)
    body = details.stored(1)
    assert json.loads(body)["state"] == "completed"
    assert details.stored(1) is body and store.reads == 1
    details.stored(2), details.stored(2)  # not ended (another service's, or just starting)
    assert store.reads == 3
    assert details.stored(3) is None
    manager.live[4] = SimpleNamespace(view={})  # flying while it is read
    store.rows[4] = row(4, "completed")
    details.stored(4), details.stored(4)
    assert store.reads == 6  # not kept: its end may still be being written
