"""MAVLink telemetry logs (``.tlog``), the format MAVProxy and QGroundControl write.

A tlog is a flat sequence of records, one per MAVLink frame: an 8-byte big-endian unsigned
timestamp in microseconds since the Unix epoch, then the frame's raw bytes (MAVLink 1 or 2,
signature included). MAVProxy keeps a link number in the timestamp's two low bits; they are
0 here. ``pymavlink.mavutil.mavlink_connection(path)`` replays one.

A mission writes one file per vehicle, ``vehicle-I.tlog`` (I = the vehicle's index in the
mission, from 0), next to its ``telemetry.csv``: every frame received on that vehicle's link
and every frame the ground station sent on it, in the order they passed, with non-decreasing
timestamps. One file per vehicle rather than one for the swarm, because vehicles may share a
system id (ArduPilot SITL copters all are SYSID_THISMAV 1 unless told otherwise), and so that
the ground station's own frames (system 255) in a file belong to that one vehicle's link.
"""

from __future__ import annotations

import logging
import re
import struct
import threading
import time
from pathlib import Path

LOG = logging.getLogger(__name__)
TLOG_GLOB = "vehicle-*.tlog"
TLOG_NAME = re.compile(r"vehicle-(\d+)\.tlog")
FLUSH_INTERVAL_S = 1.0  # wall s between writes to disk (a log read mid-mission is this fresh)


def tlog_name(index: int) -> str:
    """The file name of vehicle ``index``'s log: ``vehicle-INDEX.tlog``."""
    return f"vehicle-{index}.tlog"


def find_tlogs(folder: Path) -> dict[int, Path]:
    """The vehicle logs in ``folder``, by vehicle index (empty if there are none)."""
    if not folder.is_dir():
        return {}
    found = {}
    for path in folder.glob(TLOG_GLOB):
        match = TLOG_NAME.fullmatch(path.name)
        if match and path.is_file():
            found[int(match.group(1))] = path
    return dict(sorted(found.items()))


def remove_tlogs(folder: Path) -> None:
    """Delete the vehicle logs a previous mission left in ``folder`` (a reused --out)."""
    for path in find_tlogs(folder).values():
        path.unlink(missing_ok=True)


def tlog_record(usec: int, frame: bytes) -> bytes:
    """One record: the timestamp (us since the epoch, low two bits cleared) and the frame."""
    return struct.pack(">Q", usec & ~3) + bytes(frame)


class TlogWriter:
    """Appends frames to one tlog; thread-safe (a link's receiver and its senders share it).

    Records are buffered and written whole every ``FLUSH_INTERVAL_S`` and on ``close``, so
    the file always ends at a record boundary. A write error (a full disk) stops the log
    with one warning; it never disturbs the link.
    """

    def __init__(self, path: Path, clock=time.time) -> None:
        """``clock``: wall-clock seconds since the Unix epoch (``time.time``)."""
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self._clock = clock
        self._file = open(path, "wb", buffering=0)  # noqa: SIM115 -- closed by close()
        self._buffer = bytearray()
        self._lock = threading.Lock()
        self._last_usec = 0
        self._flushed_at = time.monotonic()
        self.frames = 0

    def write(self, frame: bytes) -> None:
        """Log ``frame`` stamped now (never earlier than the previous record)."""
        with self._lock:
            if self._file is None:
                return
            usec = max(int(self._clock() * 1e6) & ~3, self._last_usec)
            self._last_usec = usec
            self._buffer += tlog_record(usec, frame)
            self.frames += 1
            if time.monotonic() - self._flushed_at >= FLUSH_INTERVAL_S:
                self._flush()

    def _flush(self) -> None:
        self._flushed_at = time.monotonic()
        if not self._buffer:
            return
        data, self._buffer = memoryview(bytes(self._buffer)), bytearray()
        try:
            while data:
                data = data[self._file.write(data) :]
        except OSError as err:
            LOG.warning("flight log %s stopped: %s", self.path, err)
            self._file.close()
            self._file = None

    def close(self) -> None:
        """Write what is buffered and close; idempotent."""
        with self._lock:
            if self._file is None:
                return
            self._flush()
            if self._file is not None:
                self._file.close()
                self._file = None
