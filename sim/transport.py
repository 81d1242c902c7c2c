"""The stub vehicle's radio: a UDP or TCP server socket on loopback, or a serial line (a
pseudo-terminal), with fault injection.

UDP: the vehicle binds HOST:PORT and answers every address that has sent it something (the
ground station connects with ``udpout:HOST:PORT``). TCP: it listens and serves the latest
client (``tcp:HOST:PORT``). Port 0 picks a free port; ``port`` tells which. Serial: the
vehicle holds the master side of a raw pseudo-terminal and the ground station opens its
``device`` (``/dev/pts/N,57600``) as it would a telemetry radio's serial port; a byte
stream with no packet boundaries, as on a real UART.
"""

from __future__ import annotations

import heapq
import itertools
import os
import random
import select
import socket
import time
import tty
from dataclasses import dataclass


@dataclass(frozen=True)
class Faults:
    """What can go wrong with a stub vehicle (all off by default).

    loss: probability that any one packet, in either direction, is dropped; latency_s: delay
    (wall) added to every packet the vehicle sends; garbage: probability that a sent packet is
    followed by random bytes or a truncated copy of itself; refuse_arm: the pre-arm failure
    the vehicle reports instead of arming; die_after_s: the vehicle process dies (no goodbye)
    this many wall seconds after it arms; lose_first_ack: the COMMAND_ACK of the first
    command with this id (e.g. 22, MAV_CMD_NAV_TAKEOFF) is lost, so that the ground station
    resends it.
    """

    loss: float = 0.0
    latency_s: float = 0.0
    garbage: float = 0.0
    refuse_arm: str | None = None
    die_after_s: float | None = None
    lose_first_ack: int | None = None


class StubTransport:
    """Non-blocking datagram/stream server with loss, latency and garbage injection."""

    def __init__(self, kind: str, host: str, port: int, faults: Faults, seed: int = 0) -> None:
        self.kind = kind
        self.faults = faults
        self.rng = random.Random(seed)
        self._queue: list[tuple[float, int, bytes]] = []
        self._order = itertools.count()
        self._peers: list[tuple[str, int]] = []
        self._client: socket.socket | None = None
        self.new_peer = False  # set when a ground station first appears; the vehicle clears it
        self.port, self.device = 0, ""
        if kind == "serial":
            self._master, self._slave = os.openpty()
            tty.setraw(self._slave)  # no echo, no line discipline: bytes as a UART moves them
            os.set_blocking(self._master, False)
            self.device = os.ttyname(self._slave)
            self._heard = False
            return
        if kind == "udp":
            self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        elif kind == "tcp":
            self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        else:
            raise ValueError(f"transport: {kind!r} is not one of udp, tcp, serial")
        self.sock.bind((host, port))
        if kind == "tcp":
            self.sock.listen(4)
        self.sock.setblocking(False)
        self.port = self.sock.getsockname()[1]

    @property
    def address(self) -> str:
        """What the ground station opens: the port (UDP, TCP) or the serial device."""
        return self.device or str(self.port)

    def wait(self, timeout_s: float) -> None:
        """Block until input arrives or ``timeout_s`` passes."""
        if self.kind == "serial":
            select.select([self._master], [], [], max(timeout_s, 0.0))
            return
        socks = [self.sock] + ([self._client] if self._client else [])
        select.select(socks, [], [], max(timeout_s, 0.0))

    def receive(self) -> list[bytes]:
        """Everything that has arrived (after loss injection)."""
        chunks: list[bytes] = []
        if self.kind == "serial":
            while True:
                try:
                    data = os.read(self._master, 65535)
                except OSError:  # nothing to read (BlockingIOError) or the line is gone
                    break
                if not data:
                    break
                chunks.append(data)
            if chunks and not self._heard:
                self._heard = self.new_peer = True
        elif self.kind == "udp":
            while True:
                try:
                    data, addr = self.sock.recvfrom(65535)
                except (BlockingIOError, ConnectionError):
                    break
                if addr not in self._peers:
                    self._peers = [*self._peers[-3:], addr]
                    self.new_peer = True
                chunks.append(data)
        else:
            self._accept()
            while self._client is not None:
                try:
                    data = self._client.recv(65535)
                except BlockingIOError:
                    break
                except OSError:
                    data = b""
                if not data:
                    self._client.close()
                    self._client = None
                    break
                chunks.append(data)
        return [c for c in chunks if self.rng.random() >= self.faults.loss]

    def _accept(self) -> None:
        try:
            client, _ = self.sock.accept()
        except BlockingIOError:
            return
        if self._client is not None:
            self._client.close()
        client.setblocking(False)
        client.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._client = client
        self.new_peer = True

    def write(self, packet: bytes) -> None:
        """Queue one packet (the pymavlink ``file`` interface)."""
        f = self.faults
        if self.rng.random() < f.loss:
            return
        packets = [bytes(packet)]
        if f.garbage and self.rng.random() < f.garbage:
            if self.rng.random() < 0.5:
                packets.append(self.rng.randbytes(self.rng.randint(1, 64)))
            else:
                packets.append(bytes(packet[: self.rng.randint(1, max(1, len(packet) - 1))]))
        due = time.monotonic() + f.latency_s
        for p in packets:
            heapq.heappush(self._queue, (due, next(self._order), p))
        if not f.latency_s:
            self.flush()

    def flush(self) -> None:
        """Send every queued packet that is due."""
        now = time.monotonic()
        while self._queue and self._queue[0][0] <= now:
            _, _, packet = heapq.heappop(self._queue)
            self._raw_send(packet)

    def _raw_send(self, packet: bytes) -> None:
        try:
            if self.kind == "serial":
                os.write(self._master, packet)  # a full line buffer drops it, as a UART does
            elif self.kind == "udp":
                for addr in self._peers:
                    self.sock.sendto(packet, addr)
            elif self._client is not None:
                self._client.sendall(packet)
        except OSError:
            pass  # a peer that went away; the radio does not care

    def close(self) -> None:
        if self.kind == "serial":
            os.close(self._master)
            os.close(self._slave)
            return
        if self._client is not None:
            self._client.close()
        self.sock.close()
