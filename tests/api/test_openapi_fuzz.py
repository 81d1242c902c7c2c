"""Schemathesis over the service's OpenAPI schema: no request, however odd, gets a 5xx.

Generated vehicle addresses are mapped onto loopback before they are sent, so that the
service never talks to an address off this machine; one mission may fly at a time (the rest
get 409), so the run launches only a bounded number of stub vehicles."""

from __future__ import annotations

import zlib

import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings

from tests.api.live_service import TOKEN, ServiceProcess

MAX_EXAMPLES = 40


@pytest.fixture(scope="module")
def fuzzed_service(tmp_path_factory):
    svc = ServiceProcess(tmp_path_factory.mktemp("fuzz") / "data",
                         SWARM_ISAC_MAX_RUNNING_MISSIONS="1").start()
    with svc.client() as client:  # one real mission, so that the mission routes find one
        client.post("/missions", json={"policy": "hover-zf", "vehicles": {"stub": 1},
                                       "slots": 5, "time_scale": 50, "link": "kinematic"})
    yield svc
    svc.stop()


def loopback(connection) -> str:
    """Any generated connection string -> a UDP address on 127.0.0.1 (the same one for equal
    strings, so duplicates stay duplicates)."""
    return f"udpout:127.0.0.1:{20000 + zlib.crc32(str(connection).encode()) % 20000}"


@schemathesis.hook
def map_body(context, body):
    if isinstance(body, dict) and isinstance(body.get("vehicles"), list):
        body = {**body, "vehicles": [loopback(v) for v in body["vehicles"]]}
    return body


def test_no_request_gets_a_server_error(fuzzed_service):
    schema = schemathesis.openapi.from_url(f"{fuzzed_service.base_url}/openapi.json")
    operations = [result.ok() for result in schema.get_all_operations()]
    assert len(operations) >= 8
    for operation in operations:

        @given(case=operation.as_strategy())
        @settings(max_examples=MAX_EXAMPLES, deadline=None, database=None,
                  suppress_health_check=list(HealthCheck))
        def no_server_error(case):
            response = case.call(headers={"Authorization": f"Bearer {TOKEN}"}, timeout=30)
            assert response.status_code < 500, (case.method, case.path, case.body, response.text)

        no_server_error()
