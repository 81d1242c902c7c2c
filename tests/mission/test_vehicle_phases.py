"""Every vehicle's live state through the whole mission: its phase (climb to landed), where it
is (mission ENU, geodetic, height), its battery and its link, on stub vehicles over both
links; and what each phase means (``telemetry.vehicle_phase``)."""

from __future__ import annotations

import numpy as np
import pytest

from swarm_isac.mission.frames import VehicleFrame
from swarm_isac.mission.links.base import VehicleState
from swarm_isac.mission.spec import VehiclePhase
from swarm_isac.mission.telemetry import vehicle_phase
from tests.mission.helpers import SCALE, Recorder, stub_spec

FLIGHT = ["climbing", "transit", "tracking", "returning", "landing", "landed"]


class VehicleRecorder(Recorder):
    def __init__(self) -> None:
        super().__init__()
        self.reports: list[list[dict]] = []

    def on_vehicles(self, reports):
        self.reports.append(reports)


def phases_of(reports: list[list[dict]], i: int) -> list[str]:
    """Vehicle i's phases in the order they were reported, each once."""
    seen: list[str] = []
    for r in reports:
        if not seen or seen[-1] != r[i]["phase"]:
            seen.append(r[i]["phase"])
    return seen


@pytest.mark.parametrize(("flavour", "link"), [("ardupilot", "mavlink"), ("px4", "mavsdk")])
def test_every_vehicle_reports_its_phase_position_and_battery_until_it_has_landed(
    stub_swarm, flavour, link
):
    from swarm_isac.mission.runner import MissionRunner

    swarm = stub_swarm(2, flavour=flavour, speedup=SCALE)
    rec = VehicleRecorder()
    runner = MissionRunner(stub_spec(swarm.connection_strings, link=link, slots=10), rec)
    seen: list[tuple[list, tuple | None]] = []  # (the report's geodetic, the vehicle's own)
    rec.hook = lambda record: seen.extend(
        (v["geodetic"], link.state().geodetic)
        for v, link in zip(record["vehicles"], runner.links, strict=True)
    )
    summary = runner.run()
    assert summary["state"] == "completed", summary["reason"]
    assert summary["reason"] == "all 10 slots flown; all vehicles landed"
    assert summary["all_vehicles_landed"] is True
    for i in range(2):
        assert phases_of(rec.reports, i) == ["preflight", "arming", *FLIGHT], i
    # the view during the return is the vehicles', not their last tracking position
    returning = [r for r in rec.reports if r[0]["phase"] in ("returning", "landing")]
    heights = np.array([[v["height_m"] for v in r] for r in returning])
    tracking_height = rec.records[-1]["vehicles"][0]["height_m"]
    assert tracking_height > 30.0 and heights.max() >= tracking_height - 1.0
    assert len(returning) >= 5 and heights[-1].max() < 0.5 * tracking_height
    last = rec.reports[-1]
    assert all(abs(v["height_m"]) <= 1.0 and not v["armed"] for v in last)
    for v in last:
        assert v["battery_v"] == pytest.approx(12.6, abs=0.01)
        assert v["connected"] and 0.0 <= v["link_age_s"] < 2.0
    if link == "mavlink":  # it reads the stub's SYS_STATUS and GLOBAL_POSITION_INT
        assert all(v["battery_pct"] == 90.0 for v in last)
        # the report's lat/lon/alt (the mission frame through bs_geodetic) is the vehicle's
        # own, within the slot of motion that may lie between the two reads
        assert len(seen) == 20
        for (lat, lon, alt), (glat, glon, galt) in seen:
            north_m = (lat - glat) * 111_320.0
            east_m = (lon - glon) * 111_320.0 * np.cos(np.radians(glat))
            assert np.hypot(north_m, east_m) < 1.0 and abs(alt - galt) < 1.0


STATE = VehicleState(armed=True, mode="RTL")


@pytest.mark.parametrize(
    ("commanded", "state", "departure", "height_m", "from_home_m", "expected"),
    [
        ("tracking", STATE, "silent", 40.0, 50.0, "lost"),
        ("tracking", VehicleState(armed=True, mode="RTL"), "mode", 40.0, 50.0, "left"),
        ("tracking", VehicleState(armed=False), "disarmed", 40.0, 50.0, "disarmed"),
        ("tracking", VehicleState(armed=False), "mode", 0.3, 0.0, "landed"),
        ("preflight", VehicleState(armed=False), None, 0.0, 0.0, "preflight"),
        ("arming", VehicleState(armed=False), None, 0.0, 0.0, "arming"),
        ("returning", STATE, None, 40.0, 50.0, "returning"),
        ("returning", STATE, None, 40.0, 2.5, "returning"),
        ("returning", STATE, None, 40.0, 1.5, "landing"),
        ("returning", VehicleState(armed=True, mode="AUTO.LAND"), None, 9.0, 3.0, "landing"),
        ("returning", VehicleState(armed=False), None, -0.2, 0.1, "landed"),
        ("returning", VehicleState(armed=False), None, None, None, "disarmed"),
    ],
)
def test_what_each_phase_means(commanded, state, departure, height_m, from_home_m, expected):
    phase = vehicle_phase(VehiclePhase(commanded), state, departure, height_m, from_home_m)
    assert phase == VehiclePhase(expected)


def test_mission_frame_round_trip_keeps_geodetic_consistent():
    """mission_to_geodetic inverts the vehicle frame's geodesy: a vehicle's EKF origin, placed
    in the mission frame, comes back as that origin."""
    from swarm_isac.mission.frames import mission_to_geodetic

    bs = (51.0, -1.5, 80.0)
    origin = (51.0012, -1.4987, 83.5)
    frame = VehicleFrame(origin, bs, (0.0, 0.0, 10.0))
    back = mission_to_geodetic(frame.origin_in_mission(), bs, (0.0, 0.0, 10.0))
    assert back == pytest.approx(origin, abs=1e-9)
