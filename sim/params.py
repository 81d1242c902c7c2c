"""What a stub vehicle answers to the other ground stations' housekeeping: the parameter
protocol, the mission protocol (an empty list) and MAVFTP (a NAK, so that clients fall back
to the parameter protocol at once).

Parameters are the autopilot's own names, units and defaults (ArduCopter 4.x: cm, cm/s, ms;
PX4: s), only those whose behaviour the stub implements; a PARAM_SET takes effect at once
and is echoed by PARAM_VALUE. Integer parameters travel C-cast in the float field as
ArduPilot sends them; the PX4 table holds floats only, whose encoding is the same either way.
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink

INT8, INT16 = mavlink.MAV_PARAM_TYPE_INT8, mavlink.MAV_PARAM_TYPE_INT16
INT32, REAL32 = mavlink.MAV_PARAM_TYPE_INT32, mavlink.MAV_PARAM_TYPE_REAL32
INT_RANGES = {INT8: (-128, 127), INT16: (-32768, 32767), INT32: (-(2**31), 2**31 - 1)}


@dataclass(frozen=True)
class Param:
    default: float
    kind: int  # MAV_PARAM_TYPE_*


# ArduCopter 4.x defaults (ArduCopter/Parameters.cpp, AC_WPNav, AC_Fence): what the stub does
ARDUCOPTER = {
    "SYSID_THISMAV": Param(1, INT16),
    "ARMING_CHECK": Param(1, INT32),
    "DISARM_DELAY": Param(10, INT8),  # s armed on the ground before an auto-disarm; 0 = never
    "WPNAV_SPEED": Param(1000.0, REAL32),  # cm/s horizontal
    "WPNAV_SPEED_UP": Param(250.0, REAL32),  # cm/s climb (take-off, RTL climb, targets)
    "WPNAV_SPEED_DN": Param(150.0, REAL32),  # cm/s descent
    "LAND_SPEED": Param(50, INT16),  # cm/s final descent, below LAND_ALT_LOW
    "LAND_SPEED_HIGH": Param(0, INT16),  # cm/s descent above LAND_ALT_LOW; 0 = WPNAV_SPEED_DN
    "LAND_ALT_LOW": Param(1000, INT16),  # cm
    "RTL_ALT": Param(1500, INT32),  # cm: RTL climbs to at least this, then flies home
    "RTL_SPEED": Param(0, INT16),  # cm/s home; 0 = WPNAV_SPEED
    "RTL_LOIT_TIME": Param(5000, INT32),  # ms hover above home before landing
    "FS_GCS_ENABLE": Param(1, INT8),  # 1 = RTL on GCS heartbeat loss (the stub's default)
    "FS_GCS_TIMEOUT": Param(5.0, REAL32),  # s
    "FENCE_ENABLE": Param(0, INT8),
    "FS_EKF_ACTION": Param(1, INT8),  # EKF failsafe: 0 report, 1 LAND, 2 ALT_HOLD (LAND here)
    "BATT_LOW_VOLT": Param(10.5, REAL32),  # V: the low-battery failsafe threshold; 0 = off
    "BATT_LOW_TIMER": Param(10, INT8),  # s under BATT_LOW_VOLT before the failsafe
    "BATT_FS_LOW_ACT": Param(0, INT8),  # 0 = warn only, 1 = LAND, 2 = RTL, 3/4 = SmartRTL (RTL)
    # SITL's simulation parameters, by which faults are injected
    "SIM_GPS1_ENABLE": Param(1, INT8),  # 0: the GPS goes silent
    "SIM_BATT_VOLTAGE": Param(12.6, REAL32),  # V the battery reads
    "SIM_WIND_SPD": Param(0.0, REAL32),  # m/s steady wind (sim.wind)
    "SIM_WIND_DIR": Param(180.0, REAL32),  # deg the wind comes from
    "SIM_WIND_TURB": Param(0.0, REAL32),  # m/s gust standard deviation
    "SIM_WIND_TC": Param(5.0, REAL32),  # s gust time constant
}
# PX4 (commander, navigator, mc_pos_control) as PX4 SIH ran them
PX4 = {
    "COM_DISARM_PRFLT": Param(10.0, REAL32),  # s armed before take-off; <= 0 = never
    "COM_DISARM_LAND": Param(2.0, REAL32),  # s after touchdown; <= 0 = never
    "COM_OF_LOSS_T": Param(1.0, REAL32),  # s without offboard setpoints before the failsafe
    "MIS_TAKEOFF_ALT": Param(2.5, REAL32),  # m above home, a NAV_TAKEOFF without altitude
    "RTL_RETURN_ALT": Param(30.0, REAL32),  # m above home RTL climbs to (PX4 SIH's value)
    "MPC_LAND_SPEED": Param(0.7, REAL32),  # m/s final descent
}
TABLES = {"ardupilot": ARDUCOPTER, "px4": PX4}


class ParamStore:
    """The vehicle's parameters: ``store["DISARM_DELAY"]``; ``handle(msg)`` answers the
    protocol; ``on_change(name, value)`` runs after every accepted PARAM_SET."""

    def __init__(self, mav: mavlink.MAVLink, flavour: str, overrides: dict[str, float] | None,
                 on_change: Callable[[str, float], None] = lambda *_: None) -> None:  # fmt: skip
        self.mav, self.on_change = mav, on_change
        self.table = TABLES[flavour]
        self.names = list(self.table)
        self.values = {name: float(p.default) for name, p in self.table.items()}
        if "SYSID_THISMAV" in self.values:
            self.values["SYSID_THISMAV"] = float(mav.srcSystem)
        for name, value in (overrides or {}).items():
            if name not in self.table:
                raise ValueError(f"param: {name!r} is not one of {', '.join(self.names)}")
            self.values[name] = self._coerce(name, value)

    def __getitem__(self, name: str) -> float:
        return self.values[name]

    def _coerce(self, name: str, value: float) -> float:
        kind = self.table[name].kind
        if kind in INT_RANGES:
            lo, hi = INT_RANGES[kind]
            return float(min(max(round(value), lo), hi))
        return float(struct.unpack("<f", struct.pack("<f", value))[0])

    def send(self, index: int) -> None:
        name = self.names[index]
        self.mav.param_value_send(name.encode(), self.values[name], self.table[name].kind,
                                  len(self.names), index)  # fmt: skip

    def handle(self, msg) -> bool:
        """Answer a PARAM_* message; False if ``msg`` is something else."""
        kind = msg.get_type()
        if kind == "PARAM_REQUEST_LIST":
            for i in range(len(self.names)):
                self.send(i)
        elif kind == "PARAM_REQUEST_READ":
            if 0 <= msg.param_index < len(self.names):
                self.send(msg.param_index)
            elif msg.param_index < 0 and msg.param_id in self.table:
                self.send(self.names.index(msg.param_id))
        elif kind == "PARAM_SET":
            if msg.param_id in self.table:  # an unknown name is ignored, as ArduPilot does
                self.values[msg.param_id] = self._coerce(msg.param_id, msg.param_value)
                self.on_change(msg.param_id, self.values[msg.param_id])
                self.send(self.names.index(msg.param_id))
        else:
            return False
        return True


FTP_NAK, FTP_ERR_FAIL, FTP_ERR_FILE_NOT_FOUND = 129, 1, 10  # MAVFTP opcode Nak; error codes
FTP_FILE_OPS = {3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15}  # list, open, read, ..., burst read


def answer_housekeeping(mav: mavlink.MAVLink, msg) -> bool:
    """The mission protocol (every list empty) and MAVFTP (every request NAKed); False if
    ``msg`` is neither."""
    kind = msg.get_type()
    if kind == "MISSION_REQUEST_LIST":
        mav.mission_count_send(msg.get_srcSystem(), msg.get_srcComponent(), 0,
                               getattr(msg, "mission_type", 0))  # fmt: skip
    elif kind == "FILE_TRANSFER_PROTOCOL":
        req = bytes(msg.payload)
        seq, session, opcode = struct.unpack_from("<HBB", req)
        # seq + 1, same session, Nak, size 1, req_opcode, burst_complete 0, padding, offset 0
        head = struct.pack("<HBBBBBBI", (seq + 1) & 0xFFFF, session, FTP_NAK, 1, opcode, 0, 0, 0)
        error = FTP_ERR_FILE_NOT_FOUND if opcode in FTP_FILE_OPS else FTP_ERR_FAIL
        payload = head + bytes([error])  # not "unknown command": QGC answers that by a reset
        mav.file_transfer_protocol_send(0, msg.get_srcSystem(), msg.get_srcComponent(),
                                        list(payload.ljust(251, b"\0")))  # fmt: skip
    else:
        return False
    return True
