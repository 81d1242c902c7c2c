"""Missions end to end: start, watch over the WebSocket, finish; telemetry; two at once."""

from __future__ import annotations

import json
import threading
import time

import pytest

from swarm_isac.config import load_config
from swarm_isac.policies import FALLBACK_POLICY, default_policy
from swarm_isac.policies.shipped import flies_geometry, manifest_scenario, shipped_manifests
from tests.api.live_service import wait_for_mission, watch
from tests.mission.helpers import mission_system

MINIMAL = {"policy": "hover-zf", "vehicles": {"stub": 2}, "slots": 30, "time_scale": 20}


def test_start_watch_and_finish(service, client):
    response = client.post("/missions", json=MINIMAL)
    assert response.status_code == 201, response.text
    mission = response.json()
    assert {"id", "state", "reason", "slot"} <= mission.keys()
    assert mission["state"] in {"created", "preflight"} and mission["slot"] == 0

    seen: list[tuple[str, bool]] = []  # (state, has a summary) as a poller saw them

    def poll() -> None:
        with service.client() as poller:
            while True:
                now = poller.get(f"/missions/{mission['id']}").json()
                seen.append((now["state"], now["summary"] is not None))
                if now["state"] in ("completed", "aborted", "failed"):
                    return
                time.sleep(0.005)

    poller = threading.Thread(target=poll)
    poller.start()
    messages = watch(service, mission["id"])
    poller.join(timeout=30)
    # no reader sees the mission ended without its summary
    assert seen[-1] == ("completed", True) and ("completed", False) not in seen
    slots = [m["record"]["slot"] for m in messages if m["type"] == "slot"]
    assert slots == list(range(1, 31))
    assert messages[-1]["type"] == "state" and messages[-1]["final"]
    assert messages[-1]["state"] == "completed", messages[-1]
    assert [m["state"] for m in messages if m["type"] == "state"][:3] == [
        "preflight",
        "taking_off",
        "tracking",
    ] or messages[0]["type"] == "state"
    assert all(len(m["record"]["uav_positions"]) == 2 for m in messages if m["type"] == "slot")

    done = client.get(f"/missions/{mission['id']}").json()
    assert done["state"] == "completed" and done["slot"] == 30
    assert service.child_pids() == []  # its stub vehicles were stopped with it
    assert done["latest"]["slot"] == 30 and done["latest"]["pcrb_trace"] > 0
    assert len(done["vehicle_states"]) == 2
    assert done["summary"]["slots_flown"] == 30
    assert [t["state"] for t in done["transitions"]][-2:] == ["returning", "completed"]
    assert len(done["vehicles"]) == 2 and all(
        v.startswith("udpout:127.0.0.1:") for v in done["vehicles"]
    )

    page = client.get(f"/missions/{mission['id']}/telemetry", params={"after": 10, "limit": 5})
    assert [r["slot"] for r in page.json()["items"]] == [11, 12, 13, 14, 15]
    assert page.json()["next_after"] == 15

    # a finished mission's stream replays its slots, then its final state
    replay = watch(service, mission["id"])
    assert [m["record"]["slot"] for m in replay if m["type"] == "slot"] == list(range(1, 31))
    assert replay[-1] == {**messages[-1], "summary": done["summary"]}

    listing = client.get("/missions", params={"limit": 1}).json()
    assert listing["total"] == 1 and listing["items"][0]["id"] == mission["id"]
    metrics = client.get("/metrics").text
    assert "swarm_isac_missions_started_total 1.0" in metrics
    assert 'swarm_isac_missions_finished_total{state="completed"} 1.0' in metrics
    assert "swarm_isac_mission_slots_total 30.0" in metrics
    assert 'swarm_isac_missions_stored{state="completed"} 1.0' in metrics


def test_a_far_target_mission_without_a_policy_flies_the_best_shipped_and_says_so(service, client):
    body = {
        "vehicles": {"stub": 2},
        "link": "kinematic",
        "scenario": "far-target",
        "slots": 5,
        "time_scale": 50,
        "config": {"power_w": 4.0},
    }
    response = client.post("/missions", json=body)
    assert response.status_code == 201, response.text
    mission = response.json()
    best = default_policy(mission_system("far-target", power_w=4.0))  # the vehicles it flies
    assert (mission["scenario"], mission["policy"]) == ("far-target", best)
    assert mission["request"]["scenario"] == "far-target"
    assert mission["request"]["policy"] == best
    config = mission["system_config"]
    assert config["scenario"] == "far-target" and config["power_w"] == 4.0
    assert config["target_start_position_m"] == [200.0, 0.0, 80.0]
    assert watch(service, mission["id"])[-1]["state"] == "completed"
    done = client.get(f"/missions/{mission['id']}").json()
    assert done["scenario"] == "far-target" and done["summary"]["scenario"] == "far-target"
    assert done["latest"]["target_truth"][0] < 200.0  # it flew the far target (vx = -1 m/s)
    assert client.get("/missions").json()["items"][0]["scenario"] == "far-target"


@pytest.mark.parametrize(
    ("scenario", "n", "link"), [("paper", 2, "mavlink"), ("two-targets", 4, "mavsdk")]
)
def test_the_start_form_is_told_what_its_default_would_fly(client, scenario, n, link):
    """POST /policies/default names what the same request flies without a policy (the
    rule of every command, for its link's vehicles), launches nothing, and refuses a bad
    request (its policy included) as POST /missions would, naming the field."""
    body = {"vehicles": {"stub": n}, "link": link, "scenario": scenario, "policy": "random"}
    response = client.post("/policies/default", json=body)
    assert response.status_code == 200, response.text
    system = mission_system(scenario, n, link)
    assert response.json() == {
        "policy": default_policy(system), "n_uavs": n,
        "vehicle_response": system.vehicle_response,
    }  # fmt: skip
    assert client.get("/missions").json()["total"] == 0
    for field, value in (("slots", 0), ("policy", "no-such-policy")):
        bad = client.post("/policies/default", json={**body, field: value})
        assert bad.status_code == 422 and field in bad.text, bad.text


def test_a_mission_with_its_own_target_start_never_flies_a_policy_trained_elsewhere(client):
    """The default-policy rule through the API: a mission that sets the target's start gets
    a policy trained for that geometry or for a family (any-target), else the planner."""
    own = {"target_start_position_m": [150.0, 80.0, 80.0], "target_start_velocity_mps": [1, -1, 0]}
    body = {"vehicles": {"stub": 2}, "link": "kinematic", "slots": 3, "time_scale": 50}
    for scenario in ("paper", "far-target"):
        response = client.post("/missions", json={**body, "scenario": scenario, "config": own})
        assert response.status_code == 201, response.text
        mission = response.json()
        sets = ["target_start_position_m=[150, 80, 80]", "target_start_velocity_mps=[1, -1, 0]"]
        cfg = load_config(None, sets, scenario=scenario)
        assert mission["policy"] == default_policy(mission_system(scenario, **own))
        manifest = shipped_manifests().get(mission["policy"])
        if manifest is None:
            assert mission["policy"] == FALLBACK_POLICY
        else:
            assert flies_geometry(manifest, cfg) in ("own", "family")
            assert manifest_scenario(manifest) == "any-target"
        assert mission["policy"] not in ("res-happo-paper-n2", "res-happo-far-target-n2")
        assert mission["system_config"]["target_start_position_m"] == [150.0, 80.0, 80.0]
    listed = {p["name"]: p for p in client.get("/policies").json()}
    far = listed["res-happo-far-target-n2"]["trained_geometry"]
    assert far["target_start_position_m"] == [200.0, 0.0, 80.0] and far["target_family"] is None
    assert far["description"].startswith("one geometry")
    assert listed["mpc-zf"]["kind"] == "baseline" and listed["mpc-zf"]["trained_geometry"] is None


def test_a_mission_with_two_targets_streams_both_and_flies_no_single_target_policy(service, client):
    targets = [
        {"start_position_m": [60, 0, 60], "start_velocity_mps": [-1, 1, -1]},
        {"start_position_m": [-40, 110, 80], "motion": {"model": "coordinated_turn"}},
    ]
    body = {"vehicles": {"stub": 2}, "link": "kinematic", "slots": 12, "time_scale": 50}
    response = client.post("/missions", json={**body, "targets": targets})
    assert response.status_code == 201, response.text
    mission = response.json()
    assert mission["policy"] == FALLBACK_POLICY  # no shipped policy flies these two targets
    assert len(mission["system_config"]["targets"]) == 2
    messages = watch(service, mission["id"])
    assert messages[-1]["state"] == "completed", messages[-1]
    records = [m["record"] for m in messages if m["type"] == "slot"]
    assert len(records) == 12
    for record in records:
        assert [len(t["covariance"]) for t in record["targets"]] == [6, 6]
        assert record["pcrb_trace"] == pytest.approx(
            sum(t["pcrb_trace"] for t in record["targets"])
        )
    page = client.get(f"/missions/{mission['id']}/telemetry", params={"limit": 3}).json()
    assert [len(r["targets"]) for r in page["items"]] == [2, 2, 2]
    done = client.get(f"/missions/{mission['id']}").json()
    assert len(done["summary"]["per_target_mean_pcrb_trace"]) == 2
    bad = client.post("/missions", json={**body, "targets": [{"start_velocity_mps": [0, 0, 0]}]})
    assert bad.status_code == 422
    assert bad.json()["detail"][0]["loc"] == ["body", "targets", 0, "start_position_m"]


def test_two_missions_at_once_on_separate_vehicles(service, client, stub_swarm):
    own = stub_swarm(2, speedup=20)
    first = client.post("/missions", json=MINIMAL).json()
    second = client.post("/missions", json={**MINIMAL, "vehicles": own.connection_strings})
    assert second.status_code == 201, second.text
    second = second.json()
    clash = client.post("/missions", json={**MINIMAL, "vehicles": own.connection_strings})
    assert clash.status_code == 409 and "is flying mission" in clash.json()["detail"]
    ends = {m: watch(service, m)[-1] for m in (first["id"], second["id"])}
    assert {e["state"] for e in ends.values()} == {"completed"}, ends
    a, b = (client.get(f"/missions/{m}").json() for m in (first["id"], second["id"]))
    assert b["vehicles"] == own.connection_strings
    assert not set(a["vehicles"]) & set(b["vehicles"])
    assert a["slot"] == b["slot"] == 30


def modes_until_landed(client, mission_id: int) -> set[str]:
    """The vehicle modes GET /missions/{id} shows while the mission is returning."""
    modes = set()
    while True:
        live = client.get(f"/missions/{mission_id}").json()
        if live["state"] != "returning":
            return modes
        modes |= {v["mode"] for v in live["vehicle_states"]}
        time.sleep(0.05)


def test_abort_mid_flight_holds_then_returns(service, client):
    mission = client.post("/missions", json={**MINIMAL, "slots": 100000, "time_scale": 10}).json()
    with service.stream(mission["id"]) as ws:
        for text in ws:
            message = json.loads(text)
            if message["type"] == "slot" and message["record"]["slot"] >= 3:
                break
        response = client.post(f"/missions/{mission['id']}/abort", json={"reason": "test abort"})
        assert response.status_code == 202, response.text
        modes_while_returning = set()
        rest = []
        for text in ws:
            rest.append(json.loads(text))
            if rest[-1]["type"] == "state" and rest[-1]["state"] == "returning":
                modes_while_returning = modes_until_landed(client, mission["id"])
    changes = [m["state"] for m in rest if m["type"] == "state" and not m["final"]]
    assert changes[-2:] == ["returning", "aborted"], changes
    assert rest[-1]["final"] and rest[-1]["state"] == "aborted"
    assert rest[-1]["reason"].startswith("test abort")
    done = client.get(f"/missions/{mission['id']}").json()
    assert done["state"] == "aborted" and done["slot"] < 100000
    assert [t["state"] for t in done["transitions"]][-2:] == ["returning", "aborted"]
    # the vehicles were sent home (ArduPilot RTL) and had landed and disarmed at the end
    assert modes_while_returning & {"BRAKE", "RTL", "LAND"}, modes_while_returning
    assert done["vehicle_states"] and not any(v["armed"] for v in done["vehicle_states"])
    assert [v["phase"] for v in done["vehicle_states"]] == ["landed", "landed"]
    assert rest[-1]["reason"] == "test abort; all vehicles landed"
    # the stream followed each vehicle down: its phase and its height, not its last slot's
    reports = [m["vehicles"] for m in rest if m["type"] == "vehicles"]
    for i in range(2):
        phases = [r[i]["phase"] for r in reports]
        assert {"returning", "landing"} <= set(phases) and phases[-1] == "landed", phases
        heights = [r[i]["height_m"] for r in reports]
        assert max(heights) > 20.0 and abs(heights[-1]) <= 1.0, heights
    again = client.post(f"/missions/{mission['id']}/abort")
    assert again.status_code == 409


@pytest.mark.parametrize("link", ["kinematic", "mavsdk"])
def test_other_links_fly_stub_missions(service, client, link):
    """kinematic: in-process vehicles; mavsdk: PX4-flavoured stub vehicles."""
    mission = client.post("/missions", json={**MINIMAL, "link": link}).json()
    messages = watch(service, mission["id"])
    assert messages[-1]["state"] == "completed", messages[-1]
    assert [m["record"]["slot"] for m in messages if m["type"] == "slot"] == list(range(1, 31))


def test_a_late_subscriber_gets_every_slot_once(service, client):
    """Joining mid-mission: the stored slots first, then the live ones, no gap, no repeat;
    ``after`` skips the older ones."""
    mission = client.post(
        "/missions", json={**MINIMAL, "link": "kinematic", "slots": 60, "time_scale": 10}
    ).json()
    wait_for_mission(client, mission["id"], lambda m: m["slot"] >= 5)
    late = watch(service, mission["id"])
    assert [m["record"]["slot"] for m in late if m["type"] == "slot"] == list(range(1, 61))
    assert late[-1]["final"] and late[-1]["state"] == "completed"
    tail = [
        m["record"]["slot"] for m in watch(service, mission["id"], after=50) if m["type"] == "slot"
    ]
    assert tail == list(range(51, 61))
