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

The tracker is the forwarder's one other source (``TargetReports``): after each tracking
slot, every target's estimate goes out as ADSB_VEHICLE, so that QGroundControl and
MAVProxy draw the intruder on their maps beside the swarm (``mavproxy.py --master
udpin:0.0.0.0:14550 --load-module map,adsb``). With the EKF (and the IMM) every target it
holds counts as confirmed (one track per configured target, identity k for target k); with
the GM-PHD only its confirmed tracks go out, each under its label as identity (an empty
target slot holds a prior, not an intruder). What each field says:

- ICAO_address ``ADSB_ICAO_BASE + id`` (TGT1 = 0x003E00; id modulo 512, so that track
  labels stay in the block below): stable for the whole mission (for a track: while it
  lives) and the same in every copy, so a map shows one intruder each. The block
  0x000000-0x003FFF is allocated to no state (ICAO Annex 10, Vol. III), so no real
  transponder has the address; MAVProxy draws that block as a drone with its callsign.
- callsign ``TGT{id + 1}``: TGT1, TGT2, ...; emitter_type ADSB_EMITTER_TYPE_UAV.
- lat, lon, altitude (mm) from the estimate through ``frames.mission_to_geodetic``:
  altitude_type ADSB_ALTITUDE_TYPE_GEOMETRIC, in the datum of ``bs_geodetic`` (AMSL when it
  is given in AMSL, as the vehicles' GLOBAL_POSITION_INT is); never barometric.
- heading (cdeg, from north, clockwise) and hor_velocity (cm/s) from the horizontal
  velocity, heading flagged valid only at ``MIN_HEADING_SPEED_MPS`` or more; ver_velocity
  (cm/s, up positive, ADSB_FLAGS_VERTICAL_VELOCITY_VALID).
- tslc 0: the estimate is this slot's EKF update.
- No squawk (ADSB_FLAGS_VALID_SQUAWK clear, squawk 0): a non-cooperative target has no
  Mode A code, and every code means something to ATC (7400 lost-link UAV, 7777 military
  intercept, 1200/7000 VFR), so none can say "tracked, not broadcast". The address block,
  the TGT callsign and the UAV emitter type say it instead; ADSB_FLAGS_SIMULATED stays
  clear (the intruder may be real) and so does ADSB_FLAGS_SOURCE_UAT (no UAT receiver).

Who sends it: QGroundControl hands ADSB_VEHICLE to its traffic manager only from a system
id it flies as a vehicle (Vehicle::_mavlinkMessageReceived drops other system ids), and
MAVProxy's adsb module is not multi-vehicle (it sees its target system's messages only).
The ground station's own system id (255) would reach neither map. So each report goes out
once for every vehicle system whose autopilot (component 1) the forwarder relayed within
the last ``HEARD_WITHIN_S``, as that system's component ``MAV_COMP_ID_ADSB`` (156): the
role of an ADS-B receiver on the vehicle, with sequence numbers of its own, so that no
listener counts the autopilot's packets lost. A vehicle gone silent gets no more reports,
so that they cannot hide its loss from a listener (at most ``HEARD_WITHIN_S`` late).
"""

from __future__ import annotations

import contextlib
import logging
import math
import re
import socket
import threading
import time
from typing import Annotated

import numpy as np
from pydantic import AfterValidator, WithJsonSchema
from pymavlink.dialects.v20 import common as mavlink

from swarm_isac.mission.frames import Geodetic, mission_to_geodetic
from swarm_isac.mission.links.base import LinkError

LOG = logging.getLogger(__name__)
FORWARD_FORM = "udpout:HOST:PORT"
FORWARD_HELP = (
    "accepted form: udpout:HOST:PORT (HOST a name, an IPv4 address or [IPv6 address], "
    "PORT 1..65535), e.g. udpout:127.0.0.1:14550"
)
_HOST = r"[A-Za-z0-9][A-Za-z0-9.\-]{0,252}|\[[0-9A-Fa-f:.]{2,45}\]"
_PORT = r"6553[0-5]|655[0-2][0-9]|65[0-4][0-9]{2}|6[0-4][0-9]{3}|[1-5][0-9]{4}|[1-9][0-9]{0,3}"
FORWARD_PATTERN = rf"^udpout:(?P<host>{_HOST}):(?P<port>{_PORT})$"
MAX_FORWARDS = 8
GCS_SYSTEM_ID = 255  # the ground station's system id (links/mavlink.py, raw_bridge.py)
HEARD_WITHIN_S = 1.0  # wall s: a vehicle system heard this recently gets the target reports
ADSB_ICAO_BASE = 0x003E00  # target k's ICAO address is this + k (see the module docstring)
ADSB_ICAO_IDS = 0x000200  # ... for k modulo this: the addresses stay in the unallocated block
MIN_HEADING_SPEED_MPS = 0.1  # below this horizontal speed the heading is noise: not valid
ADSB_FLAGS = (
    mavlink.ADSB_FLAGS_VALID_COORDS
    | mavlink.ADSB_FLAGS_VALID_ALTITUDE
    | mavlink.ADSB_FLAGS_VALID_VELOCITY
    | mavlink.ADSB_FLAGS_VERTICAL_VELOCITY_VALID
    | mavlink.ADSB_FLAGS_VALID_CALLSIGN
)  # and ADSB_FLAGS_VALID_HEADING where the target moves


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
        self._heard: dict[int, float] = {}  # vehicle system id -> monotonic s last relayed

    def send(self, frame: bytes) -> None:
        """One datagram holding ``frame`` to every endpoint."""
        source = frame_source(frame)
        if source and source[1] == mavlink.MAV_COMP_ID_AUTOPILOT1 and source[0] != GCS_SYSTEM_ID:
            with self._lock:
                self._heard[source[0]] = time.monotonic()
        self._send(frame)

    def heard_systems(self, within_s: float = HEARD_WITHIN_S) -> list[int]:
        """The vehicle system ids whose autopilot this forwarder relayed within the last
        ``within_s`` wall s, ascending."""
        now = time.monotonic()
        with self._lock:
            return sorted(sysid for sysid, t in self._heard.items() if now - t <= within_s)

    def _send(self, frame: bytes) -> None:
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


def frame_source(frame: bytes) -> tuple[int, int] | None:
    """(system id, component id) of a MAVLink 1 or 2 frame; None for anything else."""
    if len(frame) >= 8 and frame[0] == 0xFD:  # v2: magic, len, incompat, compat, seq, sys, comp
        return frame[5], frame[6]
    if len(frame) >= 6 and frame[0] == 0xFE:  # v1: magic, len, seq, sys, comp
        return frame[3], frame[4]
    return None


def adsb_fields(
    geodetic: np.ndarray, velocity_enu_mps: np.ndarray, ids: np.ndarray | None = None
) -> list[dict]:
    """The ADSB_VEHICLE fields of K targets (module docstring), each as ``TGT{id+1}``.

    geodetic: (K, 3) [lat deg, lon deg, altitude m]; velocity_enu_mps: (K, 3) [east, north,
    up] m/s; ids: (K,) int >= 0 their identities (None: 0..K-1, target k). Returns one dict
    of the message's fields, in its units (degE7, mm, cdeg, cm/s) and clipped to their
    ranges, per target with a finite state (a diverged track is left out), in target order.
    """
    geodetic = np.asarray(geodetic, float)
    ids = np.arange(len(geodetic)) if ids is None else np.asarray(ids)
    fields = []
    for k, (lat, lon, alt), (ve, vn, vu) in zip(
        ids.tolist(), geodetic, np.asarray(velocity_enu_mps, float), strict=True
    ):
        if not all(map(math.isfinite, (lat, lon, alt, ve, vn, vu))):
            continue
        speed_mps = math.hypot(ve, vn)
        moving = speed_mps >= MIN_HEADING_SPEED_MPS
        heading_cdeg = round(math.degrees(math.atan2(ve, vn)) * 100.0) % 36000 if moving else 0
        fields.append(
            {
                "ICAO_address": ADSB_ICAO_BASE + k % ADSB_ICAO_IDS,
                "lat": round(lat * 1e7),
                "lon": round(lon * 1e7),
                "altitude_type": mavlink.ADSB_ALTITUDE_TYPE_GEOMETRIC,
                "altitude": max(-(2**31), min(round(alt * 1000.0), 2**31 - 1)),
                "heading": heading_cdeg,
                "hor_velocity": min(round(speed_mps * 100.0), 65534),
                "ver_velocity": max(-32767, min(round(vu * 100.0), 32767)),
                "callsign": f"TGT{k + 1}".encode(),
                "emitter_type": mavlink.ADSB_EMITTER_TYPE_UAV,
                "tslc": 0,
                "flags": ADSB_FLAGS | (mavlink.ADSB_FLAGS_VALID_HEADING if moving else 0),
                "squawk": 0,
            }
        )
    return fields


class TargetReports:
    """The tracker as the forwarder's second source: each slot's target estimates as
    ADSB_VEHICLE to the mission's forward endpoints (module docstring: fields, senders).

    bs_geodetic, bs_position_m: where the BS stands (lat deg, lon deg, altitude m) and in
    the mission frame (3,) m, as the SystemConfig gives them.
    """

    def __init__(self, bs_geodetic: Geodetic, bs_position_m: tuple[float, float, float]) -> None:
        self.bs_geodetic = bs_geodetic
        self.bs_position_m = bs_position_m
        self._senders: dict[int, mavlink.MAVLink] = {}  # per system: its sequence numbers

    def send(self, links: list, estimate: np.ndarray, ids: np.ndarray | None = None) -> int:
        """Report ``estimate`` (K, 6) [x, y, z m, vx, vy, vz m/s] mission ENU, identities
        ``ids`` (K,) (None: 0..K-1; ``adsb_fields``), through the forwarder of ``links``
        (that of their taps; none: nothing is sent). Returns the number of messages sent: K
        for each vehicle system heard. Never raises."""
        forwarder = links_forwarder(links)
        if forwarder is None:
            return 0
        try:
            frames = self._frames(forwarder.heard_systems(), np.asarray(estimate, float), ids)
        except Exception:  # noqa: BLE001 -- a map overlay never stops the mission
            LOG.exception("forward: the target reports were not encoded")
            return 0
        for frame in frames:
            forwarder.send(frame)
        return len(frames)

    def _frames(
        self, systems: list[int], estimate: np.ndarray, ids: np.ndarray | None
    ) -> list[bytes]:
        """One packed ADSB_VEHICLE per system and target with a finite estimate."""
        geodetic = mission_to_geodetic(estimate[:, :3], self.bs_geodetic, self.bs_position_m)
        reports = adsb_fields(geodetic, estimate[:, 3:6], ids)
        return [self._pack(system, report) for system in systems for report in reports]

    def _pack(self, system: int, report: dict) -> bytes:
        """One frame from ``system``'s ADS-B component, with that sender's next sequence."""
        if system not in self._senders:
            self._senders[system] = mavlink.MAVLink(
                None, srcSystem=system, srcComponent=mavlink.MAV_COMP_ID_ADSB
            )
        mav = self._senders[system]
        frame = mavlink.MAVLink_adsb_vehicle_message(**report).pack(mav)
        mav.seq = (mav.seq + 1) % 256  # what MAVLink.send does after packing
        return frame


def links_forwarder(links: list) -> Forwarder | None:
    """The forwarder that the links' taps share (``tap.make_taps``), None without one."""
    for link in links:
        tap = getattr(link, "tap", None)
        if tap is not None and tap.forwarder is not None:
            return tap.forwarder
    return None
