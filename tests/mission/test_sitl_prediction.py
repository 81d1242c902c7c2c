"""Opt-in: issue 23's mission flown on two ArduCopter SITL copters tracks as the offline
prediction says (marker ``sitl``; skipped unless ``ARDUPILOT_SITL_BIN`` is set, docs/sitl.md).

The mission is mpc-zf against a target starting at (180, 90, 70) m flying at (-2, 0, 0) m/s,
seed 3, 60 slots, in real time (SIM_SPEEDUP 1, mission time scale 1), flown by
``swarm-isac mission`` as a user flies it. The prediction is the same command with
``--link kinematic``: the mission in-process, its vehicles flown by the ArduCopter response
model (``vehicle_response: arducopter``, the mavlink link's default). The flown mean
trace(PCRB) must be within 10 % of the prediction, with at most 1 % of UAV-slots under
gamma_min and no UAV nearer the target than the 20 m standoff.

    ARDUPILOT_SITL_BIN=/path/to/ardupilot/build/sitl/bin/arducopter \\
        .venv/bin/pytest -m sitl tests/mission/test_sitl_prediction.py
"""

from __future__ import annotations

import json

from tests.mission.ardupilot_sitl import MISSION_S, SITL_MARKS
from tests.mission.sitl_helpers import fly_cli

pytestmark = SITL_MARKS

SLOTS = 60
MISSION = ("--seed", "3", "--target", "180,90,70,-2,0,0")


def test_sitl_flight_tracks_as_predicted(copters, tmp_path):
    connections = [c.connection for c in copters]
    predicted_out, flown_out = tmp_path / "predicted", tmp_path / "flown"
    run = fly_cli(["a", "b"], predicted_out, SLOTS, 300.0, link="kinematic", policy="mpc-zf",
                  extra=(*MISSION, "--time-scale", "10000"))  # fmt: skip
    assert run.returncode == 0, run.stderr[-3000:]
    predicted = json.loads((predicted_out / "summary.json").read_text())

    run = fly_cli(connections, flown_out, SLOTS, MISSION_S + SLOTS, policy="mpc-zf", extra=MISSION)
    logs = "\n".join(f"--- {c.connection} ---\n{c.log()[-1500:]}" for c in copters)
    report = f"exit {run.returncode}\nstderr:\n{run.stderr[-4000:]}\n{logs}"
    print(f"mission exit {run.returncode}\nstderr:\n{run.stderr}\nstdout:\n{run.stdout}")  # -rP
    flown = json.loads((flown_out / "summary.json").read_text())
    assert flown["state"] == "completed" and flown["slots_flown"] == SLOTS, report
    assert flown["vehicle_response"] == predicted["vehicle_response"] == "arducopter", report
    ratio = flown["mean_pcrb_trace"] / predicted["mean_pcrb_trace"]
    print(f"predicted {predicted['mean_pcrb_trace']:.4g}, flown {flown['mean_pcrb_trace']:.4g}, "
          f"ratio {ratio:.4f}, violations {flown['violation_rate']:.4f}, closest "
          f"{flown['closest_target_approach_m']:.2f} m")  # fmt: skip
    assert 0.9 <= ratio <= 1.1, (ratio, report)
    assert flown["violation_rate"] <= 0.01, report
    assert flown["min_target_standoff_m"] == 20.0, report  # a mission's default
    assert flown["closest_target_approach_m"] >= flown["min_target_standoff_m"], report
