"""The FastAPI application: routes, local API docs at /docs, the dashboard at /."""

from __future__ import annotations

from contextlib import asynccontextmanager
from pathlib import Path

import swagger_ui_bundle
from fastapi import FastAPI
from fastapi.concurrency import run_in_threadpool
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.responses import HTMLResponse
from fastapi.staticfiles import StaticFiles

from api import openapi, routes
from api.catalogue import list_policies
from api.metrics import HttpMetricsMiddleware
from api.service import Service

DASHBOARD_DIR = Path(__file__).parent / "dashboard"
DESCRIPTION = (
    "Start multi-UAV ISAC tracking missions, watch them live, stop them, and read every "
    "mission and its per-slot telemetry afterwards. Every /api/v1 route except /healthz "
    "needs `Authorization: Bearer TOKEN`."
)


def create_app(service: Service) -> FastAPI:
    @asynccontextmanager
    async def lifespan(app: FastAPI):
        yield
        await run_in_threadpool(service.close)

    app = FastAPI(
        title="swarm-isac mission service",
        version="0.1.0",
        description=DESCRIPTION,
        docs_url=None,
        redoc_url=None,
        lifespan=lifespan,
    )
    app.state.service = service
    openapi.install(app, lambda: [p.name for p in list_policies(service.settings.policies_dir)])
    app.add_middleware(HttpMetricsMiddleware, metrics=service.metrics)
    app.include_router(routes.open_router)
    app.include_router(routes.router)

    @app.get("/docs", include_in_schema=False)
    def docs() -> HTMLResponse:
        return get_swagger_ui_html(
            openapi_url=app.openapi_url,
            title=f"{app.title} - API",
            swagger_js_url="/docs-assets/swagger-ui-bundle.js",
            swagger_css_url="/docs-assets/swagger-ui.css",
            swagger_favicon_url="/docs-assets/favicon-32x32.png",
        )

    app.mount("/docs-assets", StaticFiles(directory=swagger_ui_bundle.swagger_ui_path))
    app.router.routes.append(
        openapi.DashboardMount(
            "/", StaticFiles(directory=DASHBOARD_DIR, html=True), name="dashboard"
        )
    )
    return app
