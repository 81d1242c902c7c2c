"""A frame cut short by the end of its UDP datagram must not swallow the next datagram; any
message from the vehicle counts as hearing it."""

from __future__ import annotations

import socket
import time

from pymavlink import mavutil

from swarm_isac.mission.links.mavlink import MavlinkLink, mavlink, resync_at_datagrams


def _frames() -> tuple[bytes, bytes]:
    """(a SYS_STATUS frame, a COMMAND_ACK frame) as a vehicle would send them."""
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    status = mavlink.MAVLink_sys_status_message(0, 0, 0, 500, 12000, -1, 80, 0, 0, 0, 0, 0, 0)
    ack = mavlink.MAVLink_command_ack_message(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0)
    return bytes(status.pack(mav)), bytes(ack.pack(mav))


def _received_types(resync: bool, cut: int) -> list[str]:
    conn = mavutil.mavlink_connection("udpin:127.0.0.1:0", dialect="ardupilotmega")
    if resync:
        resync_at_datagrams(conn)
    port = conn.port.getsockname()[1]
    status, ack = _frames()
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as radio:
        for datagram in (status, status[:cut], ack, status):  # the 2nd one is cut short
            radio.sendto(datagram, ("127.0.0.1", port))
    types, deadline = [], time.monotonic() + 2.0
    while time.monotonic() < deadline and types.count("SYS_STATUS") < 2:
        msg = conn.recv_match(blocking=True, timeout=0.1)
        if msg is not None and msg.get_type() != "BAD_DATA":
            types.append(msg.get_type())
    conn.close()
    return types


def test_pymavlink_alone_loses_the_datagram_after_a_truncated_frame():
    """The control: without the resync the ACK is eaten (why the link needs it)."""
    assert "COMMAND_ACK" not in _received_types(resync=False, cut=10)


def test_resync_keeps_every_whole_frame_whatever_the_cut():
    status, _ = _frames()
    for cut in range(1, len(status)):
        assert _received_types(resync=True, cut=cut) == ["SYS_STATUS", "COMMAND_ACK", "SYS_STATUS"]


def test_any_message_from_the_vehicle_shows_it_is_alive():
    """On a lossy radio the 1 Hz HEARTBEATs may all be lost for seconds while telemetry
    still arrives: the link counts the vehicle as heard by any message of its system."""
    vehicle, stranger = mavlink.MAVLink(None, srcSystem=1), mavlink.MAVLink(None, srcSystem=7)
    parser = mavlink.MAVLink(None)

    def received(msg, sender):
        return parser.parse_char(bytes(msg.pack(sender)))

    heartbeat = mavlink.MAVLink_heartbeat_message(
        mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 4, 0, 3
    )
    attitude = mavlink.MAVLink_attitude_message(0, 0, 0, 0, 0, 0, 0)
    link = MavlinkLink("udpout:127.0.0.1:9")
    link._handle(received(heartbeat, vehicle))
    first = link.state().last_heartbeat
    time.sleep(0.01)
    link._handle(received(attitude, stranger))
    assert link.state().last_heartbeat == first  # another system says nothing about ours
    link._handle(received(attitude, vehicle))
    assert link.state().last_heartbeat > first
