"""401 without or with a wrong token on every /api/v1 route; 422 naming the field for every
bad field, and nothing launched for a rejected request."""

from __future__ import annotations

import httpx
import pytest
from websockets.exceptions import InvalidStatus

from tests.api.live_service import TOKEN

GOOD = {"policy": "hover-zf", "vehicles": {"stub": 2}, "slots": 30, "time_scale": 20}
PROTECTED = [
    ("GET", "/missions"),
    ("POST", "/missions"),
    ("GET", "/missions/1"),
    ("POST", "/missions/1/abort"),
    ("GET", "/missions/1/telemetry"),
    ("GET", "/policies"),
    ("GET", "/metrics"),
]


@pytest.mark.parametrize(("method", "path"), PROTECTED)
@pytest.mark.parametrize("token", [None, "wrong-token", TOKEN + "x", TOKEN[:-1]])
def test_401_without_or_with_a_wrong_token(shared_service, method, path, token):
    with (
        shared_service.client(token=token)
        if token
        else httpx.Client(base_url=f"{shared_service.base_url}/api/v1") as anonymous
    ):
        response = anonymous.request(method, path, json=GOOD if method == "POST" else None)
    assert response.status_code == 401, response.text
    assert response.headers["www-authenticate"] == "Bearer"


def test_healthz_is_open_and_the_rest_needs_the_token(shared_service):
    response = httpx.get(f"{shared_service.base_url}/api/v1/healthz")
    assert response.status_code == 200 and response.json()["status"] == "ok"
    with shared_service.client() as client:
        assert client.get("/policies").status_code == 200


@pytest.mark.parametrize("token", [None, "wrong-token"])
def test_stream_refuses_a_missing_or_wrong_token(shared_service, token):
    url = f"ws://127.0.0.1:{shared_service.port}/api/v1/missions/1/stream"
    from websockets.sync.client import connect

    with pytest.raises(InvalidStatus) as refused:
        connect(url + (f"?token={token}" if token else ""), open_timeout=10)
    assert refused.value.response.status_code == 401


BAD_FIELDS = [
    ({"policy": "no-such-policy"}, "policy", "unknown name"),
    ({"policy": ""}, "policy", "at least 1 character"),
    ({"vehicles": {"stub": 0}}, "vehicles", "greater than or equal to 1"),
    ({"vehicles": {"stub": 17}}, "vehicles", "less than or equal to 16"),
    ({"vehicles": []}, "vehicles", "1..16"),
    ({"vehicles": [f"udpout:127.0.0.1:{14550 + i}" for i in range(17)]}, "vehicles", "1..16"),
    ({"vehicles": ["udpout:127.0.0.1:1", "udpout:127.0.0.1:1"]}, "vehicles", "only once"),
    (
        {"vehicles": ["http://127.0.0.1:80", "udpout:127.0.0.1:2"]},
        "vehicles",
        "should look like udpin:HOST:PORT",
    ),
    ({"vehicles": ["udpout:127.0.0.1:70000", "udpout:127.0.0.1:2"]}, "vehicles", "1..65535"),
    ({"policy": "trained-n4"}, "vehicles", "flies N = 4 UAVs, got 2"),
    ({"link": "carrier-pigeon"}, "link", "'kinematic', 'mavlink' or 'mavsdk'"),
    (
        {"link": "kinematic", "vehicles": ["udpout:127.0.0.1:1", "udpout:127.0.0.1:2"]},
        "vehicles",
        "in-process",
    ),
    ({"slots": 0}, "slots", "greater than or equal to 1"),
    ({"slots": 100001}, "slots", "less than or equal to 100000"),
    ({"slot_period_s": 0}, "slot_period_s", "greater than 0"),
    ({"slot_period_s": -1.0}, "slot_period_s", "greater than 0"),
    ({"time_scale": 0}, "time_scale", "greater than 0"),
    ({"heartbeat_timeout_s": 0}, "heartbeat_timeout_s", "greater than 0"),
    ({"on_vehicle_lost": "panic"}, "on_vehicle_lost", "'continue' or 'return_all'"),
    ({"config": {"n_uavs": 3}}, "vehicles", "config.n_uavs = 3"),
    ({"config": {"no_such_key": 1}}, "config.no_such_key", "unknown key"),
    ({"config": {"slot_duration_s": 0}}, "config.slot_duration_s", "greater than 0"),
    ({"geofence_max_m": [10, 10, 5]}, "geofence_max_m", "altitude_floor_m"),
    ({"surprise": 1}, "surprise", "Extra inputs are not permitted"),
    (
        {"scenario": "nowhere"},
        "scenario",
        "unknown name 'nowhere' (known: any-target, far-target, intruders, paper, turning-target, "
        "two-targets)",
    ),
    ({"scenario": 3}, "scenario", "valid string"),
    (
        {"config": {"scenario": "nowhere"}},
        "config.scenario",
        "known: any-target, far-target, intruders, paper, turning-target",
    ),
    ({"config": {"scenario": "far-target"}}, "config.scenario", "differs from scenario"),
    (
        {"config": {"target_start_position_m": [180, 90, -10]}},
        "config.target_start_position_m",
        "below altitude_floor_m (allowed range: >= 10.0 m)",
    ),
    (
        {"config": {"target_start_position_m": [40, 10, 75]}},
        "config.target_start_position_m",
        "inside min_target_standoff_m (allowed range: >= 20.0 m",
    ),
    (
        {"targets": [{"start_position_m": [5000, 0, 70], "start_velocity_mps": [0, 0, 0]}]},
        "targets.0.start_position_m",
        "must start inside the geofence",
    ),
]


@pytest.mark.parametrize(
    ("change", "field", "reason"),
    BAD_FIELDS,
    ids=[f"{f}-{i}" for i, (_, f, _) in enumerate(BAD_FIELDS)],
)
def test_422_names_the_field_and_the_reason_and_launches_nothing(
    shared_service, change, field, reason
):
    with shared_service.client() as client:
        body = {**GOOD, "config": {}, **change}
        response = client.post("/missions", json=body)
        assert response.status_code == 422, response.text
        errors = response.json()["detail"]
        located = [e for e in errors if ".".join(map(str, e["loc"][1:])).startswith(field)]
        assert located, errors
        assert any(reason in e["msg"] for e in located), errors
        assert not any("(?:" in e["msg"] for e in errors), errors  # words, not a regex
        assert not any("np." in e["msg"] for e in errors), errors  # numbers, not numpy reprs
        assert client.get("/missions").json()["total"] == 0
    assert shared_service.child_pids() == []  # no stub vehicle was started


def test_policies_list_baselines_and_trained_manifests(shared_service):
    with shared_service.client() as client:
        policies = {p["name"]: p for p in client.get("/policies").json()}
    assert {"hover-zf", "hover-mrt", "random"} <= policies.keys()
    assert policies["hover-zf"]["kind"] == "baseline" and policies["hover-zf"]["n_uavs"] is None
    trained = policies["trained-n4"]
    assert trained["kind"] == "trained" and trained["n_uavs"] == 4
    assert trained["scenario"] == "paper" and policies["hover-zf"]["scenario"] is None
    assert trained["manifest"]["evaluation"] == {"policy": {"mean_pcrb_trace": 1.0}}


def test_unknown_missions_are_404(shared_service):
    with shared_service.client() as client:
        for method, path in [
            ("GET", "/missions/999"),
            ("POST", "/missions/999/abort"),
            ("GET", "/missions/999/telemetry"),
        ]:
            assert client.request(method, path).status_code == 404
        assert client.get("/missions", params={"limit": 0}).status_code == 422
        assert client.get("/missions/1/telemetry", params={"after": -1}).status_code == 422


def test_openapi_and_its_docs_are_served_without_a_cdn(shared_service):
    base = shared_service.base_url
    schema = httpx.get(f"{base}/openapi.json").json()
    assert {
        "/api/v1/missions",
        "/api/v1/missions/{mission_id}",
        "/api/v1/policies",
        "/api/v1/missions/{mission_id}/telemetry",
        "/api/v1/healthz",
    } <= schema["paths"].keys()
    page = httpx.get(f"{base}/docs").text
    assert "/docs-assets/swagger-ui-bundle.js" in page and "cdn" not in page.lower()
    assert httpx.get(f"{base}/docs-assets/swagger-ui-bundle.js").status_code == 200
    request = schema["components"]["schemas"]["MissionCreate"]["properties"]
    assert request["scenario"]["enum"] == [
        "any-target", "far-target", "intruders", "paper", "turning-target", "two-targets"
    ]  # fmt: skip
    assert request["scenario"]["default"] == "paper"
    assert "trained for the mission's own geometry" in request["policy"]["description"]
    dashboard = httpx.get(f"{base}/").text
    assert "app.js" in dashboard and "http" not in dashboard.split("<body>")[1].replace(
        'href="docs"', ""
    )
