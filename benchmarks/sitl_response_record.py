"""Record how a real ArduCopter (SITL) answers scripted position targets: small .tlog
fixtures for fitting a vehicle response model.

Starts ONE ArduCopter SITL copter (as tests/mission/ardupilot_sitl.py does: its own temporary
working directory, ``--model + --instance 0 --sysid 1``, the copter.parm of the binary's
build tree, MAVLink on tcp:127.0.0.1:5760), connects with the project's ``mavlink`` link
(``MavlinkLink``) and a ``FrameTap`` that writes the tlog, takes off in GUIDED to 30 m, settles
within 0.3 m of the hover point, and flies fixed command schedules, one tlog per segment:

  steps    hold 4 s; +10 m N (8 s); back (8 s); +20 m E (12 s); back (12 s);
           (+15 N, +15 E) (12 s); back (12 s); up 5 m (8 s); down 5 m (8 s)
  ramps    +5 m N per slot x 12, hold 8 s; +3 m E per slot x 12, hold 8 s; back to the hover
           point at 5 m per slot, hold 8 s; 2 m N + 0.5 m climb per slot x 10, hold 8 s;
           back in one command, hold 12 s
  walk     90 slots of a random walk (numpy default_rng(7)): horizontal step uniform in a
           disc of radius 5 m, vertical step uniform in [-1, 1] m, kept inside +-60 m N/E of
           the hover point and 20..40 m altitude (reflected at the bounds); hold 8 s
  walk_ff  the same with seed 8, each command with velocity feed-forward (position +
           velocity type_mask, velocity = (this target - previous target) / 1 s); then a
           position-only hold, 8 s
  walk_ffs the same walk with seed 9, each command a position + velocity target that starts
           at the copter: position = its latest LOCAL_POSITION_NED when the command is
           sent, velocity = (this slot's waypoint - that position) / 1 s (ArduCopter moves
           such a target along its velocity, so it reaches the waypoint at the slot's end);
           then a position-only hold at the last waypoint, 8 s
  walk_ffs_yaw  the same as walk_ffs with seed 10, every command (the hold's too) also with
           yaw = 0 (north) used, so WP_YAW_BEHAVIOR does not turn the copter to face its
           direction of travel

Every command is one SET_POSITION_TARGET_LOCAL_NED (MAV_FRAME_LOCAL_NED), sent once per slot
exactly on the slot boundary, like the mission's tracking loop. A slot is 1 s of autopilot
time: 1/S wall s at ``--speedup S``. The copter is asked for LOCAL_POSITION_NED at 20 Hz and
POSITION_TARGET_LOCAL_NED at 10 Hz (SET_MESSAGE_INTERVAL), its other streams are stopped
(stream-rate parameters MAV1_* = 0; SR0_* before 4.7), and only the HEARTBEAT,
LOCAL_POSITION_NED, POSITION_TARGET_LOCAL_NED, PARAM_VALUE, STATUSTEXT, COMMAND_ACK and
AUTOPILOT_VERSION frames it sends are logged, with every frame the ground station sends;
in walk_ffs and walk_ffs_yaw the copter is also asked for ATTITUDE at 4 Hz (its heading).
Each tlog starts with PARAM_VALUEs of the position controller's parameters and an
AUTOPILOT_VERSION. Beside each ``SEGMENT.tlog`` a ``SEGMENT.json`` holds the
slot commands (each with its waypoint, the position and velocity sent and the type_mask),
the hover point, the parameters, the firmware version, the SITL command line,
the speedup and the date. At the end the copter returns (RTL) and the SITL process group is
killed, whatever happened.

    python benchmarks/sitl_response_record.py                 # all six, speedup 1
    python benchmarks/sitl_response_record.py --segments steps --speedup 5 --out /tmp/rec
    python benchmarks/sitl_response_record.py --check tests/fixtures/sitl/arducopter/*.tlog

Slot timing: with ``--clock wall`` (the default at speedup 1) slots follow the wall clock, as
the mission does; with ``--clock autopilot`` (the default above speedup 1) they follow the
autopilot's clock, LOCAL_POSITION_NED.time_boot_ms extrapolated at the speedup, so that a
SITL that runs slower than asked still gets 1 s slots of its own time. The recorder prints
the measured rate of time_boot_ms against the wall clock.

The binary: ``--binary`` or ARDUPILOT_SITL_BIN (default
/work/sitl/ardupilot/build/sitl/bin/arducopter; docs/sitl.md says how to build it).
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter, deque
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402

from swarm_isac.mission.links.base import LinkError, wait_for  # noqa: E402
from swarm_isac.mission.links.mavlink import POSITION_ONLY_MASK, MavlinkLink  # noqa: E402
from swarm_isac.mission.links.tap import FrameTap  # noqa: E402
from swarm_isac.mission.links.tlog import TlogWriter  # noqa: E402
from tests.mission.ardupilot_sitl import port_free  # noqa: E402
from tests.mission.sitl_helpers import stop_group  # noqa: E402

mavlink = mavutil.mavlink
POS_VEL_MASK = POSITION_ONLY_MASK & ~0x38  # 0x0DC0: also use vx, vy, vz
YAW_IGNORE = 0x0400
POS_YAW_MASK = POSITION_ONLY_MASK & ~YAW_IGNORE  # 0x09F8: position and yaw
POS_VEL_YAW_MASK = POS_VEL_MASK & ~YAW_IGNORE  # 0x09C0: position, velocity and yaw
DEFAULT_BIN = "/work/sitl/ardupilot/build/sitl/bin/arducopter"
DEFAULT_OUT = ROOT / "tests" / "fixtures" / "sitl" / "arducopter"
HOME = "-35.363215937,149.165009957,584,0"
SYSID = 1
SLOT_S = 1.0  # autopilot seconds per slot
ALTITUDE_M = 30.0
HOVER = np.array([0.0, 0.0, -ALTITUDE_M])  # LOCAL_NED about the EKF origin (= home)
SETTLE_M, STILL_MPS = 0.3, 0.1
PREROLL_S = 2.0  # autopilot s logged at the hover point before a segment's first command
SEGMENTS = ("steps", "ramps", "walk", "walk_ff", "walk_ffs", "walk_ffs_yaw")
FROM_SELF = "from_self"  # a slot's velocity marker: position = the copter's, velocity to it
SEGMENT_YAW = {"walk_ffs_yaw": 0.0}  # rad, sent with every command of these segments
ATTITUDE_HZ = {"walk_ffs": 4.0, "walk_ffs_yaw": 4.0}  # ATTITUDE streamed during these
KEEP = {
    "HEARTBEAT", "LOCAL_POSITION_NED", "POSITION_TARGET_LOCAL_NED", "PARAM_VALUE",
    "STATUSTEXT", "COMMAND_ACK", "AUTOPILOT_VERSION", "ATTITUDE",
}  # fmt: skip
STREAMS = (
    "RAW_SENS", "EXT_STAT", "RC_CHAN", "RAW_CTRL", "POSITION",
    "EXTRA1", "EXTRA2", "EXTRA3", "PARAMS", "ADSB",
)  # fmt: skip
STREAM_PREFIXES = ("MAV1_", "SR0_")  # SERIAL0's stream rates: 4.7's names, then the older
PARAMS = (  # read by name into each tlog; names this firmware lacks are reported missing
    "WPNAV_SPEED", "WPNAV_ACCEL", "WPNAV_SPEED_UP", "WPNAV_SPEED_DN", "WPNAV_ACCEL_Z",
    "WPNAV_ACCEL_C", "WPNAV_JERK", "WPNAV_RADIUS",
    "PSC_POSXY_P", "PSC_VELXY_P", "PSC_VELXY_I", "PSC_VELXY_D", "PSC_VELXY_IMAX",
    "PSC_VELXY_FF", "PSC_VELXY_FLTE", "PSC_VELXY_FLTD",
    "PSC_POSZ_P", "PSC_VELZ_P", "PSC_VELZ_I", "PSC_VELZ_D", "PSC_VELZ_IMAX", "PSC_VELZ_FF",
    "PSC_VELZ_FLTE", "PSC_ACCZ_P", "PSC_ACCZ_I", "PSC_ACCZ_D", "PSC_ACCZ_IMAX", "PSC_ACCZ_FF",
    "PSC_ACCZ_FLTT", "PSC_ACCZ_FLTE", "PSC_ACCZ_FLTD", "PSC_ACCZ_SMAX", "PSC_ACCZ_PDMX",
    "PSC_ACCZ_D_FF", "PSC_ANGLE_MAX", "PSC_JERK_XY", "PSC_JERK_Z",
    "GUID_OPTIONS", "GUID_TIMEOUT", "ANGLE_MAX", "WP_YAW_BEHAVIOR",
    "ATC_INPUT_TC", "ATC_ACCEL_R_MAX", "ATC_ACCEL_P_MAX", "ATC_ACCEL_Y_MAX",
)  # fmt: skip


# the schedules: one entry per slot, (offset from the hover point (3,), velocity or None,
# or FROM_SELF: position the copter's own when sent, velocity to the offset in one slot)
def _hold(offset, slots: int) -> list:
    return [(np.asarray(offset, dtype=float), None)] * slots


def _line(start, end, step_m: float) -> list:
    """Slots moving the target from ``start`` to ``end`` by ``step_m`` each (the last one
    lands on ``end``)."""
    start, end = np.asarray(start, float), np.asarray(end, float)
    n = max(1, math.ceil(np.linalg.norm(end - start) / step_m - 1e-9))
    return [
        (start + (end - start) * min(1.0, k * step_m / np.linalg.norm(end - start)), None)
        for k in range(1, n + 1)
    ]


def _walk(seed: int, slots: int = 90) -> list[np.ndarray]:
    """Random-walk offsets: per slot r = 5 sqrt(u1), phi = 2 pi u2, dz = U(-1, 1) (drawn in
    that order), N/E reflected at +-60 m, altitude at 20..40 m."""
    rng = np.random.default_rng(seed)
    pos, out = np.zeros(3), []
    lo = np.array([-60.0, -60.0, -(40.0 - ALTITUDE_M)])  # offsets; D = -altitude
    hi = np.array([60.0, 60.0, ALTITUDE_M - 20.0])
    for _ in range(slots):
        r, phi, dz = 5.0 * math.sqrt(rng.random()), 2 * math.pi * rng.random(), rng.uniform(-1, 1)
        pos = pos + np.array([r * math.cos(phi), r * math.sin(phi), dz])
        pos = np.where(pos > hi, 2 * hi - pos, pos)
        pos = np.where(pos < lo, 2 * lo - pos, pos)
        out.append(pos.copy())
    return out


def schedule(name: str) -> list[tuple[np.ndarray, np.ndarray | None]]:
    z = [0.0, 0.0, 0.0]
    if name == "steps":
        return [
            *_hold(z, 4),
            *_hold([10, 0, 0], 8),
            *_hold(z, 8),
            *_hold([0, 20, 0], 12),
            *_hold(z, 12),
            *_hold([15, 15, 0], 12),
            *_hold(z, 12),
            *_hold([0, 0, -5], 8),
            *_hold(z, 8),
        ]
    if name == "ramps":
        out = [(np.array([5.0 * k, 0, 0]), None) for k in range(1, 13)] + _hold([60, 0, 0], 8)
        out += [(np.array([60.0, 3.0 * k, 0]), None) for k in range(1, 13)]
        out += _hold([60, 36, 0], 8) + _line([60, 36, 0], z, 5.0) + _hold(z, 8)
        out += [(np.array([2.0 * k, 0, -0.5 * k]), None) for k in range(1, 11)]
        return out + _hold([20, 0, -5], 8) + _hold(z, 12)
    if name in ("walk", "walk_ff"):
        walk = _walk(7 if name == "walk" else 8)
        if name == "walk":
            return [(p, None) for p in walk] + _hold(walk[-1], 8)
        prev, out = np.zeros(3), []
        for p in walk:
            out.append((p, (p - prev) / SLOT_S))
            prev = p
        return out + _hold(walk[-1], 8)
    if name in ("walk_ffs", "walk_ffs_yaw"):
        walk = _walk(9 if name == "walk_ffs" else 10)
        return [(p, FROM_SELF) for p in walk] + _hold(walk[-1], 8)
    raise ValueError(f"unknown segment {name}")


class RecordingTap(FrameTap):
    """The link's tap: logs the kept frames to the current tlog (swapped per segment) and
    keeps what the recorder reads (positions with time_boot_ms, parameters, version, texts)."""

    def __init__(self) -> None:
        super().__init__(None, None)
        self.lock = threading.Lock()
        self.samples: deque = deque(maxlen=4000)  # (monotonic, boot s, pos (3,), vel (3,))
        self.params: dict[str, float] = {}
        self.version = None
        self.texts: list[str] = []
        self.counts: Counter = Counter()  # every message type received (logged or not)

    def _on_parsed(self, msg) -> None:
        kind = msg.get_type()
        if kind == "BAD_DATA":
            return
        self.counts[kind] += 1
        if msg.get_srcSystem() == SYSID:
            now = time.monotonic()
            if kind == "LOCAL_POSITION_NED":
                with self.lock:
                    self.samples.append(
                        (
                            now,
                            msg.time_boot_ms * 1e-3,
                            np.array([msg.x, msg.y, msg.z]),
                            np.array([msg.vx, msg.vy, msg.vz]),
                        )
                    )
            elif kind == "PARAM_VALUE":
                self.params[msg.param_id] = float(msg.param_value)
            elif kind == "AUTOPILOT_VERSION":
                self.version = msg
            elif kind == "STATUSTEXT":
                self.texts.append(msg.text)
                print(f"  [copter] {msg.text}", flush=True)
        if kind in KEEP:
            super()._on_parsed(msg)

    def rotate(self, tlog: TlogWriter | None) -> None:
        old, self.tlog = self.tlog, tlog
        if old is not None:
            old.close()

    def latest(self):
        with self.lock:
            return self.samples[-1] if self.samples else None


class Clock:
    """Autopilot seconds now: ``speedup`` x the wall clock (``wall``), or the latest
    LOCAL_POSITION_NED.time_boot_ms extrapolated at the speedup (``autopilot``; the offset is
    that of the least delayed of the last 40 position reports)."""

    def __init__(self, tap: RecordingTap, speedup: float, mode: str) -> None:
        self.tap, self.speedup, self.mode = tap, speedup, mode

    def now(self) -> float:
        mono = time.monotonic()
        if self.mode == "wall":
            return self.speedup * mono
        with self.tap.lock:
            recent = list(self.tap.samples)[-40:]
        if not recent:
            raise LinkError("no LOCAL_POSITION_NED to take the autopilot's time from")
        offset = max(boot - self.speedup * rx for rx, boot, _, _ in recent)
        return self.speedup * mono + offset

    def sleep_until(self, t: float) -> None:
        while (left := t - self.now()) > 0:
            time.sleep(min(left / self.speedup, 0.05))

    def sleep(self, seconds: float) -> None:
        self.sleep_until(self.now() + seconds)

    def rate(self, window_s: float) -> float | None:
        """d(time_boot_ms)/d(wall) over the last ``window_s`` wall s of position reports."""
        with self.tap.lock:
            s = [x for x in self.tap.samples if x[0] >= time.monotonic() - window_s]
        if len(s) < 10 or s[-1][0] - s[0][0] <= 0:
            return None
        return (s[-1][1] - s[0][1]) / (s[-1][0] - s[0][0])


def start_sitl(binary: Path, defaults: Path, speedup: float, instance: int, workdir: Path):
    argv = [
        str(binary),
        "--model",
        "+",
        "--speedup",
        f"{speedup:g}",
        "--instance",
        str(instance),
        "--sysid",
        str(SYSID),
        "--home",
        HOME,
        "--defaults",
        str(defaults),
    ]
    log = (workdir / "arducopter.log").open("wb")
    proc = subprocess.Popen(
        argv,
        cwd=workdir,
        stdin=subprocess.DEVNULL,
        stdout=log,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    return proc, argv, log


def find_defaults(binary: Path) -> Path:
    for tree in binary.resolve().parents:
        parm = tree / "Tools" / "autotest" / "default_params" / "copter.parm"
        if parm.is_file():
            return parm
    raise SystemExit(f"no Tools/autotest/default_params/copter.parm above {binary}")


class Recorder:
    def __init__(self, args) -> None:
        self.args = args
        self.tap = RecordingTap()
        self.clock = Clock(self.tap, args.speedup, args.clock)
        self.link: MavlinkLink | None = None
        self.argv: list[str] = []
        self.stream_params: str | None = None

    # small MAVLink helpers on the link's sender
    def send(self, method: str, *fields) -> None:
        self.link._send(method, *fields)

    def param_set(self, name: str, value: float) -> bool:
        for _ in range(5):
            self.tap.params.pop(name, None)
            self.send(
                "param_set_send", SYSID, 1, name.encode(), value, mavlink.MAV_PARAM_TYPE_REAL32
            )
            if wait_for(lambda: name in self.tap.params, 1.0 / self.args.speedup + 0.5):
                return abs(self.tap.params[name] - value) < 1e-3
        return False

    def read_params(self, names, timeout_s: float = 6.0) -> tuple[dict, list]:
        """PARAM_REQUEST_READ by name (10 at a time, resent to the unanswered)."""
        for name in names:
            self.tap.params.pop(name, None)
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            todo = [n for n in names if n not in self.tap.params]
            if not todo:
                break
            for i in range(0, len(todo), 10):
                for name in todo[i : i + 10]:
                    self.send("param_request_read_send", SYSID, 1, name.encode(), -1)
                wait_for(lambda b=todo[i : i + 10]: all(n in self.tap.params for n in b), 0.5)
            wait_for(lambda: all(n in self.tap.params for n in names), 1.0)
        got = {n: self.tap.params[n] for n in names if n in self.tap.params}
        return got, [n for n in names if n not in got]

    def interval(self, msg_id: int, hz: float) -> None:
        self.link.command(
            mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 1e6 / hz if hz > 0 else -1, timeout_s=5.0
        )

    def send_target(self, ned: np.ndarray, vel: np.ndarray | None, yaw: float | None = None) -> int:
        """One SET_POSITION_TARGET_LOCAL_NED; returns its type_mask."""
        mask = POSITION_ONLY_MASK if vel is None else POS_VEL_MASK
        if yaw is not None:
            mask &= ~YAW_IGNORE
        if mask == POSITION_ONLY_MASK:
            self.link.send_position(ned)
            return mask
        n, e, d = (float(v) for v in ned)
        vn, ve, vd = (0.0, 0.0, 0.0) if vel is None else (float(v) for v in vel)
        self.send(
            "set_position_target_local_ned_send",
            0,
            SYSID,
            1,
            mavlink.MAV_FRAME_LOCAL_NED,
            mask,
            n,
            e,
            d,
            vn,
            ve,
            vd,
            0,
            0,
            0,
            0.0 if yaw is None else float(yaw),
            0,
        )
        return mask

    def settle(self, point: np.ndarray, timeout_s: float) -> None:
        """Send ``point`` once; wait (autopilot s) until within SETTLE_M and slower than
        STILL_MPS for 1 s."""
        self.link.send_position(point)
        start, still_since = self.clock.now(), None
        while self.clock.now() - start < timeout_s:
            s = self.tap.latest()
            ok = (
                s is not None
                and np.linalg.norm(s[2] - point) < SETTLE_M
                and np.linalg.norm(s[3]) < STILL_MPS
            )
            if ok:
                still_since = still_since if still_since is not None else self.clock.now()
                if self.clock.now() - still_since >= 1.0:
                    return
            else:
                still_since = None
            time.sleep(0.02)
        s = self.tap.latest()
        raise LinkError(f"did not settle at {point} within {timeout_s} s (at {s and s[2]})")

    def version(self) -> dict:
        v = self.tap.version
        if v is None:
            return {"boot_text": [t for t in self.tap.texts if "ArduCopter" in t]}
        sw = int(v.flight_sw_version)
        kinds = {0: "dev", 64: "alpha", 128: "beta", 192: "rc", 255: "official"}
        custom = bytes(v.flight_custom_version).split(b"\0")[0].decode(errors="replace")
        return {
            "flight_sw_version": f"0x{sw:08x}",
            "version": f"{sw >> 24}.{(sw >> 16) & 0xFF}.{(sw >> 8) & 0xFF}-"
            f"{kinds.get(sw & 0xFF, sw & 0xFF)}",
            "git_hash": custom,
            "boot_text": [t for t in self.tap.texts if "ArduCopter" in t],
        }

    # the flight
    def fly(self) -> None:
        a = self.args
        binary = Path(a.binary)
        if not (binary.is_file() and os.access(binary, os.X_OK)):
            raise SystemExit(f"{binary} is not an executable arducopter (see docs/sitl.md)")
        port = 5760 + 10 * a.instance
        if not port_free(port):
            raise SystemExit(f"TCP {port} is in use: another SITL? (--instance)")
        defaults = Path(a.defaults) if a.defaults else find_defaults(binary)
        workdir = Path(tempfile.mkdtemp(prefix="sitl-record-"))
        proc, self.argv, log = start_sitl(binary, defaults, a.speedup, a.instance, workdir)
        print(f"SITL: {' '.join(self.argv)}\n  in {workdir}", flush=True)
        ok = False
        try:
            deadline = time.monotonic() + 30
            while f"SERIAL0 on TCP port {port}" not in (workdir / "arducopter.log").read_text(
                errors="replace"
            ):
                if proc.poll() is not None or time.monotonic() > deadline:
                    raise LinkError("arducopter did not start listening")
                time.sleep(0.1)
            self._fly(f"tcp:127.0.0.1:{port}")
            ok = True
        finally:
            if self.link is not None:
                self.tap.rotate(None)
                self.link.close()
            stop_group(proc, 5.0)
            log.close()
            if not ok:
                tail = (workdir / "arducopter.log").read_text(errors="replace")[-2000:]
                print(f"--- arducopter.log (tail) ---\n{tail}", file=sys.stderr)
            if a.keep_workdir or not ok:
                print(f"SITL working directory kept: {workdir}")
            else:
                shutil.rmtree(workdir, ignore_errors=True)

    def _fly(self, connection: str) -> None:
        a, S = self.args, self.args.speedup
        self.link = link = MavlinkLink(connection, tap=self.tap)
        link.connect(timeout_s=30)
        # streams: SR0_* off, then only the messages asked for
        got, _ = self.read_params([p + STREAMS[0] for p in STREAM_PREFIXES], 3.0)
        prefix = next((p for p in STREAM_PREFIXES if p + STREAMS[0] in got), None)
        if prefix is None:
            print("  warning: no MAV1_* or SR0_* stream-rate parameters; REQUEST_DATA_STREAM only")
        for name in [prefix + s for s in STREAMS] if prefix else []:
            if not self.param_set(name, 0):
                print(f"  warning: {name} = 0 not confirmed")
        self.stream_params = f"{prefix}* = 0" if prefix else None
        self.send("request_data_stream_send", SYSID, 1, mavlink.MAV_DATA_STREAM_ALL, 0, 0)
        self.interval(mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 20)
        self.interval(mavlink.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED, 10)
        self.interval(mavlink.MAVLINK_MSG_ID_SYS_STATUS, 2)  # pre-arm state, until armed
        print("waiting for the EKF origin, a position and the pre-arm checks", flush=True)
        deadline = time.monotonic() + 180 / min(S, 4)
        while missing := link.missing():
            if time.monotonic() > deadline:
                raise LinkError(f"not ready: {missing}")
            time.sleep(0.2)
        origin = link.origin(10)
        print(f"ready; EKF origin {origin}", flush=True)
        link.command(
            mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION, timeout_s=5
        )
        link.set_mode("GUIDED", 10)
        link.arm(20)
        link.take_off(ALTITUDE_M, 10)
        print("armed, taking off to 30 m", flush=True)
        self.interval(mavlink.MAVLINK_MSG_ID_SYS_STATUS, 0)  # stopped (interval -1)
        if not wait_for(
            lambda: (s := self.tap.latest()) is not None and s[2][2] < -ALTITUDE_M + 1.0, 120 / S
        ):
            raise LinkError("the climb to 30 m did not finish")
        self.settle(HOVER, 60)
        rate = self.clock.rate(3.0 / S + 2.0)
        print(
            f"hovering at {HOVER}; time_boot_ms advances {rate:.3f} s per wall s (speedup {S:g})",
            flush=True,
        )
        self.tap.counts.clear()
        self.clock.sleep(3.0)
        print(
            "  messages in 3 autopilot s at the hover point: "
            + ", ".join(f"{k} {v}" for k, v in sorted(self.tap.counts.items())),
            flush=True,
        )
        out = Path(a.out)
        out.mkdir(parents=True, exist_ok=True)
        for name in a.segments:
            self.segment(name, out, rate)
            end = self.tap.latest()[2]
            if np.linalg.norm(end - HOVER) > SETTLE_M or name != a.segments[-1]:
                self.settle(HOVER, 90)
        print("returning (RTL)", flush=True)
        link.return_home()
        if not wait_for(lambda: not link.state().armed, 240 / S):
            print("  warning: not disarmed after RTL within the wait; killing SITL anyway")
        else:
            print("landed and disarmed", flush=True)

    def segment(self, name: str, out: Path, rate: float | None) -> None:
        slots = schedule(name)
        path = out / f"{name}.tlog"
        writer = TlogWriter(path)
        self.tap.rotate(writer)
        params, missing = self.read_params(PARAMS)
        self.link.command(
            mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION, timeout_s=5
        )
        attitude_hz = ATTITUDE_HZ.get(name)
        if attitude_hz:
            self.interval(mavlink.MAVLINK_MSG_ID_ATTITUDE, attitude_hz)
        yaw = SEGMENT_YAW.get(name)
        self.clock.sleep(PREROLL_S)
        print(f"segment {name}: {len(slots)} slots -> {path}", flush=True)
        commands, t0 = [], self.clock.now()
        wall0 = time.time()
        for k, (offset, vel) in enumerate(slots):
            self.clock.sleep_until(t0 + k * SLOT_S)
            waypoint = target = HOVER + offset
            own = None
            if isinstance(vel, str):  # FROM_SELF: from the latest reported position
                own = self.tap.latest()
                target = own[2]
                vel = (waypoint - target) / SLOT_S
            sent = self.clock.now()
            mask = self.send_target(target, vel, yaw)
            command = {
                "slot": k + 1,
                "t_s": round(sent - t0, 4),
                "waypoint_ned_m": [round(float(v), 4) for v in waypoint],
                "position_ned_m": [round(float(v), 4) for v in target],
                "velocity_ned_mps": None if vel is None else [round(float(v), 4) for v in vel],
                "type_mask": mask,
            }
            if yaw is not None:
                command["yaw_rad"] = yaw
            if own is not None:  # the report the position was taken from, and its age
                command["position_time_boot_s"] = round(float(own[1]), 3)
                command["position_age_s"] = round(
                    (time.monotonic() - own[0]) * self.args.speedup, 4
                )
            commands.append(command)
        self.clock.sleep_until(t0 + len(slots) * SLOT_S)
        if attitude_hz:
            self.interval(mavlink.MAVLINK_MSG_ID_ATTITUDE, 0)  # stopped; logged in this tlog
        self.tap.rotate(None)
        sidecar = {
            "segment": name,
            "tlog": path.name,
            "slot_period_s": SLOT_S,
            "slot_wall_s": SLOT_S / self.args.speedup,
            "clock": self.args.clock,
            "speedup": self.args.speedup,
            "time_boot_rate": None if rate is None else round(rate, 4),
            "first_command_utc": datetime.datetime.fromtimestamp(wall0, datetime.UTC).isoformat(
                timespec="milliseconds"
            ),
            "date_utc": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d"),
            "hover_point_ned_m": HOVER.tolist(),
            "frame": "MAV_FRAME_LOCAL_NED",
            "type_mask": {
                "position": POSITION_ONLY_MASK,
                "position_velocity": POS_VEL_MASK,
                "position_yaw": POS_YAW_MASK,
                "position_velocity_yaw": POS_VEL_YAW_MASK,
            },
            "command_position": "the copter's latest LOCAL_POSITION_NED when sent; velocity "
            "= (waypoint - it) / slot_period_s"
            if any(isinstance(v, str) for _, v in slots)
            else "the waypoint",
            "yaw_rad": yaw,
            "attitude_hz": attitude_hz,
            "commands": commands,
            "parameters": params,
            "parameters_missing": missing,
            "autopilot": self.version(),
            "sitl_command": self.argv,
            "recorder": "benchmarks/sitl_response_record.py " + " ".join(sys.argv[1:]),
            "stream_rates": self.stream_params,
            "frames_logged": writer.frames,
        }
        path.with_suffix(".json").write_text(dump_json(sidecar))
        print(
            f"  {path.name}: {writer.frames} frames, {path.stat().st_size} bytes; "
            f"parameters missing: {missing or 'none'}",
            flush=True,
        )


def dump_json(obj: dict) -> str:
    """Indented JSON with each list of numbers or strings, and each command, on one line."""
    text = json.dumps(obj, indent=1)
    text = re.sub(r"\[\s+([^\[\]{}]*?)\s+\]", lambda m: "[" + re.sub(r",\s+", ", ", m[1]) + "]",
                  text)  # fmt: skip
    text = re.sub(r'\{\s+("slot"[^{}]*?)\s+\}', lambda m: "{" + re.sub(r",\n\s+", ", ", m[1]) + "}",
                  text)  # fmt: skip
    return text + "\n"


# reading a tlog back
def analyse(path: Path) -> dict:
    """Parse ``path`` with pymavlink; frame counts, and how the copter followed: at each
    slot's end (the last position report before the next command) its distance from the
    slot's waypoint (the sidecar's waypoint_ned_m where it has them, one per command; else
    the position commanded, which is the waypoint in the older segments); the lag: the
    shift tau minimising the RMS distance between the positions and the reference path
    (waypoint k reached at the end of its slot, straight lines between, the hover point at
    the first command), tau in [-1, 6] autopilot s."""
    side = path.with_suffix(".json")
    meta = json.loads(side.read_text()) if side.is_file() else {}
    speedup = float(meta.get("speedup", 1.0))
    conn = mavutil.mavlink_connection(str(path), dialect="ardupilotmega")
    counts, sent_counts = Counter(), Counter()
    pos, cmds, params = [], [], {}
    while (msg := conn.recv_match()) is not None:
        kind = msg.get_type()
        if kind == "BAD_DATA":
            counts["BAD_DATA"] += 1
            continue
        if msg.get_srcSystem() == 255:
            sent_counts[kind] += 1
            if kind == "SET_POSITION_TARGET_LOCAL_NED":
                cmds.append((msg._timestamp, np.array([msg.x, msg.y, msg.z])))
            continue
        counts[kind] += 1
        if kind == "LOCAL_POSITION_NED":
            pos.append((msg._timestamp, msg.time_boot_ms * 1e-3, msg.x, msg.y, msg.z))
        elif kind == "PARAM_VALUE":
            params[msg.param_id] = msg.param_value
    res = {
        "file": path.name,
        "bytes": path.stat().st_size,
        "received": dict(counts),
        "sent": dict(sent_counts),
        "parameters": len(params),
    }
    if not pos or not cmds:
        return res
    p = np.array(pos)
    wall, boot, xyz = p[:, 0], p[:, 1], p[:, 2:5]
    # wall -> autopilot time: boot = S * wall + c, c from the least delayed report
    c = np.max(boot - speedup * wall)
    t_cmd = np.array([speedup * w + c for w, _ in cmds])
    x_cmd = np.array([x for _, x in cmds])
    waypoints = [c.get("waypoint_ned_m") for c in meta.get("commands", [])]
    reference = "command"
    if len(waypoints) == len(cmds) and all(w is not None for w in waypoints):
        x_cmd, reference = np.array(waypoints, dtype=float), "waypoint"
    slot_end = np.append(t_cmd[1:], t_cmd[-1] + SLOT_S)
    err = []
    for k in range(len(cmds)):
        i = np.searchsorted(boot, slot_end[k], side="right") - 1
        err.append(np.linalg.norm(xyz[i] - x_cmd[k]))
    err = np.array(err)
    ref_t = np.concatenate([[t_cmd[0]], t_cmd + SLOT_S])
    ref_x = np.vstack(
        [
            HOVER if meta.get("hover_point_ned_m") is None else np.array(meta["hover_point_ned_m"]),
            x_cmd,
        ]
    )
    keep = (boot >= t_cmd[0]) & (boot <= slot_end[-1])
    tb, xb = boot[keep], xyz[keep]
    best = (math.inf, 0.0)
    for tau in np.arange(-1.0, 6.0001, 0.02):
        r = np.column_stack([np.interp(tb - tau, ref_t, ref_x[:, j]) for j in range(3)])
        rms = float(np.sqrt(np.mean(np.sum((xb - r) ** 2, axis=1))))
        best = min(best, (rms, float(tau)))
    res.update(
        commands=len(cmds),
        sidecar_commands=len(meta.get("commands", [])),
        reference=reference,
        local_position_ned=int(counts["LOCAL_POSITION_NED"]),
        slot_end_rms_m=float(np.sqrt(np.mean(err**2))),
        slot_end_max_m=float(err.max()),
        slot_end_mean_m=float(err.mean()),
        lag_s=best[1],
        rms_at_lag_m=best[0],
        position_rate_hz=float((len(tb) - 1) / (tb[-1] - tb[0])) if len(tb) > 1 else None,
        slot_spacing_s=[float(np.min(np.diff(t_cmd))), float(np.max(np.diff(t_cmd)))]
        if len(t_cmd) > 1
        else None,
    )
    return res


def report(paths) -> None:
    for path in paths:
        r = analyse(Path(path))
        print(f"{r['file']}: {r['bytes']} bytes; received {r['received']}; sent {r['sent']}")
        if "commands" in r:
            print(
                f"  {r['commands']} commands ({r['sidecar_commands']} in the sidecar), "
                f"LOCAL_POSITION_NED {r['position_rate_hz']:.2f} Hz, slot spacing "
                f"{r['slot_spacing_s'][0]:.3f}..{r['slot_spacing_s'][1]:.3f} s; slot-end "
                f"distance to the {r['reference']} RMS {r['slot_end_rms_m']:.2f} m, max "
                f"{r['slot_end_max_m']:.2f} m, mean {r['slot_end_mean_m']:.2f} m; lag "
                f"{r['lag_s']:.2f} s (RMS {r['rms_at_lag_m']:.2f} m there)"
            )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0],
        epilog=__doc__.split("\n\n", 1)[1],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument(
        "--binary",
        default=os.environ.get("ARDUPILOT_SITL_BIN", DEFAULT_BIN),
        help="arducopter SITL binary (default: $ARDUPILOT_SITL_BIN or %(default)s)",
    )
    ap.add_argument("--defaults", help="copter.parm (default: the binary's build tree's)")
    ap.add_argument("--speedup", type=float, default=1.0, help="SITL --speedup (default 1)")
    ap.add_argument(
        "--clock",
        choices=("wall", "autopilot"),
        help="what the slots follow (default: wall at speedup 1, else autopilot)",
    )
    ap.add_argument("--instance", type=int, default=0, help="SITL instance (TCP 5760 + 10 i)")
    ap.add_argument("--segments", nargs="+", choices=SEGMENTS, default=list(SEGMENTS))
    ap.add_argument("--out", default=str(DEFAULT_OUT), help="folder (default %(default)s)")
    ap.add_argument("--keep-workdir", action="store_true", help="keep SITL's temporary folder")
    ap.add_argument(
        "--check",
        nargs="+",
        metavar="TLOG",
        help="fly nothing: read these tlogs back and print the tracking figures",
    )
    args = ap.parse_args(argv)
    if args.check:
        report(args.check)
        return 0
    if args.clock is None:
        args.clock = "wall" if args.speedup == 1 else "autopilot"
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))  # run the finally: kill SITL
    Recorder(args).fly()
    report([Path(args.out) / f"{name}.tlog" for name in args.segments])
    return 0


if __name__ == "__main__":
    sys.exit(main())
