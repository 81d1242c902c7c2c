"""The missions' files: each one's output folder, and its flight logs served for download.

A mission flown by the service writes into ``DATA_DIR/missions/ID/``: one MAVLink telemetry
log per vehicle (``vehicle-I.tlog``, written by its link while it flies; see
``swarm_isac/mission/links/tlog.py``) and, once it ends, ``telemetry.csv``.
``GET /missions/{id}/tlog`` serves them zipped (``vehicle-I.tlog`` inside), or one vehicle's
log with ``?vehicle=I``. A log read while the mission flies ends at the last whole record
written (at most about a second old).
"""

from __future__ import annotations

import logging
import tempfile
import zipfile
from collections.abc import Iterator
from pathlib import Path

from fastapi import HTTPException
from fastapi.responses import StreamingResponse
from starlette.background import BackgroundTask

from api.store import MissionRow
from swarm_isac.mission.links.tlog import find_tlogs
from swarm_isac.mission.telemetry import write_mission_csv

log = logging.getLogger("swarm_isac.api")

CHUNK_BYTES = 1 << 16
SPOOL_BYTES = 8 << 20  # a zip larger than this goes to a temporary file, not memory


def mission_folder(data_dir: Path, mission_id: int) -> Path:
    """Where mission ``mission_id`` keeps its files."""
    return data_dir / "missions" / str(mission_id)


def write_files(folder: Path, records: list[dict]) -> None:
    """A finished mission's ``telemetry.csv`` beside its logs (a write error is logged)."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        write_mission_csv(records, folder / "telemetry.csv")
    except OSError as err:
        log.warning("cannot write %s: %s", folder / "telemetry.csv", err)


def tlog_response(data_dir: Path, row: MissionRow, vehicle: int | None) -> StreamingResponse:
    """The mission's logs as a zip, or vehicle ``vehicle``'s log; 404 says why there is none."""
    mission = f"mission {row.id}"
    if row.request.get("link") == "kinematic":
        raise HTTPException(
            404,
            detail=f"{mission} flew link 'kinematic' (in-process vehicles): "
            "it has no MAVLink traffic, so no flight log",
        )
    logs = find_tlogs(mission_folder(data_dir, row.id))
    if not logs:
        raise HTTPException(
            404,
            detail=f"{mission} has no flight log (it ended before it opened "
            "a vehicle link, or it flew before logs were kept)",
        )
    if vehicle is None:
        return _zip_response(logs, f"mission-{row.id}-tlogs.zip")
    if vehicle not in logs:
        have = ", ".join(str(i) for i in logs)
        raise HTTPException(
            404,
            detail=f"{mission} has no flight log for vehicle {vehicle}; "
            f"it has logs for vehicles {have}",
        )
    path = logs[vehicle]
    size = path.stat().st_size  # a log still being written is served as it is now
    return StreamingResponse(
        _chunks(path.open("rb"), size),
        media_type="application/octet-stream",
        headers=_attachment(f"mission-{row.id}-vehicle-{vehicle}.tlog", size),
    )


def _zip_response(logs: dict[int, Path], filename: str) -> StreamingResponse:
    spool = tempfile.SpooledTemporaryFile(max_size=SPOOL_BYTES)  # noqa: SIM115 -- closed below
    with zipfile.ZipFile(spool, "w", zipfile.ZIP_DEFLATED, compresslevel=1) as archive:
        for index, path in logs.items():
            archive.write(path, arcname=f"vehicle-{index}.tlog")
    size = spool.tell()
    spool.seek(0)
    return StreamingResponse(
        _chunks(spool, size, close=False),
        media_type="application/zip",
        headers=_attachment(filename, size),
        background=BackgroundTask(spool.close),
    )


def _chunks(file, size: int, close: bool = True) -> Iterator[bytes]:
    """The first ``size`` bytes of ``file``, in chunks."""
    try:
        left = size
        while left > 0:
            chunk = file.read(min(CHUNK_BYTES, left))
            if not chunk:
                break
            left -= len(chunk)
            yield chunk
    finally:
        if close:
            file.close()


def _attachment(filename: str, size: int) -> dict[str, str]:
    return {
        "Content-Disposition": f'attachment; filename="{filename}"',
        "Content-Length": str(size),
    }
