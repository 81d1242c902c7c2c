"""Prometheus metrics of one service instance (its own registry, so apps do not collide)."""

from __future__ import annotations

import time

from prometheus_client import (
    CONTENT_TYPE_LATEST,
    CollectorRegistry,
    Counter,
    Gauge,
    Histogram,
    generate_latest,
)
from starlette.types import ASGIApp, Receive, Scope, Send


class ServiceMetrics:
    def __init__(self) -> None:
        self.registry = CollectorRegistry()
        r = self.registry
        self.http_requests = Counter(
            "swarm_isac_http_requests", "HTTP requests", ["method", "route", "status"], registry=r
        )
        self.http_seconds = Histogram(
            "swarm_isac_http_request_duration_seconds",
            "HTTP request latency",
            ["route"],
            registry=r,
        )
        self.missions_started = Counter(
            "swarm_isac_missions_started", "missions launched", registry=r
        )
        self.missions_finished = Counter(
            "swarm_isac_missions_finished", "missions ended, by final state", ["state"], registry=r
        )
        self.missions_stored = Gauge(
            "swarm_isac_missions_stored",
            "missions in the history, by state",
            ["state"],
            registry=r,
        )
        self.missions_running = Gauge(
            "swarm_isac_missions_running", "missions flying now", registry=r
        )
        self.slots = Counter("swarm_isac_mission_slots", "slots flown, all missions", registry=r)
        self.stream_subscribers = Gauge(
            "swarm_isac_stream_subscribers", "open WebSocket streams", registry=r
        )
        self.stream_dropped = Counter(
            "swarm_isac_stream_messages_dropped",
            "stream messages dropped for slow subscribers",
            registry=r,
        )

    def render(self) -> tuple[bytes, str]:
        """The exposition text and its content type."""
        return generate_latest(self.registry), CONTENT_TYPE_LATEST


class HttpMetricsMiddleware:
    """Counts and times every HTTP request by its route template (not the raw path)."""

    def __init__(self, app: ASGIApp, metrics: ServiceMetrics) -> None:
        self.app = app
        self.metrics = metrics

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        status = {"code": 500}

        async def send_and_note(message) -> None:
            if message["type"] == "http.response.start":
                status["code"] = message["status"]
            await send(message)

        start = time.perf_counter()
        try:
            await self.app(scope, receive, send_and_note)
        finally:
            route = scope.get("route")
            template = getattr(route, "path", None) or "unmatched"
            self.metrics.http_seconds.labels(template).observe(time.perf_counter() - start)
            self.metrics.http_requests.labels(scope["method"], template, status["code"]).inc()
