"""History survives a restart; a mission cut short by the stop is ``aborted`` once its vehicles
landed (``interrupted`` if the service went down first); the token is generated once (0600)
and printed once."""

from __future__ import annotations

import stat
from collections.abc import Iterator

import pytest

from api.missions import INTERRUPTED_REASON
from api.service import Service
from api.settings import ServiceSettings
from api.store import Store
from tests.api.live_service import ServiceProcess, wait_for_mission, watch
from tests.api.postgres_server import PostgresServer

SHORT = {"policy": "hover-zf", "vehicles": {"stub": 2}, "slots": 20, "time_scale": 20}


@pytest.fixture(params=["sqlite", "postgresql"])
def database(request) -> Iterator[PostgresServer | None]:
    """The default SQLite file, or a real PostgreSQL server (SWARM_ISAC_DATABASE_URL)."""
    if request.param == "sqlite":
        yield None
        return
    with PostgresServer() as pg:
        yield pg


def test_restart_keeps_history_and_the_stopped_mission_whose_vehicles_landed(tmp_path, database):
    env = {} if database is None else {"SWARM_ISAC_DATABASE_URL": database.url}
    first = ServiceProcess(tmp_path / "data", **env).start()
    try:
        with first.client() as client:
            done = client.post("/missions", json=SHORT).json()
            assert watch(first, done["id"])[-1]["state"] == "completed"
            running = client.post("/missions", json={**SHORT, "slots": 100000}).json()
            wait_for_mission(client, running["id"], lambda m: m["slot"] >= 2)
            before = client.get(f"/missions/{done['id']}/telemetry").json()["items"]
    finally:
        output = first.stop()
    assert "mission service stopped" in output
    sqlite_file = first.data_dir / "missions.sqlite3"
    if database is None:
        assert sqlite_file.stat().st_size > 0
    else:  # the history is in PostgreSQL, not in a SQLite file beside it
        assert not sqlite_file.exists()
        assert database.rows("missions") == 2 and database.rows("telemetry") >= 20

    second = ServiceProcess(tmp_path / "data", **env).start()
    try:
        with second.client() as client:
            listing = client.get("/missions").json()
            assert [m["id"] for m in listing["items"]] == [running["id"], done["id"]]
            kept = client.get(f"/missions/{done['id']}").json()
            assert kept["state"] == "completed" and kept["slot"] == 20
            assert client.get(f"/missions/{done['id']}/telemetry").json()["items"] == before
            cut = client.get(f"/missions/{running['id']}").json()
            # the vehicles came home and landed before the service went down, and it says so
            assert cut["state"] == "aborted", cut["reason"]
            assert cut["reason"] == "service stopped; all vehicles landed"
            assert cut["slot"] >= 1
            assert "returning" in [t["state"] for t in cut["transitions"]]
            assert [v["phase"] for v in cut["vehicle_states"]] == ["landed", "landed"]
            assert client.post(f"/missions/{running['id']}/abort").status_code == 409
    finally:
        second.stop()


def test_a_crashed_service_leaves_missions_that_the_next_start_marks_interrupted(tmp_path):
    settings = ServiceSettings.from_env(tmp_path, api_token="t")
    store = Store(settings.database_url)
    row = store.create_mission(dict(SHORT), {})
    store.record_state(row.id, "tracking", "tracking for 20 slots")
    store.close()  # the process died here, with no clean shutdown
    service = Service(settings)
    try:
        assert service.interrupted_ids == [row.id]
        again = service.store.get(row.id)
        assert again.state == "interrupted" and again.reason == INTERRUPTED_REASON
    finally:
        service.close()


def test_token_is_generated_once_stored_0600_and_printed_once(tmp_path):
    first = ServiceProcess(tmp_path / "data", token=None).start()
    printed = first.stop()
    token_file = tmp_path / "data" / "api-token"
    token = token_file.read_text().strip()
    assert len(token) >= 32 and token in printed
    assert stat.S_IMODE(token_file.stat().st_mode) == 0o600

    second = ServiceProcess(tmp_path / "data", token=None)
    second.token = token
    second.start()
    try:
        with second.client() as client:
            assert client.get("/missions").status_code == 200
        with second.client(token="not-" + token) as client:
            assert client.get("/missions").status_code == 401
    finally:
        assert token not in second.stop()


def test_database_url_overrides_the_data_directory_file(tmp_path):
    elsewhere = tmp_path / "elsewhere.sqlite3"
    svc = ServiceProcess(tmp_path / "data", SWARM_ISAC_DATABASE_URL=f"sqlite:///{elsewhere}")
    svc.start()
    try:
        with svc.client() as client:
            mission = client.post("/missions", json={**SHORT, "link": "kinematic"}).json()
            assert watch(svc, mission["id"])[-1]["state"] == "completed"
    finally:
        svc.stop()
    assert elsewhere.stat().st_size > 0
    assert not (tmp_path / "data" / "missions.sqlite3").exists()
    store = Store(f"sqlite:///{elsewhere}")
    try:
        assert store.get(mission["id"]).state == "completed"
        assert len(store.telemetry(mission["id"], 0, 100)) == 20
    finally:
        store.close()
