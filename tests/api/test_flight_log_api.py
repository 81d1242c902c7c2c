"""A mission's downloads: GET /missions/{id}/tlog (its MAVLink logs, zipped or one
vehicle's; clear 404s), telemetry.csv (the rows of its telemetry.csv) and report.html (one
self-contained file); the ``forward`` field's validation."""

from __future__ import annotations

import csv
import io
import re
import zipfile
from collections import Counter

from pymavlink import mavutil

from tests.api.live_service import watch


def heartbeats_by_system(data: bytes, tmp_path) -> Counter:
    path = tmp_path / "replayed.tlog"
    path.write_bytes(data)
    log = mavutil.mavlink_connection(str(path))
    counts: Counter = Counter()
    while (msg := log.recv_match(type="HEARTBEAT")) is not None:
        counts[msg.get_srcSystem()] += 1
    log.close()
    return counts


def test_a_mission_s_flight_logs_csv_and_report_download(service, client, stub_swarm, tmp_path):
    swarm = stub_swarm(2, speedup=20)
    body = {"policy": "hover-zf", "vehicles": swarm.connection_strings, "slots": 10,
            "time_scale": 20, "forward": ["udpout:127.0.0.1:9"]}  # fmt: skip
    response = client.post("/missions", json=body)
    assert response.status_code == 201, response.text
    mission_id = response.json()["id"]
    assert response.json()["request"]["forward"] == ["udpout:127.0.0.1:9"]
    assert watch(service, mission_id)[-1]["state"] == "completed"

    got = client.get(f"/missions/{mission_id}/tlog")
    assert got.status_code == 200, got.text
    assert got.headers["content-type"] == "application/zip"
    assert f'filename="mission-{mission_id}-tlogs.zip"' in got.headers["content-disposition"]
    with zipfile.ZipFile(io.BytesIO(got.content)) as archive:
        assert archive.namelist() == ["vehicle-0.tlog", "vehicle-1.tlog"]
        logs = [archive.read(name) for name in archive.namelist()]
    for i, data in enumerate(logs):
        beats = heartbeats_by_system(data, tmp_path)
        assert beats[i + 1] >= 2 and beats[255] >= 2, beats  # the vehicle's and ours

    one = client.get(f"/missions/{mission_id}/tlog", params={"vehicle": 1})
    assert one.status_code == 200 and one.headers["content-type"] == "application/octet-stream"
    assert one.content == logs[1]
    assert f'filename="mission-{mission_id}-vehicle-1.tlog"' in one.headers["content-disposition"]
    missing = client.get(f"/missions/{mission_id}/tlog", params={"vehicle": 5})
    assert missing.status_code == 404
    assert missing.json()["detail"].endswith(
        "no flight log for vehicle 5; it has logs for vehicles 0, 1"
    )
    folder = service.data_dir / "missions" / str(mission_id)
    assert sorted(p.name for p in folder.iterdir()) == [
        "telemetry.csv",
        "vehicle-0.tlog",
        "vehicle-1.tlog",
    ]

    table = client.get(f"/missions/{mission_id}/telemetry.csv")
    assert table.status_code == 200 and table.headers["content-type"].startswith("text/csv")
    assert f'filename="mission-{mission_id}.csv"' in table.headers["content-disposition"]
    assert table.text.replace("\r\n", "\n") == (folder / "telemetry.csv").read_text().replace(
        "\r\n", "\n"
    )  # the file's columns and rows
    rows = list(csv.DictReader(io.StringIO(table.text)))
    assert [int(r["slot"]) for r in rows] == list(range(1, 11))
    assert -35.37 < float(rows[-1]["uav0_lat_deg"]) < -35.35  # the default site (CMAC)

    report = client.get(f"/missions/{mission_id}/report.html")
    assert report.status_code == 200 and report.headers["content-type"].startswith("text/html")
    page = report.text
    assert f"<h1>Mission {mission_id}</h1>" in page and page.count("<svg") == 3
    assert "m² + (m/s)²" in page and "all 10 slots flown; all vehicles landed" in page
    assert page.count("<td>landed</td>") == 2  # each vehicle's phase as the mission ended
    assert f'href="/api/v1/missions/{mission_id}/tlog?vehicle=1"' in page
    # self-contained: no script, nothing fetched from elsewhere
    assert "<script" not in page and not re.search(r'(src|href)="(https?:)?//', page)
    assert client.get("/missions/999/report.html").status_code == 404
    assert client.get("/missions/999/telemetry.csv").status_code == 404


def test_no_flight_log_is_a_404_that_says_why(service, client):
    body = {"policy": "hover-zf", "vehicles": {"stub": 1}, "link": "kinematic", "slots": 3,
            "time_scale": 50}  # fmt: skip
    mission_id = client.post("/missions", json=body).json()["id"]
    assert watch(service, mission_id)[-1]["state"] == "completed"
    none = client.get(f"/missions/{mission_id}/tlog")
    assert none.status_code == 404 and "link 'kinematic'" in none.json()["detail"]
    assert client.get("/missions/999/tlog").json() == {"detail": "mission 999 does not exist"}
    assert client.get(f"/missions/{mission_id}/tlog", params={"vehicle": 16}).status_code == 422


def test_forward_is_validated_field_by_field(client):
    body = {"policy": "hover-zf", "vehicles": {"stub": 1},
            "forward": ["udpout:127.0.0.1:14550", "udp:127.0.0.1:14550"]}  # fmt: skip
    response = client.post("/missions", json=body)
    assert response.status_code == 422
    (error,) = response.json()["detail"]
    assert error["loc"] == ["body", "forward", 1] and "udpout:HOST:PORT" in error["msg"]
    kinematic = client.post(
        "/missions", json={**body, "link": "kinematic", "forward": ["udpout:127.0.0.1:14550"]}
    )
    assert kinematic.status_code == 422
    assert "no MAVLink traffic to forward" in kinematic.json()["detail"][0]["msg"]
