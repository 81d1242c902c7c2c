"""Opt-in: two ArduCopter SITL copters flown in still air and in SIM_WIND_SPD 5 and 10 m/s
(marker ``sitl``; ``ARDUPILOT_SITL_BIN`` as tests/mission/test_sitl.py).

Each wind is a fresh pair of copters and a fresh 40-slot ``mpc-zf`` mission; the wind is set
over each copter's second MAVLink port once tracking begins (SIM_WIND_DIR 180: from the
south; above SIM_WIND_T_ALT, 60 m, SITL blows at the full speed). The test prints, per wind,
the waypoint-tracking error per slot (each copter's distance from the waypoint it was sent,
over slots 11..40) and trace(PCRB). ArduCopter leans into a steady wind: the error stays that
of still air, while gusts (SIM_WIND_TURB 2 m/s on 5 m/s) raise it; trace(PCRB), scored on the
reported positions, moves by less than 10 %.
"""

from __future__ import annotations

import json

import numpy as np

from tests.mission.ardupilot_sitl import (
    BOOT_S,
    HOMES,
    MISSION_S,
    SITL_MARKS,
    Copter,
    free_instances,
    param_set,
    second_port,
)
from tests.mission.sitl_helpers import MissionCli, completed_outputs

pytestmark = SITL_MARKS
SLOTS, SETTLED = 40, 10  # the error is read once the copters have leaned into the wind
WINDS = ((0.0, 0.0), (5.0, 0.0), (10.0, 0.0), (5.0, 2.0))  # (SIM_WIND_SPD, SIM_WIND_TURB) m/s


def _fly_in_wind(wind_mps: float, turb_mps: float, folder) -> dict:
    copters = [
        Copter(instance, n + 1, HOMES[n], folder / f"copter{n + 1}")
        for n, instance in enumerate(free_instances(len(HOMES)))
    ]
    try:
        for copter in copters:
            copter.wait_listening(BOOT_S)
        mission = MissionCli([c.connection for c in copters], folder / "m", SLOTS, policy="mpc-zf")
        mission.wait_for("[tracking] tracking for", MISSION_S)
        for copter in copters:
            conn = second_port(copter)
            param_set(conn, "SIM_WIND_DIR", 180.0)
            param_set(conn, "SIM_WIND_SPD", wind_mps)
            param_set(conn, "SIM_WIND_TURB", turb_mps)
            conn.close()
        run = mission.finish(MISSION_S)
    finally:
        for copter in copters:
            copter.stop()
    summary, rows = completed_outputs(folder / "m", run.stderr)
    rows = [r for r in rows if int(r["slot"]) > SETTLED]
    errors = np.array([[float(r[f"tracking_error_m_u{i}"]) for i in range(2)] for r in rows])
    traces = np.array([float(r["pcrb_trace"]) for r in rows])
    return {
        "wind_mps": wind_mps,
        "turb_mps": turb_mps,
        "error_mean_m": float(errors.mean()),
        "error_p95_m": float(np.percentile(errors, 95)),
        "error_max_m": float(errors.max()),
        "trace_mean_settled": float(traces.mean()),
        "trace_mean_all": summary["mean_pcrb_trace"],
        "violation_rate": summary["violation_rate"],
    }


def test_tracking_error_and_trace_in_wind(tmp_path):
    results = [_fly_in_wind(w, t, tmp_path / f"wind{w:g}-{t:g}") for w, t in WINDS]
    for r in results:
        print(json.dumps(r))  # -rP
    still, *steady, _gusty = (r["error_mean_m"] for r in results)
    # ArduCopter learns a steady wind (its integrator): the slot-end error stays that of
    # still air (the lag of a 1 s slot, ~2 m), within the run-to-run spread
    assert all(abs(e - still) < 1.0 for e in steady), results
    assert results[-1]["error_p95_m"] > results[0]["error_p95_m"], results  # gusts stay
    traces = [r["trace_mean_settled"] for r in results]
    assert max(traces) < 1.1 * min(traces), results  # scored on where they were
