"""Record how a real PX4 quadrotor (SITL, SIH) answers a mission's position targets: small
.tlog fixtures for fitting the ``px4`` vehicle response.

Starts ONE PX4 SITL instance (``px4 -i 0 -d ROOTFS``, airframe sihsim_quadx, in a temporary
working directory, as tests/mission/test_px4_sitl.py does) and flies it with the project's
own mission over the ``mavlink`` link in OFFBOARD, one mission a segment, its waypoints sent
as they are (``vehicle_response=ideal``, ``waypoint_command=position``, no standoff), so that
each slot's command is the policy's waypoint:

  walk     policy ``random``: 60 slots of waypoints uniform in the ball of one slot's
           largest step (5 m), a random walk
  ramps    policy ``approach-zf`` toward a far target (``--target 300,0,70``): 5 m a slot
           straight out, then holding at its standoff

The link re-sends the last target at 10 Hz (OFFBOARD needs a setpoint stream): read the
fixtures with ``read_flight(path, repeats=False)``. Each mission's vehicle-0.tlog is cut
down to the frames the fit reads (the targets sent, LOCAL_POSITION_NED, HEARTBEAT,
PARAM_VALUE, AUTOPILOT_VERSION, STATUSTEXT) into ``OUT/SEGMENT.tlog``, with
``OUT/SEGMENT.json`` beside it: the mission command, its summary and the position
controller's parameters as PX4 reported them.

    python benchmarks/px4_response_record.py --binary PX4-Autopilot/build/px4_sitl_default/bin/px4
    python benchmarks/response_fit.py --response px4 --no-repeats \\
        --fixtures tests/fixtures/sitl/px4/*.tlog [--fit]

The binary: ``--binary`` or PX4_SITL_BIN (docs/sitl.md says how to build it).
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from tests.mission.sitl_helpers import stop_group  # noqa: E402

HOME = (-35.363215937, 149.165009957, 584.0)
KEEP = {"SET_POSITION_TARGET_LOCAL_NED", "LOCAL_POSITION_NED", "HEARTBEAT", "PARAM_VALUE",
        "AUTOPILOT_VERSION", "STATUSTEXT"}  # fmt: skip
PARAMS = ("MPC_XY_VEL_MAX", "MPC_XY_CRUISE", "MPC_Z_VEL_MAX_UP", "MPC_Z_VEL_MAX_DN",
          "MPC_ACC_HOR", "MPC_ACC_HOR_MAX", "MPC_ACC_UP_MAX", "MPC_ACC_DOWN_MAX", "MPC_JERK_AUTO",
          "MPC_JERK_MAX", "MPC_XY_P", "MPC_XY_VEL_P_ACC", "MPC_Z_P", "MPC_Z_VEL_P_ACC",
          "MPC_POS_MODE")  # fmt: skip
SEGMENTS = {
    "walk": ["--policy", "random", "--slots", "60"],
    "ramps": ["--policy", "approach-zf", "--slots", "60", "--target", "300,0,70"],
}
FLIGHT = ["--set", "vehicle_response=ideal", "--set", "waypoint_command=position",
          "--set", "min_target_standoff_m=0"]  # fmt: skip


def start_px4(binary: Path, workdir: Path) -> subprocess.Popen:
    rootfs = binary.resolve().parent.parent / "etc"
    env = {**os.environ, "PX4_SIM_MODEL": "sihsim_quadx", "PX4_HOME_LAT": str(HOME[0]),
           "PX4_HOME_LON": str(HOME[1]), "PX4_HOME_ALT": str(HOME[2])}  # fmt: skip
    log = (workdir / "px4.log").open("wb")
    return subprocess.Popen(
        [str(binary), "-i", "0", "-d", str(rootfs)], cwd=workdir, env=env,
        stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
    )  # fmt: skip


def read_params(connection: str, timeout_s: float = 20.0) -> dict[str, float]:
    """The position controller's parameters by name (PX4 sends int32 ones byte-wise)."""
    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink import mavutil

    conn = mavutil.mavlink_connection(connection, source_system=254)
    try:
        conn.wait_heartbeat(timeout=timeout_s)
        got: dict[str, float] = {}
        deadline = time.monotonic() + timeout_s
        while len(got) < len(PARAMS) and time.monotonic() < deadline:
            for name in PARAMS:
                if name not in got:
                    conn.mav.param_request_read_send(conn.target_system, 1, name.encode(), -1)
            end = time.monotonic() + 1.0
            while time.monotonic() < end:
                msg = conn.recv_match(type="PARAM_VALUE", timeout=0.2)
                if msg is None or msg.param_id not in PARAMS:
                    continue
                value = msg.param_value
                if msg.param_type != mavutil.mavlink.MAV_PARAM_TYPE_REAL32:
                    value = struct.unpack("<i", struct.pack("<f", value))[0]
                got[msg.param_id] = float(value)
        return got
    finally:
        conn.close()


def cut_tlog(source: Path, target: Path) -> int:
    """Copy the frames the fit reads (``KEEP``) from one tlog to another; returns how many."""
    from pymavlink import mavutil

    log = mavutil.mavlink_connection(str(source), robust_parsing=True)
    kept = 0
    with target.open("wb") as out:
        while (msg := log.recv_match()) is not None:
            if msg.get_type() in KEEP:
                out.write(struct.pack(">Q", int(msg._timestamp * 1e6)) + msg.get_msgbuf())
                kept += 1
    return kept


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--binary", type=Path, default=os.environ.get("PX4_SITL_BIN"),
                        help="the px4 SITL binary (default: PX4_SITL_BIN)")  # fmt: skip
    parser.add_argument("--segments", nargs="+", choices=SEGMENTS, default=list(SEGMENTS))
    parser.add_argument("--out", type=Path, default=REPO / "tests/fixtures/sitl/px4")
    args = parser.parse_args()
    if args.binary is None or not args.binary.is_file():
        parser.error("--binary: give the px4 SITL binary (or set PX4_SITL_BIN)")
    args.out.mkdir(parents=True, exist_ok=True)
    connection = "udpin:127.0.0.1:14540"
    for name in args.segments:
        with tempfile.TemporaryDirectory() as tmp:
            work = Path(tmp)
            px4 = start_px4(args.binary, work)
            try:
                time.sleep(3.0)
                params = read_params(connection)
                argv = [sys.executable, "-m", "swarm_isac", "mission", "--link", "mavlink",
                        "--vehicle", connection, *SEGMENTS[name], *FLIGHT, "--seed", "7",
                        "--ready-timeout", "120", "--out", str(work / "m"), "--json"]  # fmt: skip
                run = subprocess.run(argv, capture_output=True, text=True, timeout=900)
                if run.returncode != 0:
                    print(run.stderr[-3000:], file=sys.stderr)
                    return 1
                summary = json.loads(run.stdout.strip().splitlines()[-1])
                kept = cut_tlog(work / "m" / "vehicle-0.tlog", args.out / f"{name}.tlog")
            finally:
                stop_group(px4, 10.0)
        sidecar = {
            "segment": name, "command": " ".join(argv[1:]), "summary": summary,
            "parameters": params, "frames": kept, "home": HOME,
            "recorded": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        }  # fmt: skip
        (args.out / f"{name}.json").write_text(json.dumps(sidecar, indent=2) + "\n")
        print(f"{name}: {kept} frames, mean trace(PCRB) {summary['mean_pcrb_trace']:.4g}, "
              f"tracking error {summary['tracking_error_m_mean']:.2f} m")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
