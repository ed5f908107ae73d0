"""The SQLAlchemy tables of the store (changed only with a migration: ``app/migrations``)."""

from __future__ import annotations

from datetime import UTC, date, datetime
from typing import Any

from sqlalchemy import (
    JSON,
    BigInteger,
    Boolean,
    Date,
    DateTime,
    Float,
    ForeignKey,
    Integer,
    LargeBinary,
    MetaData,
    String,
    Text,
    UniqueConstraint,
)
from sqlalchemy.dialects.postgresql import JSONB
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column
from sqlalchemy.types import TypeDecorator

Id = BigInteger().with_variant(Integer(), "sqlite")   # SQLite: INTEGER PRIMARY KEY AUTOINCREMENT
Json = JSON(none_as_null=True).with_variant(JSONB(none_as_null=True), "postgresql")


class UTCDateTime(TypeDecorator[datetime]):
    """Aware UTC datetimes in, aware UTC datetimes out (SQLite keeps no offset)."""

    impl = DateTime(timezone=True)
    cache_ok = True

    def process_bind_param(self, value: datetime | None, dialect) -> datetime | None:
        if value is None:
            return None
        if value.tzinfo is None:
            raise ValueError("naive datetime given to the store: use an aware UTC datetime")
        value = value.astimezone(UTC)
        return value.replace(tzinfo=None) if dialect.name == "sqlite" else value

    def process_result_value(self, value: datetime | None, dialect) -> datetime | None:
        if value is None:
            return None
        return value.replace(tzinfo=UTC) if value.tzinfo is None else value.astimezone(UTC)



# -- tables ------------------------------------------------------------------------------

class Base(DeclarativeBase):
    metadata = MetaData(naming_convention={
        "ix": "ix_%(table_name)s_%(column_0_name)s",
        "uq": "uq_%(table_name)s_%(column_0_name)s",
        "ck": "ck_%(table_name)s_%(constraint_name)s",
        "fk": "fk_%(table_name)s_%(column_0_name)s_%(referred_table_name)s",
        "pk": "pk_%(table_name)s",
    })
    type_annotation_map = {dict[str, Any]: Json, datetime: UTCDateTime}


class Patient(Base):
    __tablename__ = "patients"
    __table_args__ = {"sqlite_autoincrement": True}   # ids are never reused

    id: Mapped[int] = mapped_column(Id, primary_key=True)
    code: Mapped[str] = mapped_column(String(64), unique=True)
    leg: Mapped[dict[str, Any]]
    device: Mapped[str] = mapped_column(String(64))
    notes: Mapped[str] = mapped_column(Text)
    created_at: Mapped[datetime]
    updated_at: Mapped[datetime]
    version: Mapped[int] = mapped_column(Integer)
    # the patient's own limits and comfort share (REST units; migration 0005), not part of
    # the profile plans validate against: changing them leaves no plan stale
    limits: Mapped[dict[str, Any] | None] = mapped_column(Json, nullable=True)

    __mapper_args__ = {"version_id_col": version}     # UPDATE ... WHERE version = :seen


class Plan(Base):
    __tablename__ = "plans"
    __table_args__ = {"sqlite_autoincrement": True}

    id: Mapped[int] = mapped_column(Id, primary_key=True)
    patient_id: Mapped[int] = mapped_column(
        Id, ForeignKey("patients.id", ondelete="CASCADE"), index=True)
    name: Mapped[str] = mapped_column(String(200))
    trajectory: Mapped[dict[str, Any]]
    limits: Mapped[dict[str, Any] | None]
    valid: Mapped[bool] = mapped_column(Boolean)
    validation: Mapped[dict[str, Any] | None]
    profile: Mapped[dict[str, Any] | None]
    profile_hash: Mapped[str | None] = mapped_column(String(64))
    created_at: Mapped[datetime]
    validated_at: Mapped[datetime | None]


class PlaySession(Base):
    __tablename__ = "sessions"
    __table_args__ = {"sqlite_autoincrement": True}

    id: Mapped[int] = mapped_column(Id, primary_key=True)
    plan_id: Mapped[int | None] = mapped_column(
        Id, ForeignKey("plans.id", ondelete="SET NULL"), index=True)
    patient_id: Mapped[int | None] = mapped_column(
        Id, ForeignKey("patients.id", ondelete="CASCADE"), index=True)
    plan_name: Mapped[str] = mapped_column(String(200))
    started_at: Mapped[datetime]
    ended_at: Mapped[datetime | None]
    cycles_completed: Mapped[int] = mapped_column(Integer)
    stopped_early: Mapped[bool] = mapped_column(Boolean)
    # runs on a device link (kind "run"; "playback" for the 3D player's sessions)
    kind: Mapped[str] = mapped_column(String(16), server_default="playback")
    ended: Mapped[str | None] = mapped_column(String(16))   # running|completed|stopped|guard|interrupted
    leg: Mapped[dict[str, Any] | None]
    device: Mapped[str | None] = mapped_column(String(64))
    link: Mapped[dict[str, Any] | None]
    trajectory: Mapped[dict[str, Any] | None]
    speed: Mapped[float | None] = mapped_column(Float)
    tracking: Mapped[dict[str, Any] | None]
    fault: Mapped[dict[str, Any] | None]
    repetitions: Mapped[int | None] = mapped_column(Integer)
    trace_samples: Mapped[int | None] = mapped_column(Integer)
    flushed_at: Mapped[datetime | None]


class TraceChunk(Base):
    """A run's trace in pieces, appended as the run goes (each one
    :meth:`robot.tracking.Trace.encode`'d; the trace is their concatenation in ``seq``
    order)."""

    __tablename__ = "session_traces"
    __table_args__ = (UniqueConstraint("session_id", "seq"), {"sqlite_autoincrement": True})

    id: Mapped[int] = mapped_column(Id, primary_key=True)
    session_id: Mapped[int] = mapped_column(
        Id, ForeignKey("sessions.id", ondelete="CASCADE"), index=True)
    seq: Mapped[int] = mapped_column(Integer)
    samples: Mapped[int] = mapped_column(Integer)
    data: Mapped[bytes] = mapped_column(LargeBinary)


class User(Base):
    """A person who signs in (therapist or administrator); the password only as its
    argon2 hash (:mod:`app.accounts`)."""

    __tablename__ = "users"
    __table_args__ = {"sqlite_autoincrement": True}

    id: Mapped[int] = mapped_column(Id, primary_key=True)
    username: Mapped[str] = mapped_column(String(64), unique=True)
    role: Mapped[str] = mapped_column(String(16))            # therapist | administrator
    password_hash: Mapped[str] = mapped_column(String(255))
    disabled: Mapped[bool] = mapped_column(Boolean)
    failed_logins: Mapped[int] = mapped_column(Integer)       # in a row, since the last success
    locked_until: Mapped[datetime | None]
    created_at: Mapped[datetime]
    password_changed_at: Mapped[datetime]


class AuthToken(Base):
    """A page's login session (``kind`` "session", in a cookie) or an API client's bearer
    token (``kind`` "api"); only the sha256 of the secret is kept."""

    __tablename__ = "auth_tokens"
    __table_args__ = {"sqlite_autoincrement": True}

    id: Mapped[int] = mapped_column(Id, primary_key=True)
    user_id: Mapped[int] = mapped_column(Id, ForeignKey("users.id", ondelete="CASCADE"), index=True)
    kind: Mapped[str] = mapped_column(String(16))
    name: Mapped[str] = mapped_column(String(100))
    token_hash: Mapped[str] = mapped_column(String(64), unique=True)
    created_at: Mapped[datetime]
    expires_at: Mapped[datetime | None]
    revoked_at: Mapped[datetime | None]
    last_used_at: Mapped[datetime | None]


class AuditRow(Base):
    """One change: who (``user``, as they were named then), when, from which client, what
    (``action`` on ``target``), for whose record (``patient_id``, no foreign key: the
    trail outlives the patient) and why (``reason``).  Append-only: the store has no
    update or delete for it, and the database refuses both (triggers, migration 0003)."""

    __tablename__ = "audit"
    __table_args__ = {"sqlite_autoincrement": True}

    id: Mapped[int] = mapped_column(Id, primary_key=True)
    at: Mapped[datetime] = mapped_column(index=True)
    user: Mapped[str] = mapped_column(String(64))
    role: Mapped[str | None] = mapped_column(String(16))
    client: Mapped[str | None] = mapped_column(String(300))
    action: Mapped[str] = mapped_column(String(64))
    target: Mapped[str | None] = mapped_column(String(200))
    patient_id: Mapped[int | None] = mapped_column(Id, index=True)
    reason: Mapped[str | None] = mapped_column(Text)
    detail: Mapped[dict[str, Any] | None]
    # carried in by a patient import (migration 0004): when, and the id it had where it
    # was written; ``at``, ``user`` and the rest are as they were written there
    imported_at: Mapped[datetime | None]
    original_id: Mapped[int | None] = mapped_column(Id)


class Assessment(Base):
    """A dated assessment of a patient (migration 0004): ``kind`` "rom" (``values``: the
    measured hip/knee angles and their ``source``), "fugl-meyer-le" (``score``) or
    "scored-test" (``name``, ``score``, ``max``).  A ROM assessment keeps the limits it
    proposes (``proposal``, computed against the patient at ``patient_version``); they
    are applied only by :meth:`app.store.Store.accept_assessment`."""

    __tablename__ = "assessments"
    __table_args__ = {"sqlite_autoincrement": True}

    id: Mapped[int] = mapped_column(Id, primary_key=True)
    patient_id: Mapped[int] = mapped_column(
        Id, ForeignKey("patients.id", ondelete="CASCADE"), index=True)
    date: Mapped[date] = mapped_column(Date)
    kind: Mapped[str] = mapped_column(String(32))
    values: Mapped[dict[str, Any]]
    notes: Mapped[str] = mapped_column(Text)
    created_at: Mapped[datetime]
    created_by: Mapped[str] = mapped_column(String(64))
    proposal: Mapped[dict[str, Any] | None]
    patient_version: Mapped[int | None] = mapped_column(Integer)
    accepted_at: Mapped[datetime | None]
    accepted_by: Mapped[str | None] = mapped_column(String(64))
    accept_reason: Mapped[str | None] = mapped_column(Text)
