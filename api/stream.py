"""Live fan-out of mission messages to WebSocket subscribers.

The mission threads publish; each subscriber owns a bounded asyncio queue on the event loop
it was created on. A message is serialised once and handed to every queue thread-safely; a
subscriber too slow to keep up loses messages (counted, never blocking the mission).
"""

from __future__ import annotations

import asyncio
import contextlib
import threading
from collections.abc import Callable

CLOSED = None  # the end-of-stream marker put on a subscriber's queue
Message = tuple[int | None, str]  # (slot number or None for a state message, JSON text)


class Subscription:
    """One WebSocket's view of one mission."""

    def __init__(self, loop: asyncio.AbstractEventLoop, max_messages: int) -> None:
        self.loop = loop
        self.queue: asyncio.Queue[Message | None] = asyncio.Queue(max_messages)
        self.dropped = 0

    def _offer(
        self, message: Message | None, must_arrive: bool, on_drop: Callable[[], None]
    ) -> None:
        """Runs on the subscriber's loop; a ``must_arrive`` message evicts the oldest one."""
        if self.queue.full():
            self.dropped += 1
            on_drop()
            if not must_arrive:
                return
            self.queue.get_nowait()
        self.queue.put_nowait(message)


class Hub:
    """Subscribers per mission id; publish and close may be called from any thread."""

    def __init__(self, max_messages: int, on_drop: Callable[[], None]) -> None:
        self._max_messages = max_messages
        self._on_drop = on_drop
        self._lock = threading.Lock()
        self._open: dict[int, set[Subscription]] = {}

    def open(self, mission_id: int) -> None:
        """Accept subscribers for a mission that is starting."""
        with self._lock:
            self._open.setdefault(mission_id, set())

    def subscribe(self, mission_id: int, loop: asyncio.AbstractEventLoop) -> Subscription | None:
        """A new subscription, or None if the mission is not live (its history is stored)."""
        with self._lock:
            subscribers = self._open.get(mission_id)
            if subscribers is None:
                return None
            sub = Subscription(loop, self._max_messages)
            subscribers.add(sub)
            return sub

    def unsubscribe(self, mission_id: int, sub: Subscription) -> None:
        with self._lock:
            self._open.get(mission_id, set()).discard(sub)

    def subscriber_count(self) -> int:
        with self._lock:
            return sum(len(s) for s in self._open.values())

    def publish(self, mission_id: int, text: str, slot: int | None = None) -> None:
        with self._lock:
            subscribers = list(self._open.get(mission_id, ()))
        for sub in subscribers:
            self._deliver(sub, (slot, text), must_arrive=False)

    def close(self, mission_id: int, final_text: str) -> None:
        """Send the final message and the end marker; the mission takes no new subscribers."""
        with self._lock:
            subscribers = self._open.pop(mission_id, set())
        for sub in subscribers:
            self._deliver(sub, (None, final_text), must_arrive=True)
            self._deliver(sub, CLOSED, must_arrive=True)

    def _deliver(self, sub: Subscription, message: Message | None, must_arrive: bool) -> None:
        with contextlib.suppress(RuntimeError):  # a closed loop: nobody is listening
            sub.loop.call_soon_threadsafe(sub._offer, message, must_arrive, self._on_drop)
