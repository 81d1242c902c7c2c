"""An autopilot that takes its vehicle out of the mission: a failsafe (GPS loss, low
battery) or an operator at another ground station. The stub answers as ArduCopter does
(sim.flight); the runner must notice, stop commanding that vehicle, say why, and apply
``on_vehicle_lost``."""

from __future__ import annotations

import threading

import pytest

from swarm_isac.mission.modes import ARDUCOPTER_MODES
from tests.mission.helpers import SCALE, Recorder, fly, stub_spec
from tests.sim.gcs import Gcs, mavlink

REAL32, ARMED = mavlink.MAV_PARAM_TYPE_REAL32, mavlink.MAV_MODE_FLAG_SAFETY_ARMED


def param_set(g: Gcs, name: str, value: float) -> None:
    """PARAM_SET from a second ground station, as SITL's faults are injected; resent until
    the PARAM_VALUE echo comes back, as a ground station does."""
    for _ in range(3):
        g.drain()
        g.conn.mav.param_set_send(g.sysid, 1, name.encode(), value, REAL32)
        echo = g.wait("PARAM_VALUE", lambda m: m.param_id == name, timeout=1.0)
        if echo is not None:
            assert echo.param_value == pytest.approx(value), name
            return
    raise AssertionError(f"no PARAM_VALUE echo for {name}")


def inject_at(slot: int, action) -> tuple[Recorder, threading.Event]:
    done = threading.Event()

    def hook(record):
        if record["slot"] == slot and not done.is_set():
            action()
            done.set()

    return Recorder(hook), done


def last_heartbeat(g: Gcs):
    g.drain()
    return g.wait("HEARTBEAT", timeout=1.5)


def test_gps_loss_lands_the_vehicle_and_the_others_fly_on(stub_swarm):
    swarm = stub_swarm(2, speedup=SCALE, origin_delay_s=0.0)
    other = Gcs(swarm.connection_strings[1])  # a second GCS: SITL's second MAVLink port
    rec, injected = inject_at(10, lambda: param_set(other, "SIM_GPS1_ENABLE", 0))
    summary = fly(stub_spec(swarm.connection_strings, slots=200), rec)
    assert injected.is_set()
    assert summary["state"] == "completed", summary["reason"]
    assert summary["slots_flown"] == 200 and summary["lost_vehicles"] == [1]
    [out] = summary["out_of_mission"]
    assert (out["vehicle"], out["cause"], out["mode"], out["phase"]) == (
        1,
        "mode",
        "LAND",
        "tracking",
    )
    assert out["status_texts"][-2:] == ["EKF variance", "EKF Failsafe: changed to LAND Mode"]
    assert (
        "left the mission: in LAND, not GUIDED" in out["reason"] and "EKF variance" in out["reason"]
    )
    assert out["reason"] in summary["reason"]
    left_at = next(r["slot"] for r in rec.records if r["vehicles"][1]["left_mission"])
    assert left_at > 10 and out["slot"] >= 10
    assert rec.records[-1]["vehicles"][1]["left_mission"] == out["reason"]
    assert rec.records[-1]["vehicles"][0]["left_mission"] is None
    # never commanded again: no BRAKE / RTL in the return, its own LAND ran to the ground
    landed = other.wait("HEARTBEAT", lambda m: not m.base_mode & ARMED, timeout=10.0)
    assert landed is not None and landed.custom_mode == ARDUCOPTER_MODES["LAND"]
    other.close()


def test_low_battery_rtl_with_return_all_brings_everyone_home(stub_swarm):
    params = {"BATT_FS_LOW_ACT": 2, "BATT_LOW_TIMER": 1}
    swarm = stub_swarm(2, speedup=SCALE, origin_delay_s=0.0, params=params)
    other = Gcs(swarm.connection_strings[0])
    rec, injected = inject_at(10, lambda: param_set(other, "SIM_BATT_VOLTAGE", 10.0))
    spec = stub_spec(swarm.connection_strings, slots=400, on_vehicle_lost="return_all")
    summary = fly(spec, rec)
    assert injected.is_set()
    assert summary["state"] == "aborted" and 10 < summary["slots_flown"] < 400
    [out] = summary["out_of_mission"]
    assert (out["vehicle"], out["cause"], out["mode"]) == (0, "mode", "RTL")
    assert out["status_texts"][-2:] == ["Battery 1 is low 10.00V used 0 mAh", "Battery Failsafe"]
    assert "all return (on_vehicle_lost = return_all)" in summary["reason"]
    hb = last_heartbeat(other)
    assert hb.custom_mode == ARDUCOPTER_MODES["RTL"]  # its own RTL, not the mission's BRAKE


def test_an_operator_taking_a_vehicle_over_is_left_alone(stub_swarm):
    swarm = stub_swarm(2, speedup=SCALE, origin_delay_s=0.0)
    operator = Gcs(swarm.connection_strings[0])
    loiter = ARDUCOPTER_MODES["LOITER"]
    rec, injected = inject_at(10, lambda: (operator.drain(), operator.set_mode(loiter)))
    summary = fly(stub_spec(swarm.connection_strings, slots=100), rec)
    assert injected.is_set()
    assert summary["state"] == "completed" and summary["slots_flown"] == 100
    [out] = summary["out_of_mission"]
    assert (out["vehicle"], out["cause"], out["mode"]) == (0, "mode", "LOITER")
    assert "vehicle 0" in out["reason"] and "in LOITER, not GUIDED" in out["reason"]
    # the mission returned and landed vehicle 1 only; vehicle 0 still loiters, armed
    hb = last_heartbeat(operator)
    assert hb.custom_mode == loiter and hb.base_mode & ARMED
    assert rec.records[-1]["vehicles"][1]["left_mission"] is None
    operator.close()


def test_px4_offboard_loss_is_a_departure_too(stub_swarm):
    """The stub's PX4 leaves OFFBOARD when setpoints stop; a vehicle the mission no longer
    streams to (here: an operator's mode change to Hold) is out of it, not fought over."""
    swarm = stub_swarm(2, flavour="px4", speedup=SCALE, origin_delay_s=0.0)
    operator = Gcs(swarm.connection_strings[1])
    hold = lambda: (operator.drain(), operator.set_mode(4, 3))  # noqa: E731 -- AUTO.LOITER
    rec, injected = inject_at(10, hold)
    summary = fly(stub_spec(swarm.connection_strings, slots=100), rec)
    assert injected.is_set() and summary["state"] == "completed", summary["reason"]
    [out] = summary["out_of_mission"]
    assert (out["vehicle"], out["mode"]) == (1, "AUTO.LOITER")
    assert "not OFFBOARD" in out["reason"]
    operator.close()
