"""Persistence (SQLAlchemy 2): missions, their state transitions and per-slot telemetry.

SQLite in the data directory by default; any SQLAlchemy URL (PostgreSQL) works. Each call
opens its own short session, so the mission threads and the request handlers share the
store safely.
"""

from __future__ import annotations

import json
from datetime import UTC, datetime
from typing import Any

from sqlalchemy import (
    JSON,
    DateTime,
    Float,
    ForeignKey,
    Integer,
    String,
    Text,
    TypeDecorator,
    create_engine,
    event,
    func,
    select,
    update,
)
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, sessionmaker

TERMINAL_STATES = frozenset({"completed", "aborted", "failed", "interrupted"})


class UtcDateTime(TypeDecorator):
    """Timezone-aware UTC datetimes, also on SQLite (which stores them naive)."""

    impl = DateTime
    cache_ok = True

    def process_bind_param(self, value: datetime | None, dialect) -> datetime | None:
        return None if value is None else value.astimezone(UTC).replace(tzinfo=None)

    def process_result_value(self, value: datetime | None, dialect) -> datetime | None:
        return None if value is None else value.replace(tzinfo=UTC)


def utc_now() -> datetime:
    return datetime.now(UTC)


class Base(DeclarativeBase):
    pass


class MissionRow(Base):
    __tablename__ = "missions"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    created_at: Mapped[datetime] = mapped_column(UtcDateTime, default=utc_now)
    updated_at: Mapped[datetime] = mapped_column(UtcDateTime, default=utc_now)
    state: Mapped[str] = mapped_column(String(32), default="created", index=True)
    reason: Mapped[str] = mapped_column(Text, default="")
    slot: Mapped[int] = mapped_column(Integer, default=0)
    request: Mapped[dict[str, Any]] = mapped_column(JSON)
    system_config: Mapped[dict[str, Any]] = mapped_column(JSON)
    connection_strings: Mapped[list[str]] = mapped_column(JSON, default=list)
    summary: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    final_vehicle_states: Mapped[list[dict[str, Any]] | None] = mapped_column(JSON, nullable=True)


class TransitionRow(Base):
    __tablename__ = "transitions"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    mission_id: Mapped[int] = mapped_column(ForeignKey("missions.id"), index=True)
    at: Mapped[datetime] = mapped_column(UtcDateTime, default=utc_now)
    state: Mapped[str] = mapped_column(String(32))
    reason: Mapped[str] = mapped_column(Text, default="")


class TelemetryRow(Base):
    __tablename__ = "telemetry"

    mission_id: Mapped[int] = mapped_column(ForeignKey("missions.id"), primary_key=True)
    slot: Mapped[int] = mapped_column(Integer, primary_key=True)
    time_s: Mapped[float] = mapped_column(Float)
    pcrb_trace: Mapped[float] = mapped_column(Float)
    record: Mapped[str] = mapped_column(Text)  # the slot record as JSON text


def _sqlite_pragmas(dbapi_connection, _record) -> None:
    cursor = dbapi_connection.cursor()
    cursor.execute("PRAGMA journal_mode=WAL")
    cursor.execute("PRAGMA synchronous=NORMAL")
    cursor.execute("PRAGMA foreign_keys=ON")
    cursor.close()


class Store:
    """The mission history; every method is one transaction."""

    def __init__(self, url: str) -> None:
        sqlite = url.startswith("sqlite")
        self.engine = create_engine(
            url,
            connect_args={"check_same_thread": False, "timeout": 30} if sqlite else {},
            pool_pre_ping=not sqlite,
        )
        if sqlite:
            event.listen(self.engine, "connect", _sqlite_pragmas)
        Base.metadata.create_all(self.engine)
        self._session = sessionmaker(self.engine, expire_on_commit=False)

    def close(self) -> None:
        self.engine.dispose()

    # missions
    def create_mission(self, request: dict[str, Any], system_config: dict[str, Any]) -> MissionRow:
        with self._session.begin() as s:
            row = MissionRow(
                request=request, system_config=system_config, state="created", reason="accepted"
            )
            s.add(row)
            s.flush()
            s.add(TransitionRow(mission_id=row.id, state="created", reason="accepted"))
            return row

    def set_connection_strings(self, mission_id: int, connection_strings: list[str]) -> None:
        with self._session.begin() as s:
            s.execute(
                update(MissionRow)
                .where(MissionRow.id == mission_id)
                .values(connection_strings=connection_strings)
            )

    def record_state(
        self, mission_id: int, state: str, reason: str, at: datetime | None = None
    ) -> None:
        at = at or utc_now()
        with self._session.begin() as s:
            s.execute(
                update(MissionRow)
                .where(MissionRow.id == mission_id)
                .values(state=state, reason=reason, updated_at=at)
            )
            s.add(TransitionRow(mission_id=mission_id, at=at, state=state, reason=reason))

    def record_end(
        self,
        mission_id: int,
        summary: dict[str, Any] | None,
        vehicle_states: list[dict[str, Any]] | None,
    ) -> None:
        """The runtime's summary and the vehicles as they were when the mission ended."""
        with self._session.begin() as s:
            s.execute(
                update(MissionRow)
                .where(MissionRow.id == mission_id)
                .values(summary=summary, final_vehicle_states=vehicle_states)
            )

    def record_slot(
        self, mission_id: int, record: dict[str, Any], at: datetime | None = None
    ) -> None:
        """Store one slot record (JSON-ready) and advance the mission's slot counter."""
        with self._session.begin() as s:
            s.add(
                TelemetryRow(
                    mission_id=mission_id,
                    slot=int(record["slot"]),
                    time_s=float(record["time_s"]),
                    pcrb_trace=float(record["pcrb_trace"]),
                    record=json.dumps(record),
                )
            )
            s.execute(
                update(MissionRow)
                .where(MissionRow.id == mission_id)
                .values(slot=int(record["slot"]), updated_at=at or utc_now())
            )

    def get(self, mission_id: int) -> MissionRow | None:
        with self._session() as s:
            return s.get(MissionRow, mission_id)

    def page(self, offset: int, limit: int) -> tuple[list[MissionRow], int]:
        """Missions newest first, and the total count."""
        with self._session() as s:
            total = s.scalar(select(func.count()).select_from(MissionRow)) or 0
            rows = s.scalars(
                select(MissionRow).order_by(MissionRow.id.desc()).offset(offset).limit(limit)
            ).all()
            return list(rows), total

    def detail(
        self, mission_id: int
    ) -> tuple[MissionRow, list[dict[str, Any]], dict[str, Any] | None] | None:
        """A mission, its transitions ({at, state, reason}) and its latest slot record, read
        in one session; None if there is no such mission."""
        with self._session() as s:
            row = s.get(MissionRow, mission_id)
            if row is None:
                return None
            transitions = s.execute(
                select(TransitionRow.at, TransitionRow.state, TransitionRow.reason)
                .where(TransitionRow.mission_id == mission_id)
                .order_by(TransitionRow.id)
            ).all()
            latest = s.scalar(
                select(TelemetryRow.record)
                .where(TelemetryRow.mission_id == mission_id)
                .order_by(TelemetryRow.slot.desc())
                .limit(1)
            )
        return (
            row,
            [t._asdict() for t in transitions],
            None if latest is None else json.loads(latest),
        )

    def telemetry(self, mission_id: int, after_slot: int, limit: int) -> list[dict[str, Any]]:
        """Slot records with slot > after_slot, in slot order, at most ``limit``."""
        with self._session() as s:
            texts = s.scalars(
                select(TelemetryRow.record)
                .where(TelemetryRow.mission_id == mission_id, TelemetryRow.slot > after_slot)
                .order_by(TelemetryRow.slot)
                .limit(limit)
            ).all()
        return [json.loads(t) for t in texts]

    def telemetry_texts(
        self, mission_id: int, after_slot: int, limit: int
    ) -> list[tuple[int, str]] | None:
        """Like ``telemetry``, as (slot, the record's stored JSON text), read in one session
        with the mission's existence; None if there is no such mission."""
        with self._session() as s:
            if s.scalar(select(MissionRow.id).where(MissionRow.id == mission_id)) is None:
                return None
            rows = s.execute(
                select(TelemetryRow.slot, TelemetryRow.record)
                .where(TelemetryRow.mission_id == mission_id, TelemetryRow.slot > after_slot)
                .order_by(TelemetryRow.slot)
                .limit(limit)
            ).all()
        return [(slot, text) for slot, text in rows]

    def mark_unfinished(self, state: str, reason: str) -> list[int]:
        """Give every mission not in a terminal state ``state``; returns their ids."""
        with self._session() as s:
            ids = list(
                s.scalars(select(MissionRow.id).where(MissionRow.state.not_in(TERMINAL_STATES)))
            )
        for mission_id in ids:
            self.record_state(mission_id, state, reason)
        return ids

    def count_by_state(self) -> dict[str, int]:
        with self._session() as s:
            rows = s.execute(select(MissionRow.state, func.count()).group_by(MissionRow.state))
            return {state: n for state, n in rows}
