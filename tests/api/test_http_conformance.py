"""What the fuzz run checks, pinned: a method a path lacks is 405 naming every method the path
has; an unknown API path is the API's 404, whatever the method; ``policy`` is an enum of the
service's catalogue; a body whose bytes are not text is a 422 like malformed JSON."""

from __future__ import annotations

import httpx
import pytest

ALLOWED = [
    ("OPTIONS", "/missions", "GET, POST"),
    ("DELETE", "/missions", "GET, POST"),
    ("OPTIONS", "/missions/1/abort", "POST"),
    ("GET", "/missions/1/abort", "POST"),
    ("PUT", "/missions/1", "GET"),
    ("POST", "/healthz", "GET"),
]


@pytest.mark.parametrize(("method", "path", "allow"), ALLOWED)
def test_a_method_the_path_lacks_is_405_naming_every_method_it_has(
    shared_service, method, path, allow
):
    with shared_service.client() as client:
        response = client.request(method, path)
    assert response.status_code == 405, response.text
    assert response.headers["allow"] == allow


@pytest.mark.parametrize("method", ["GET", "POST", "OPTIONS", "DELETE"])
def test_an_unknown_api_path_is_the_apis_404(shared_service, method):
    with shared_service.client() as client:
        response = client.request(method, "/no-such-route")
    assert response.status_code == 404 and response.json() == {"detail": "Not Found"}


def test_the_policy_enum_is_the_catalogue(shared_service):
    schema = httpx.get(f"{shared_service.base_url}/openapi.json").json()
    policy = schema["components"]["schemas"]["MissionCreate"]["properties"]["policy"]
    with shared_service.client() as client:
        names = [p["name"] for p in client.get("/policies").json()]
    assert "trained-n4" in names and "hover-zf" in names
    assert {"type": "string", "enum": names} in policy["anyOf"]
    assert {"type": "null"} in policy["anyOf"]


@pytest.mark.parametrize("path", ["/missions", "/missions/1/abort"])
def test_a_body_that_is_not_text_is_a_422_like_malformed_json(shared_service, path):
    with shared_service.client() as client:
        response = client.post(
            path, content=b"\xff\x96{", headers={"Content-Type": "application/json"}
        )
        assert response.status_code == 422, response.text
        assert response.json()["detail"][0]["type"] == "json_invalid"
        assert client.get("/missions").json()["total"] == 0
