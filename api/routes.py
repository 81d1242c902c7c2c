"""The REST and WebSocket routes under /api/v1."""

from __future__ import annotations

import asyncio
import json
from typing import Annotated

from fastapi import APIRouter, Body, Depends, HTTPException, Path, Query, Request, WebSocket
from fastapi.concurrency import run_in_threadpool
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response
from starlette.websockets import WebSocketDisconnect

from api.catalogue import list_policies
from api.flightlog import mission_folder, tlog_response
from api.missions import MissionConflict, MissionRejected, slot_message_text, state_message
from api.openapi import JsonBodyRoute
from api.report import METRICS, csv_text, report_html, stored_records
from api.schemas import (
    MAX_VEHICLES,
    AbortRequest,
    DashboardSettingsOut,
    DefaultPolicyOut,
    Health,
    MissionCreate,
    MissionDetail,
    MissionOut,
    MissionPage,
    PolicyOut,
    TelemetryPage,
)
from api.service import Service
from api.views import detail_fields, mission_fields
from swarm_isac.mission.links.tlog import find_tlogs

MissionId = Annotated[int, Path(ge=1, le=2**62, description="mission id")]
STREAM_BACKLOG_PAGE = 1000


def service(request: Request) -> Service:
    return request.app.state.service


async def authenticated(request: Request) -> None:  # async: no worker thread per request
    service(request).auth.require(request)


open_router = APIRouter(prefix="/api/v1")
router = APIRouter(
    prefix="/api/v1",
    dependencies=[Depends(authenticated)],
    route_class=JsonBodyRoute,
    responses={401: {"description": "missing or wrong bearer token"}},
)


@open_router.get("/healthz", response_model=Health, tags=["service"])
def healthz(request: Request) -> Health:
    """Liveness; needs no token."""
    return Health(status="ok", running_missions=service(request).manager.running_count())


@router.get(
    "/metrics",
    tags=["service"],
    response_class=Response,
    responses={200: {"content": {"text/plain": {}}}},
)
def metrics(request: Request) -> Response:
    """Prometheus text exposition."""
    svc = service(request)
    svc.metrics.stream_subscribers.set(svc.manager.hub.subscriber_count())
    for state, count in svc.store.count_by_state().items():
        svc.metrics.missions_stored.labels(state).set(count)
    body, content_type = svc.metrics.render()
    return Response(body, media_type=content_type)


@router.get("/dashboard/settings", response_model=DashboardSettingsOut, tags=["service"])
def dashboard_settings(request: Request) -> DashboardSettingsOut:
    """The dashboard's map tile layer (null: none) and the summary metrics' units and
    meanings, for its tooltips."""
    return DashboardSettingsOut(
        map_tile_url=service(request).settings.map_tile_url,
        metrics={k: {"unit": unit, "meaning": meaning} for k, (unit, meaning) in METRICS.items()},
    )


@router.get("/policies", response_model=list[PolicyOut], tags=["policies"])
def policies(request: Request) -> list[PolicyOut]:
    """Model-based baselines and trained policies (with their manifests)."""
    entries = list_policies(service(request).settings.policies_dir)
    return [
        PolicyOut(
            name=p.name,
            kind=p.kind,
            n_uavs=p.n_uavs,
            scenario=p.scenario,
            trained_geometry=p.trained_geometry,
            manifest=p.manifest,
        )
        for p in entries
    ]


def stored_detail(svc: Service, mission_id: int) -> dict:
    """MissionDetail's fields from the store; 404 if there is no such mission."""
    found = svc.store.detail(mission_id)
    if found is None:
        raise HTTPException(404, detail=f"mission {mission_id} does not exist")
    return detail_fields(*found)


def mission_detail(svc: Service, mission_id: int) -> dict:
    """MissionDetail's fields: from memory while the mission flies, else from the store."""
    view = svc.manager.live_view(mission_id)
    return view if view is not None else stored_detail(svc, mission_id)


@router.post(
    "/missions",
    status_code=201,
    response_model=MissionDetail,
    tags=["missions"],
    responses={409: {"description": "too many missions, or a vehicle is in use"}},
)
def create_mission(request: Request, body: MissionCreate) -> dict:
    """Start a tracking mission; 422 names the field and the reason, nothing is launched."""
    svc = service(request)
    try:
        row = svc.manager.start(body)
    except MissionRejected as err:
        raise RequestValidationError(err.errors) from None
    except MissionConflict as err:
        raise HTTPException(409, detail=str(err)) from None
    return mission_detail(svc, row.id)


@router.post("/policies/default", response_model=DefaultPolicyOut, tags=["policies"])
def mission_default_policy(request: Request, body: MissionCreate) -> DefaultPolicyOut:
    """The policy this mission would fly if it named none (the rule of every command: its N,
    its geometry, its link's vehicles), for a start form to show; launches nothing. The
    request is checked as POST /missions would check it (422 names the field), its
    ``policy`` included, then answered as if it had none."""
    manager = service(request).manager
    picked = manager.with_defaults(body.model_copy(update={"policy": None}))
    try:  # the named policy's checks too; the default is made for the system it checks
        cfg = manager.check(body if body.policy is not None else picked)
    except MissionRejected as err:
        raise RequestValidationError(err.errors) from None
    return DefaultPolicyOut(
        policy=picked.policy, n_uavs=cfg.n_uavs, vehicle_response=cfg.vehicle_response
    )


@router.get("/missions", response_model=MissionPage, tags=["missions"])
def list_missions(
    request: Request,
    offset: Annotated[int, Query(ge=0, le=2**31)] = 0,
    limit: Annotated[int, Query(ge=1, le=200)] = 50,
) -> MissionPage:
    """Missions, newest first."""
    rows, total = service(request).store.page(offset, limit)
    return MissionPage(
        items=[MissionOut(**mission_fields(r)) for r in rows],
        total=total,
        offset=offset,
        limit=limit,
    )


@router.get(
    "/missions/{mission_id}",
    response_model=MissionDetail,
    tags=["missions"],
    responses={404: {"description": "no such mission"}},
)
async def get_mission(request: Request, mission_id: MissionId) -> Response:
    """State with reason, slot, the latest slot record (trace(PCRB), SINRs, vehicles)."""
    details = service(request).details  # one encoding per slot for every poller
    body = details.live(mission_id)  # a flying mission: from memory, on the event loop
    if body is None:
        body = await run_in_threadpool(details.stored, mission_id)
    if body is None:
        raise HTTPException(404, detail=f"mission {mission_id} does not exist")
    return Response(body, media_type="application/json")


@router.post(
    "/missions/{mission_id}/abort",
    status_code=202,
    response_model=MissionDetail,
    tags=["missions"],
    responses={
        404: {"description": "no such mission"},
        409: {"description": "the mission has ended"},
    },
)
def abort_mission(
    request: Request, mission_id: MissionId, body: Annotated[AbortRequest | None, Body()] = None
) -> dict:
    """Command the vehicles to hold, then return; the mission ends ``aborted``."""
    svc = service(request)
    reason = (body or AbortRequest()).reason
    if not svc.manager.abort(mission_id, reason):
        ended = mission_detail(svc, mission_id)
        raise HTTPException(
            409, detail=f"mission {mission_id} has already ended ({ended['state']})"
        )
    return mission_detail(svc, mission_id)


@router.get(
    "/missions/{mission_id}/telemetry",
    response_model=TelemetryPage,
    tags=["missions"],
    responses={404: {"description": "no such mission"}},
)
def telemetry(
    request: Request,
    mission_id: MissionId,
    after: Annotated[int, Query(ge=0, le=2**31, description="slots after this one")] = 0,
    limit: Annotated[int, Query(ge=1, le=1000)] = 500,
) -> Response:
    """Per-slot records in slot order."""
    page = service(request).store.telemetry_texts(mission_id, after, limit)
    if page is None:
        raise HTTPException(404, detail=f"mission {mission_id} does not exist")
    # the records as stored (JSON text, as the stream sends them): no decoding and re-encoding
    items, next_after = ",".join(text for _, text in page), page[-1][0] if page else after
    return Response(
        f'{{"items":[{items}],"next_after":{next_after}}}', media_type="application/json"
    )


@router.get(
    "/missions/{mission_id}/telemetry.csv",
    tags=["missions"],
    response_class=Response,
    responses={
        200: {"content": {"text/csv": {}}, "description": "one row per slot flown so far"},
        404: {"description": "no such mission"},
    },
)
def telemetry_csv(request: Request, mission_id: MissionId) -> Response:
    """Every slot flown so far, one row each, with the columns of the mission's
    ``telemetry.csv`` (a flying mission's rows end at its latest slot)."""
    svc = service(request)
    if svc.store.get(mission_id) is None:
        raise HTTPException(404, detail=f"mission {mission_id} does not exist")
    return Response(
        csv_text(list(stored_records(svc.store, mission_id))),
        media_type="text/csv",
        headers={"Content-Disposition": f'attachment; filename="mission-{mission_id}.csv"'},
    )


@router.get(
    "/missions/{mission_id}/report.html",
    tags=["missions"],
    response_class=Response,
    responses={
        200: {"content": {"text/html": {}}, "description": "the report, one HTML file"},
        404: {"description": "no such mission"},
    },
)
def mission_report(request: Request, mission_id: MissionId) -> Response:
    """The mission's report in one self-contained HTML file (no script, nothing loaded from
    elsewhere): its state and summary with each metric's unit, plots of trace(PCRB), the
    SINRs and the tracks, the vehicles as they are (or ended), their departures, the state
    transitions and links to the flight logs."""
    svc = service(request)
    detail = mission_detail(svc, mission_id)
    row, transitions, _ = svc.store.detail(mission_id)
    logs = find_tlogs(mission_folder(svc.settings.data_dir, mission_id))
    page = report_html(
        row,
        transitions,
        list(stored_records(svc.store, mission_id)),
        detail["vehicle_states"] or [],
        sorted(logs),
    )
    return Response(
        page,
        media_type="text/html",
        headers={"Content-Disposition": f'attachment; filename="mission-{mission_id}-report.html"'},
    )


@router.get(
    "/missions/{mission_id}/tlog",
    tags=["missions"],
    response_class=Response,
    responses={
        200: {
            "content": {"application/zip": {}, "application/octet-stream": {}},
            "description": "the flight logs, zipped; one .tlog with ?vehicle=",
        },
        404: {"description": "no such mission, or it has no flight log"},
    },
)
def flight_log(
    request: Request,
    mission_id: MissionId,
    vehicle: Annotated[
        int | None, Query(ge=0, le=MAX_VEHICLES - 1, description="one vehicle's log (index from 0)")
    ] = None,
) -> Response:
    """The mission's MAVLink telemetry logs (the .tlog format of MAVProxy and QGroundControl:
    per frame, an 8-byte big-endian timestamp in us since the epoch, then the raw frame),
    one per vehicle, everything it sent and was sent: a zip of ``vehicle-I.tlog``, or one
    vehicle's ``.tlog`` with ``?vehicle=I``. Missions of link ``kinematic`` have none."""
    svc = service(request)
    row = svc.store.get(mission_id)
    if row is None:
        raise HTTPException(404, detail=f"mission {mission_id} does not exist")
    return tlog_response(svc.settings.data_dir, row, vehicle)


@open_router.websocket("/missions/{mission_id}/stream")
async def stream(
    websocket: WebSocket,
    mission_id: MissionId,
    after: Annotated[int, Query(ge=0, le=2**31, description="skip the slots up to this")] = 0,
) -> None:
    """One JSON message per slot (``type: slot``; stored slots first), state changes
    (``type: state``), then a final state message (``final: true``) and close. Authenticate
    with ``?token=TOKEN`` or the bearer header; ``?after=SLOT`` skips older slots."""
    svc: Service = websocket.app.state.service
    if not svc.auth.websocket_allowed(websocket):
        await websocket.send_denial_response(
            JSONResponse({"detail": "missing or wrong token (?token=TOKEN)"}, 401)
        )
        return
    row = await run_in_threadpool(svc.store.get, mission_id)
    if row is None:
        await websocket.send_denial_response(
            JSONResponse({"detail": f"mission {mission_id} does not exist"}, 404)
        )
        return
    await websocket.accept()
    sub = svc.manager.hub.subscribe(mission_id, asyncio.get_running_loop())
    try:
        last = await _send_stored_slots(websocket, svc, mission_id, after)
        if sub is None:  # already ended: its final state is stored
            row = await run_in_threadpool(svc.store.get, mission_id)
            final = state_message(mission_id, row.state, row.reason, True, row.summary)
            await websocket.send_text(json.dumps(final))
        else:
            await _relay(websocket, sub, last)
        await websocket.close()
    except (WebSocketDisconnect, RuntimeError):
        pass  # the client went away
    finally:
        if sub is not None:
            svc.manager.hub.unsubscribe(mission_id, sub)


async def _send_stored_slots(websocket: WebSocket, svc: Service, mission_id: int, after: int):
    """Send stored slots after ``after``; returns the last slot sent (or ``after``)."""
    while True:
        page = (
            await run_in_threadpool(
                svc.store.telemetry_texts, mission_id, after, STREAM_BACKLOG_PAGE
            )
            or []
        )
        for _, text in page:  # as stored: no decoding and re-encoding on the event loop
            await websocket.send_text(slot_message_text(mission_id, text))
        if page:
            after = page[-1][0]
        if len(page) < STREAM_BACKLOG_PAGE:
            return after


async def _relay(websocket: WebSocket, sub, last_slot: int) -> None:
    """Forward live messages until the end marker, skipping slots already sent; returns early
    if the client disconnects."""
    gone = asyncio.ensure_future(websocket.receive())
    try:
        while True:
            get = asyncio.ensure_future(sub.queue.get())
            await asyncio.wait({get, gone}, return_when=asyncio.FIRST_COMPLETED)
            if not get.done():
                get.cancel()
                if gone.result()["type"] == "websocket.disconnect":
                    return
                gone = asyncio.ensure_future(websocket.receive())
                continue
            message = get.result()
            if message is None:
                return
            slot, text = message
            if slot is None or slot > last_slot:
                await websocket.send_text(text)
    finally:
        gone.cancel()
