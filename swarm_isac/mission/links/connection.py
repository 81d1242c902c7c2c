"""Vehicle connection strings: the forms the mavlink and mavsdk links open, checked alike by
the CLI (``swarm-isac mission --vehicle``) and the API (``vehicles``)."""

from __future__ import annotations

import re

_HOST = r"(?:[A-Za-z0-9][A-Za-z0-9.\-]{0,252}|\[[0-9A-Fa-f:.]{2,45}\])"
CONNECTION_PATTERN = (
    rf"^(?:(?:udpin|udpout|udp|udpbcast|tcp|tcpin):{_HOST}:[0-9]{{1,5}}"
    r"|/dev/[A-Za-z0-9._\-/]{1,100}(?:,[0-9]{1,7})?|COM[0-9]{1,3}(?:,[0-9]{1,7})?)$"
)
_CONNECTION = re.compile(CONNECTION_PATTERN)
_PORT = re.compile(r":([0-9]{1,5})$")
CONNECTION_FORMS = "udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT or /dev/ttyUSB0,57600"


def check_connection(text: str) -> str:
    """``text`` if it is a connection string of a form pymavlink opens (``CONNECTION_PATTERN``,
    said in words rather than as the regex) whose network port, if any, lies in 1..65535;
    else ValueError saying what it should look like."""
    if _CONNECTION.match(text) is None:  # anchored at both ends
        raise ValueError(
            f"{text!r} is not a connection string: it should look like {CONNECTION_FORMS} "
            "(e.g. udpout:127.0.0.1:14550)"
        )
    port = _PORT.search(text)
    if port and not 1 <= int(port.group(1)) <= 65535:
        raise ValueError(f"port {port.group(1)} is outside the allowed range 1..65535")
    return text
