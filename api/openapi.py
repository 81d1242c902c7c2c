"""Keeping the service to its OpenAPI document.

- ``policy`` lists the names the service flies (its catalogue: the baselines and the trained
  policies in its policies folder), read when the document is asked for, so that the
  document's enum and the request check (``MissionManager.check``) always agree.
- A method a path does not have is answered 405 with ``Allow`` naming every method the path
  has (Starlette names only the first route it tried), and the dashboard at ``/`` never
  answers for a path under ``/api/``.
- A JSON body whose bytes cannot be decoded is a 422 ``json_invalid``, as malformed JSON text
  is, not FastAPI's undocumented 400.
"""

from __future__ import annotations

import copy
import json
import re
from collections.abc import Callable
from typing import Any

from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse
from fastapi.routing import APIRoute
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.routing import Match, Mount
from starlette.types import Scope

API_PREFIX = "/api/"
HTTP_METHODS = {"get", "put", "post", "delete", "options", "head", "patch", "trace"}
_PARAMETER = re.compile(r"\{[^/{}]+\}")


def install(app: FastAPI, policy_names: Callable[[], list[str]]) -> None:
    """Name the policies in the app's document, and answer 405 with the full ``Allow``."""
    generate = app.openapi

    def openapi() -> dict[str, Any]:
        schema = copy.deepcopy(generate())  # FastAPI caches what ``generate`` builds
        name_policies(schema, policy_names())
        return schema

    app.openapi = openapi  # type: ignore[method-assign]
    app.state.documented_methods = None
    app.add_exception_handler(405, method_not_allowed)


def name_policies(schema: dict[str, Any], names: list[str]) -> None:
    """Give MissionCreate's ``policy`` (a string or null) the enum ``names``."""
    policy = schema["components"]["schemas"]["MissionCreate"]["properties"]["policy"]
    for branch in policy.get("anyOf", [policy]):
        if branch.get("type") == "string":
            branch.pop("minLength", None)
            branch["enum"] = list(names)


def documented_methods(schema: dict[str, Any]) -> list[tuple[re.Pattern[str], list[str]]]:
    """Each documented path as a pattern, with its methods (upper case, sorted)."""
    table = []
    for template, operations in schema.get("paths", {}).items():
        pattern = re.compile("[^/]+".join(map(re.escape, _PARAMETER.split(template))))
        table.append((pattern, sorted(m.upper() for m in operations if m in HTTP_METHODS)))
    return table


def allowed_methods(app: FastAPI, path: str) -> list[str]:
    """The methods the document gives ``path``; empty if it documents no such path."""
    if app.state.documented_methods is None:
        app.state.documented_methods = documented_methods(app.openapi())
    return next(
        (methods for pattern, methods in app.state.documented_methods if pattern.fullmatch(path)),
        [],
    )


async def method_not_allowed(request: Request, exc: StarletteHTTPException) -> JSONResponse:
    allowed = allowed_methods(request.app, request.url.path)
    headers = {"Allow": ", ".join(allowed)} if allowed else dict(exc.headers or {})
    return JSONResponse({"detail": "Method Not Allowed"}, 405, headers=headers)


class DashboardMount(Mount):
    """The dashboard's files at ``/``, never matching a path under ``/api/`` (those are the
    API's: its 404 and 405, not the file server's)."""

    def matches(self, scope: Scope) -> tuple[Match, Scope]:
        if scope["type"] == "http" and scope["path"].startswith(API_PREFIX):
            return Match.NONE, {}
        return super().matches(scope)


class _JsonBodyRequest(Request):
    async def json(self) -> Any:
        if not hasattr(self, "_json"):
            body = await self.body()
            try:
                self._json = json.loads(body)
            except UnicodeDecodeError as err:  # json.loads found no text in the bytes
                raise json.JSONDecodeError(f"{err.encoding} {err.reason}", "", err.start) from None
        return self._json


class JsonBodyRoute(APIRoute):
    """An APIRoute whose JSON body, if it is not UTF-8, fails as malformed JSON (422)."""

    def get_route_handler(self) -> Callable:
        handle = super().get_route_handler()

        async def handler(request: Request):
            return await handle(_JsonBodyRequest(request.scope, request.receive, request._send))

        return handler
