"""GET /missions/{id} as JSON bytes: the route every poller (dashboards, scripts) hits.

A flying mission's detail comes from memory and is encoded once per change of its view (a
slot, a state change) and at most every ``VEHICLE_STATES_MAX_AGE_S`` for its vehicles'
states, so that many clients polling one mission share one encoding instead of each running
the response model's validation and serialisation on the event loop. An ended mission's
detail is read from the store once and kept (it no longer changes), for the last
``ENDED_KEPT`` missions asked for. The bytes are those FastAPI would send for the dict.
"""

from __future__ import annotations

import threading
import time
from collections import OrderedDict
from typing import Any

from pydantic import TypeAdapter

from api.missions import MissionManager
from api.schemas import MissionDetail
from api.store import TERMINAL_STATES, Store
from api.views import detail_fields

VEHICLE_STATES_MAX_AGE_S = 0.05  # the vehicles' states shown are at most this old
ENDED_KEPT = 128

_DETAIL = TypeAdapter(MissionDetail)


def encode_detail(fields: dict[str, Any]) -> bytes:
    """MissionDetail's JSON for ``fields``, as the route's response model would send it."""
    return _DETAIL.dump_json(_DETAIL.validate_python(fields), by_alias=True)


class MissionDetails:
    def __init__(self, manager: MissionManager, store: Store) -> None:
        self.manager = manager
        self.store = store
        self._live: dict[int, tuple[dict[str, Any], float, bytes]] = {}  # id: view, until, JSON
        self._ended: OrderedDict[int, bytes] = OrderedDict()
        self._lock = threading.Lock()

    def live(self, mission_id: int) -> bytes | None:
        """A flying mission's detail, from memory (no I/O: fine on the event loop); None if it
        is not flying."""
        live = self.manager.live_mission(mission_id)
        if live is None:
            self._live.pop(mission_id, None)
            return None
        view, now = live.view, time.monotonic()  # a view is replaced whole, never changed
        cached = self._live.get(mission_id)
        if cached is not None and cached[0] is view and now < cached[1]:
            return cached[2]
        fields = self.manager.live_view(mission_id)  # with the vehicles' states as they are now
        if fields is None:
            return None
        body = encode_detail(fields)
        if len(self._live) > ENDED_KEPT:  # forget the missions that ended since
            self._live = {i: c for i, c in self._live.items() if self.manager.live_mission(i)}
        self._live[mission_id] = (view, now + VEHICLE_STATES_MAX_AGE_S, body)
        return body

    def stored(self, mission_id: int) -> bytes | None:
        """A mission that is not flying, from the store (blocking: call it in a worker thread);
        None if there is no such mission."""
        with self._lock:
            if (body := self._ended.get(mission_id)) is not None:
                self._ended.move_to_end(mission_id)
                return body
        # a mission that is not flying now has all of its end stored (the manager lets go of
        # it last), so what is read next is final if its state is
        settled = self.manager.live_mission(mission_id) is None
        found = self.store.detail(mission_id)
        if found is None:
            return None
        body = encode_detail(detail_fields(*found))
        if settled and found[0].state in TERMINAL_STATES:
            with self._lock:
                self._ended[mission_id] = body
                while len(self._ended) > ENDED_KEPT:
                    self._ended.popitem(last=False)
        return body
