"""Forwarding for other ground stations: every vehicle's MAVLink mirrored to UDP endpoints.

A forward target is ``udpout:HOST:PORT`` (HOST a name, an IPv4 address or a bracketed IPv6
address; PORT 1..65535), where QGroundControl or MAVProxy listens (``mavproxy.py --master
udpin:0.0.0.0:14550``; QGroundControl's default UDP link listens on 14550).

What goes out follows mavlink-router's routing rule: a broadcast message (no target system,
or target system 0) goes to every endpoint, an addressed one only to the endpoint where its
target system was seen. So everything a vehicle sends is forwarded, and of what the ground
station sends only its broadcasts (its HEARTBEAT): its commands and position targets are
addressed to the vehicle (they are in the tlog). Each frame travels in its own datagram,
from one socket per mission, so a listener sees the whole swarm on one link, one vehicle per
system id (give real vehicles distinct SYSID_THISMAV). Unlike mavlink-router the mirror is
watch-only: nothing an endpoint sends reaches a vehicle, so the policy stays the swarm's
only commander.
"""

from __future__ import annotations

import contextlib
import re
import socket
import threading
from typing import Annotated

from pydantic import AfterValidator, WithJsonSchema

from swarm_isac.mission.links.base import LinkError

FORWARD_FORM = "udpout:HOST:PORT"
FORWARD_HELP = (
    "accepted form: udpout:HOST:PORT (HOST a name, an IPv4 address or [IPv6 address], "
    "PORT 1..65535), e.g. udpout:127.0.0.1:14550"
)
_HOST = r"[A-Za-z0-9][A-Za-z0-9.\-]{0,252}|\[[0-9A-Fa-f:.]{2,45}\]"
_PORT = r"6553[0-5]|655[0-2][0-9]|65[0-4][0-9]{2}|6[0-4][0-9]{3}|[1-5][0-9]{4}|[1-9][0-9]{0,3}"
FORWARD_PATTERN = rf"^udpout:(?P<host>{_HOST}):(?P<port>{_PORT})$"
MAX_FORWARDS = 8


def parse_forward(text: str) -> tuple[str, int]:
    """``udpout:HOST:PORT`` -> (HOST without brackets, PORT); ValueError naming the form."""
    match = re.fullmatch(FORWARD_PATTERN, text) if isinstance(text, str) else None
    if match is None:
        raise ValueError(f"{text!r} is not a forward target; {FORWARD_HELP}")
    return match.group("host").strip("[]"), int(match.group("port"))


def check_forward(text: str) -> str:
    """The pydantic validator: ``text`` unchanged if it is a forward target."""
    parse_forward(text)
    return text


ForwardTarget = Annotated[
    str,
    AfterValidator(check_forward),
    WithJsonSchema(
        {
            "type": "string",
            "pattern": FORWARD_PATTERN.replace("?P<host>", "").replace("?P<port>", ""),
            "maxLength": 300,
            "description": f"an endpoint that receives a copy of the swarm's MAVLink: "
            f"{FORWARD_HELP}",
            "examples": ["udpout:127.0.0.1:14550"],
        }
    ),
]


class Forwarder:
    """A mission's forward endpoints, shared by the ``users`` taps of its vehicles.

    Resolves every target at once (LinkError names one that cannot be resolved); ``send``
    never raises (an endpoint that is down simply misses the datagram).
    """

    def __init__(self, targets: list[str], users: int) -> None:
        self.targets = list(targets)
        self._routes: list[tuple[socket.socket, tuple]] = []
        sockets: dict[int, socket.socket] = {}
        try:
            for target in self.targets:
                family, address = _resolve(target)
                if family not in sockets:
                    sockets[family] = socket.socket(family, socket.SOCK_DGRAM)
                self._routes.append((sockets[family], address))
        except LinkError:
            for sock in sockets.values():
                sock.close()
            raise
        self._sockets = list(sockets.values())
        self._users = users
        self._lock = threading.Lock()

    def send(self, frame: bytes) -> None:
        """One datagram holding ``frame`` to every endpoint."""
        for sock, address in self._routes:
            with contextlib.suppress(OSError):  # closed, unreachable, full: best effort
                sock.sendto(frame, address)

    def release(self) -> None:
        """One user is done; the last one closes the sockets."""
        with self._lock:
            self._users -= 1
            last = self._users == 0
        if last:
            self.close()

    def close(self) -> None:
        """Close the sockets now, whoever still uses them; idempotent."""
        self._routes = []
        for sock in self._sockets:
            sock.close()


def _resolve(target: str) -> tuple[int, tuple]:
    host, port = parse_forward(target)
    try:
        family, _, _, _, address = socket.getaddrinfo(host, port, type=socket.SOCK_DGRAM)[0]
    except (OSError, UnicodeError) as err:
        raise LinkError(f"forward {target}: cannot resolve {host}: {err}") from None
    return family, address
