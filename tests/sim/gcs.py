"""A bare pymavlink ground station for poking stub vehicles message by message."""

from __future__ import annotations

import os
import time

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

mavlink = mavutil.mavlink


class Gcs:
    def __init__(self, connection: str, key: bytes | None = None, heartbeat: bool = True) -> None:
        self.conn = mavutil.mavlink_connection(
            connection, source_system=250, dialect="ardupilotmega"
        )
        if key is not None:
            # sign what we send; hear the vehicle whatever its key (to test a wrong one)
            self.conn.setup_signing(
                key, sign_outgoing=True, allow_unsigned_callback=lambda *_: True
            )
        self.heartbeat = heartbeat
        self.texts: list[str] = []  # every STATUSTEXT seen
        self.beat()
        self.hb = self.wait("HEARTBEAT", timeout=10.0)
        assert self.hb is not None, "no heartbeat from the stub"
        self.sysid = self.hb.get_srcSystem()

    def beat(self) -> None:
        self.conn.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)

    def wait(self, kind: str, cond=lambda m: True, timeout: float = 5.0):
        """The first message of type ``kind`` meeting ``cond`` within ``timeout`` s, or None."""
        deadline = time.monotonic() + timeout
        last_beat = time.monotonic()
        while time.monotonic() < deadline:
            if self.heartbeat and time.monotonic() - last_beat > 0.5:
                self.beat()
                last_beat = time.monotonic()
            msg = self.conn.recv_match(blocking=True, timeout=0.1)
            if msg is None:
                continue
            if msg.get_type() == "STATUSTEXT":
                self.texts.append(msg.text)
            if msg.get_type() == kind and cond(msg):
                return msg
        return None

    def drain(self) -> None:
        """Drop what queued up while this GCS was not reading (a full socket buffer drops the
        answers that come next, and the queue holds stale state)."""
        drain(self.conn)

    def send_command(self, cmd: int, *params: float, confirmation: int = 0) -> None:
        p = [*params, *[0.0] * (7 - len(params))]
        self.conn.mav.command_long_send(self.sysid, 1, cmd, confirmation, *p)

    def command(self, cmd: int, *params: float, timeout: float = 3.0, confirmation: int = 0):
        """Send a COMMAND_LONG; its COMMAND_ACK result (None: no answer)."""
        self.send_command(cmd, *params, confirmation=confirmation)
        ack = self.wait("COMMAND_ACK", lambda m: m.command == cmd, timeout)
        return None if ack is None else ack.result

    def set_mode(self, custom_mode: float, sub: float = 0.0) -> int | None:
        return self.command(mavlink.MAV_CMD_DO_SET_MODE, 1, custom_mode, sub)

    def target(self, n: float, e: float, d: float, mask: int = 0x0DF8, vel=(0.0, 0.0, 0.0),
               frame: int = mavlink.MAV_FRAME_LOCAL_NED) -> None:  # fmt: skip
        self.conn.mav.set_position_target_local_ned_send(
            0, self.sysid, 1, frame, mask, n, e, d, *vel, 0, 0, 0, 0, 0
        )

    def position(self, timeout: float = 2.0):
        return self.wait("LOCAL_POSITION_NED", timeout=timeout)

    def close(self) -> None:
        self.conn.close()


def drain(conn) -> None:
    """Read away every message queued on a pymavlink connection (stale state, and answers
    that a full socket buffer would otherwise drop)."""
    while conn.recv_match(blocking=False) is not None:
        pass
