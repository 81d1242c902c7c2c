"""The response model and the stub against ArduCopter SITL: the committed SITL flights
(``tests/fixtures/sitl/arducopter``, ``benchmarks/sitl_response_record.py``) replayed under
the same commands."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from sim.replay import fly_on_stub
from swarm_isac.vehicles import response_params
from swarm_isac.vehicles.fit import read_flight, slot_ends, slot_errors

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures" / "sitl" / "arducopter"
POSITION_ONLY = ("steps", "ramps", "walk")
ARDUCOPTER = response_params("arducopter")


def _rms(errors: np.ndarray) -> float:
    return float(np.sqrt(np.mean(errors**2)))


@pytest.mark.parametrize("name", POSITION_ONLY)
def test_the_model_flies_as_sitl_did_under_the_same_commands(name):
    flight = read_flight(FIXTURES / f"{name}.tlog")
    assert len(flight.command_s) > 80 and not flight.with_velocity.any()
    errors = slot_errors(ARDUCOPTER, flight)
    assert _rms(errors) <= 0.5, f"{name}: {_rms(errors):.3f} m RMS per slot"
    # and it is the lag that it models: SITL itself ends metres from its waypoints
    lag = np.linalg.norm(flight.position_at(slot_ends(flight)) - flight.target_m, axis=-1)
    assert lag.mean() > 5 * _rms(errors)


def test_the_model_speaks_the_parameters_sitl_reported():
    params = json.loads((FIXTURES / "steps.json").read_text())["parameters"]
    assert ARDUCOPTER.speed_h_mps == params["WPNAV_SPEED"] / 100
    assert ARDUCOPTER.speed_up_mps == params["WPNAV_SPEED_UP"] / 100
    assert ARDUCOPTER.speed_down_mps == params["WPNAV_SPEED_DN"] / 100
    assert ARDUCOPTER.accel_h_mps2 == params["WPNAV_ACCEL"] / 100
    assert ARDUCOPTER.accel_z_mps2 == params["WPNAV_ACCEL_Z"] / 100
    assert (ARDUCOPTER.jerk_h_mps3, ARDUCOPTER.jerk_z_mps3) == (
        params["PSC_JERK_XY"], params["PSC_JERK_Z"])  # fmt: skip


def test_a_stub_vehicle_flies_the_sitl_commands_as_sitl_did():
    """Over MAVLink (loopback UDP), at a speed-up, the stub ends each slot where SITL did."""
    flight = read_flight(FIXTURES / "steps.tlog")
    stub = fly_on_stub(flight, speedup=5.0)
    errors = np.linalg.norm(stub - flight.position_at(slot_ends(flight)), axis=-1)
    assert _rms(errors) <= 0.5, f"stub against SITL: {_rms(errors):.3f} m RMS per slot"


PX4_FIXTURES = FIXTURES.parent / "px4"
PX4 = response_params("px4")


@pytest.mark.parametrize("name", ["walk", "ramps"])
def test_the_px4_model_flies_as_px4_sitl_did_under_the_same_commands(name):
    """PX4 SITL (SIH) in OFFBOARD under a mission's waypoints (benchmarks/px4_response_record.py;
    the link's 10 Hz keep-alive re-sends dropped): the fitted linear loops end each slot
    within 0.44-0.62 m RMS of where PX4 did, against metres of lag."""
    flight = read_flight(PX4_FIXTURES / f"{name}.tlog", repeats=False)
    assert len(flight.command_s) >= 70 and not flight.with_velocity.any()
    errors = slot_errors(PX4, flight)
    assert _rms(errors) <= 0.7, f"{name}: {_rms(errors):.3f} m RMS per slot"
    lag = np.linalg.norm(flight.position_at(slot_ends(flight)) - flight.target_m, axis=-1)
    assert lag.mean() > 3 * _rms(errors)
    linear = ("position_gain_h_per_s", "velocity_gain_h_per_s", "position_gain_z_per_s",
              "velocity_gain_z_per_s")  # fmt: skip
    shaped = dataclasses.replace(PX4, **dict.fromkeys(linear))
    assert _rms(slot_errors(shaped, flight)) > 1.5 * _rms(errors)  # the linear loops matter


def test_the_px4_model_speaks_the_speeds_px4_reported():
    params = json.loads((PX4_FIXTURES / "walk.json").read_text())["parameters"]
    assert PX4.speed_h_mps == params["MPC_XY_VEL_MAX"]
    assert (PX4.speed_up_mps, PX4.speed_down_mps) == (
        params["MPC_Z_VEL_MAX_UP"], params["MPC_Z_VEL_MAX_DN"])  # fmt: skip


@pytest.mark.parametrize(
    ("params", "fixtures", "repeats"),
    [(ARDUCOPTER, [FIXTURES / f"{n}.tlog" for n in POSITION_ONLY], True),
     (PX4, [PX4_FIXTURES / f"{n}.tlog" for n in ("walk", "ramps")], False)],
    ids=["arducopter", "px4"],
)  # fmt: skip
def test_the_recorded_fit_error_is_what_the_fixtures_give(params, fixtures, repeats):
    """fit_rms_m (the position error the beams are made robust to) is the fixtures' RMS."""
    errors = np.concatenate(
        [slot_errors(params, read_flight(f, repeats=repeats)) for f in fixtures]
    )
    assert _rms(errors) == pytest.approx(params.fit_rms_m, abs=0.005)
