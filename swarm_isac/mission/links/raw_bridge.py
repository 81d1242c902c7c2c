"""MAVSDK over a transport of our own, so that its MAVLink bytes pass a ``FrameTap``.

MAVSDK 4 keeps the bytes of its own connections (``udpout://``, ``serial://``) inside its
C++ core, where no tlog or forwarder can see them. Its ``raw://`` connection instead hands
every outgoing frame to a callback and takes incoming bytes from ``pass_received_raw_bytes``.
``RawBridge`` opens the vehicle with pymavlink (any pymavlink connection string: UDP, TCP,
serial) and pumps the bytes both ways unchanged, one reader thread per vehicle; a copy of
each frame, split with pymavlink's parser, goes to the tap.
"""

from __future__ import annotations

import os
import threading
import time

os.environ.setdefault("MAVLINK20", "1")  # as in mavlink.py: before pymavlink's first import
from mavsdk import ConnectionResult, Mavsdk  # noqa: E402
from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import ardupilotmega as mavlink2  # noqa: E402

from swarm_isac.mission.links.base import LinkError  # noqa: E402
from swarm_isac.mission.links.tap import FrameTap, is_broadcast  # noqa: E402

RAW_URL = "raw://"
READ_BYTES = 4096
POLL_S = 0.1  # wall s a reader waits for bytes before checking for close
JOIN_TIMEOUT_S = 5.0  # wall s close() waits for the reader to leave MAVSDK
MARKERS = (bytes([mavlink2.PROTOCOL_MARKER_V2]), bytes([mavlink2.PROTOCOL_MARKER_V1]))


class FrameSplitter:
    """Bytes -> whole MAVLink frames (pymavlink's parser; corrupt bytes are dropped).

    ``datagrams``: each chunk fed is one datagram holding whole frames, so a frame that a
    datagram cut short is dropped when the next datagram starts a frame (as the mavlink link
    does, ``resync_at_datagrams``).
    """

    def __init__(self, datagrams: bool) -> None:
        self._mav = mavlink2.MAVLink(None)
        self._mav.robust_parsing = True
        self._datagrams = datagrams

    def feed(self, data: bytes) -> list:
        """The messages completed by ``data`` (``get_msgbuf()`` is each one's frame)."""
        mav = self._mav
        if self._datagrams and data[:1] in MARKERS and 0 < mav.buf_len() < mav.expected_length:
            mav.buf, mav.buf_index = bytearray(), 0
        return [m for m in mav.parse_buffer(data) or [] if m.get_type() != "BAD_DATA"]


class RawBridge:
    """Carries one ``Mavsdk`` instance's MAVLink over ``connection`` (pymavlink form).

    Open it before waiting for the autopilot; close it before destroying the ``Mavsdk``
    instance (after ``close`` no bytes are passed to it). LinkError if the connection
    cannot be opened.
    """

    def __init__(self, sdk: Mavsdk, connection: str, tap: FrameTap) -> None:
        self.connection = connection
        self._sdk = sdk
        self._tap = tap
        try:
            self._conn = mavutil.mavlink_connection(connection, source_system=255)
        except Exception as err:  # pymavlink raises OSError, ValueError, SerialException...
            raise LinkError(f"{connection}: cannot open: {err}") from None
        datagrams = isinstance(self._conn, mavutil.mavudp)
        self._incoming = FrameSplitter(datagrams)
        self._outgoing = FrameSplitter(datagrams=True)  # MAVSDK hands over one frame a call
        self._lock = threading.Lock()  # guards the outgoing side (MAVSDK's threads) and close
        self._closed = False
        result = sdk.add_any_connection(RAW_URL)  # before subscribing, or MAVSDK logs a warning
        if result != ConnectionResult.SUCCESS:
            self._conn.close()
            raise LinkError(f"{connection}: MAVSDK refused its raw connection: {result.name}")
        sdk.subscribe_raw_bytes_to_be_sent(self._send)
        self._reader = threading.Thread(target=self._read, name=f"mavsdk {connection}", daemon=True)
        self._reader.start()

    def _send(self, data: bytes) -> None:
        """MAVSDK's outgoing bytes (from its own thread): to the vehicle, then to the tap."""
        with self._lock:  # MAVSDK may call from more than one thread; the splitter is not shared
            if self._closed:
                return
            try:
                self._conn.write(data)
            except OSError:
                return  # the link is down; MAVSDK's timeouts report it
            for msg in self._outgoing.feed(data):
                self._tap.sent(msg.get_msgbuf(), is_broadcast(msg))

    def _read(self) -> None:
        while not self._closed:
            try:
                if not self._conn.select(POLL_S):
                    continue
                data = self._conn.recv(READ_BYTES)
                if not data:
                    continue
                data = bytes(data)
                if self._closed:  # close() waits for this thread before the Mavsdk goes
                    return
                # no lock held here: MAVSDK may send (call _send) from inside this call
                self._sdk.pass_received_raw_bytes(data)
                for msg in self._incoming.feed(data):
                    self._tap.received(msg.get_msgbuf())
            except Exception:  # noqa: BLE001 -- garbage or a hiccup never stops the reader
                time.sleep(0.001)

    def close(self) -> None:
        """Stop passing bytes (before the Mavsdk instance goes) and close the connection."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
        self._reader.join(timeout=JOIN_TIMEOUT_S)
        self._conn.close()
