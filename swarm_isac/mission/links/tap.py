"""What a link does with its MAVLink frames besides flying: ``FrameTap`` logs each one to the
vehicle's tlog (``tlog.py``) and mirrors it to the forward endpoints (``forward.py``).

The ``mavlink`` link attaches a tap to its pymavlink parser and sender; the ``mavsdk`` link
carries MAVSDK's bytes over a transport of its own (``raw_bridge.py``) so that they pass
through a tap too. The ``kinematic`` link has no MAVLink and no tap; neither has a
``mavsdk`` vehicle given as a MAVSDK URL (``serial:///dev/ttyS1:921600``), whose bytes stay
inside MAVSDK.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import TYPE_CHECKING

from swarm_isac.mission.links.base import LinkError
from swarm_isac.mission.links.forward import Forwarder
from swarm_isac.mission.links.tlog import TlogWriter, remove_tlogs, tlog_name

if TYPE_CHECKING:
    from swarm_isac.mission.spec import MissionSpec

LOG = logging.getLogger(__name__)


def is_broadcast(msg) -> bool:
    """A message without a target system, or addressed to system 0 (mavlink-router's rule)."""
    return not getattr(msg, "target_system", 0)


class FrameTap:
    """One vehicle's frames -> its tlog (both directions) and the forwarder (see forward.py).

    Called from the link's threads; never raises into them.
    """

    def __init__(self, tlog: TlogWriter | None, forwarder: Forwarder | None) -> None:
        self.tlog = tlog
        self.forwarder = forwarder
        self._closed = False

    def received(self, frame: bytes) -> None:
        """A frame that arrived from the vehicle's side."""
        if self._closed:
            return
        if self.tlog is not None:
            self.tlog.write(frame)
        if self.forwarder is not None:
            self.forwarder.send(frame)

    def sent(self, frame: bytes, broadcast: bool) -> None:
        """A frame the ground station sent; forwarded only if ``broadcast``."""
        if self._closed:
            return
        if self.tlog is not None:
            self.tlog.write(frame)
        if broadcast and self.forwarder is not None:
            self.forwarder.send(frame)

    def attach(self, mav) -> None:
        """Tap a pymavlink ``MAVLink`` object: every frame it parses and every one it sends."""
        mav.set_callback(self._on_parsed)
        mav.set_send_callback(self._on_sent)

    def _on_parsed(self, msg) -> None:
        try:
            if msg.get_type() != "BAD_DATA":
                self.received(msg.get_msgbuf())
        except Exception:  # noqa: BLE001 -- logging must never stop the receiver
            LOG.exception("flight log / forward: a received frame was not tapped")

    def _on_sent(self, msg) -> None:
        try:
            self.sent(msg.get_msgbuf(), is_broadcast(msg))
        except Exception:  # noqa: BLE001 -- logging must never stop a command
            LOG.exception("flight log / forward: a sent frame was not tapped")

    def close(self) -> None:
        """Close the tlog and release the forwarder; idempotent."""
        if self._closed:
            return
        self._closed = True
        if self.tlog is not None:
            self.tlog.close()
        if self.forwarder is not None:
            self.forwarder.release()


def tappable(link: str, connection: str) -> bool:
    """Whether a vehicle's bytes pass through Python, so that a tap can see them."""
    return link == "mavlink" or (link == "mavsdk" and "://" not in connection)


def make_taps(spec: MissionSpec, log_dir: Path | None) -> list[FrameTap | None]:
    """One tap per vehicle (None where there is nothing to log or forward): a tlog in
    ``log_dir`` (None: no logs; the logs a previous mission left there are removed first)
    and the mission's ``forward`` endpoints, if any. LinkError names what cannot be opened."""
    if log_dir is not None:
        remove_tlogs(log_dir)  # a reused output folder: no stale vehicle logs
    tapped = [tappable(spec.link, conn) for conn in spec.vehicles]
    users = sum(tapped)
    forwarder = Forwarder(spec.forward, users) if spec.forward and users else None
    taps: list[FrameTap | None] = []
    for i, ok in enumerate(tapped):
        if not ok or (log_dir is None and forwarder is None):
            taps.append(None)
            continue
        try:
            tlog = TlogWriter(log_dir / tlog_name(i)) if log_dir is not None else None
        except OSError as err:
            for tap in taps:
                if tap is not None:
                    tap.close()
            if forwarder is not None:
                forwarder.close()
            raise LinkError(f"flight log {log_dir / tlog_name(i)}: cannot write: {err}") from None
        taps.append(FrameTap(tlog, forwarder))
    return taps
