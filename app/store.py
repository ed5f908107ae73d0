"""The patient store: patients, their plans and the sessions played, in one database.

By default a SQLite file ``rehab.sqlite3`` in the data directory, opened with
``journal_mode=WAL``, ``synchronous=FULL`` (a commit is on disk before it is
acknowledged), ``foreign_keys=ON`` and a busy timeout; write transactions start with
``BEGIN IMMEDIATE`` (so two writers never deadlock on a lock upgrade) and are serialised
in-process by a lock (fair, no busy-wait).  The file is created readable by its owner
only.  Any SQLAlchemy URL works instead (``REHAB_CONSOLE_DATABASE_URL``); a plain
``postgresql://`` URL uses psycopg 3.  Every console pointed at one PostgreSQL shares it.

The schema is migrated with alembic (``app/migrations``) when a :class:`Store` opens,
under a PostgreSQL advisory lock, so consoles starting together migrate once.

Plans keep the profile they were validated against (``profile``: the patient's leg in
mm/deg and the device) and its sha256 (``profile_hash``).  A plan is ``stale`` when the
patient's current profile hashes differently, or when it was imported (a file is not
trusted: its plans are revalidated on this console before they play).

Errors: :class:`NotFoundError` (``"patient not found"``) and :class:`ConflictError` (a
duplicate code, an outdated version), which :func:`app.routes.patients.install_store`
turns into 404 and 409.
"""

from __future__ import annotations

import contextlib
import csv
import hashlib
import io
import json
import logging
import os
import threading
from collections.abc import Iterator, Mapping
from dataclasses import asdict, dataclass
from datetime import UTC, date, datetime
from pathlib import Path
from types import EllipsisType
from typing import Any, Literal

import orjson
from sqlalchemy import (
    JSON,
    BigInteger,
    Boolean,
    Date,
    DateTime,
    Engine,
    Float,
    ForeignKey,
    Integer,
    LargeBinary,
    MetaData,
    String,
    Text,
    UniqueConstraint,
    create_engine,
    delete,
    event,
    func,
    select,
)
from sqlalchemy.dialects.postgresql import JSONB
from sqlalchemy.engine import URL, make_url
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import DeclarativeBase, Mapped, Session, mapped_column
from sqlalchemy.orm.exc import StaleDataError
from sqlalchemy.types import TypeDecorator

__all__ = [
    "DB_FILENAME", "Store", "StoreError", "NotFoundError", "ConflictError",
    "PatientRecord", "PlanRecord", "SessionRecord", "database_url", "sqlite_url",
    "make_profile", "profile_hash", "migrate", "MIGRATIONS_DIR", "AuditEvent", "audit_dict",
    "User", "AuthToken", "AuditRow", "AssessmentRecord",
]

log = logging.getLogger("rehab_console.store")

DB_FILENAME = "rehab.sqlite3"
MIGRATIONS_DIR = Path(__file__).resolve().parent / "migrations"
BUSY_TIMEOUT_S = 30.0
_PG_MIGRATION_LOCK = 0x7265686162  # "rehab": pg_advisory_xact_lock key
#: the leg's joint limits an accepted ROM assessment sets
LIMIT_FIELDS = ("hip_min_deg", "hip_max_deg", "knee_min_deg", "knee_max_deg")


# -- errors ------------------------------------------------------------------------------

class StoreError(Exception):
    """Base of what the store refuses."""


class NotFoundError(StoreError):
    """No such record: ``what`` is ``"patient"``, ``"plan"`` or ``"session"``."""

    def __init__(self, what: str, id: int | None = None):
        self.what = what
        self.id = id
        super().__init__(f"{what} not found")


class ConflictError(StoreError):
    """The request contradicts what is stored (a taken code, an outdated version)."""

    def __init__(self, field: str, value: Any, allowed: str, reason: str, *,
                 code: str = "conflict", params: dict[str, Any] | None = None):
        self.field = field
        self.value = value
        self.allowed = allowed
        self.reason = reason
        self.code = code  # the error item's machine reason (app.api_errors.REASONS)
        self.params = dict(params or {})
        super().__init__(f"{reason}; allowed: {allowed}")

    def to_dict(self) -> dict[str, Any]:
        return {"field": self.field, "value": self.value, "allowed": self.allowed,
                "msg": str(self)}


# -- column types ------------------------------------------------------------------------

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


def _now() -> datetime:
    return datetime.now(UTC)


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
    are applied only by :meth:`Store.accept_assessment`."""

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


@dataclass(frozen=True)
class AuditEvent:
    """What a route tells the store to record with a change (in the change's transaction):
    the user, their role, the client (address, credential, user agent) and a reason.  The
    store fills in the action, target and patient."""

    user: str
    role: str | None = None
    client: str | None = None
    reason: str | None = None


def _audit(s: Session, ev: AuditEvent | None, action: str, target: str | None,
           patient_id: int | None, detail: Mapping[str, Any] | None = None) -> None:
    if ev is None:
        return
    s.add(AuditRow(at=_now(), user=ev.user[:64], role=ev.role, client=(ev.client or None) and ev.client[:300],
                   action=action, target=target, patient_id=patient_id,
                   reason=ev.reason or None, detail=_plain(detail)))


def audit_dict(r: AuditRow) -> dict[str, Any]:
    return {"id": r.id, "at": r.at.isoformat(), "user": r.user, "role": r.role,
            "client": r.client, "action": r.action, "target": r.target,
            "patient_id": r.patient_id, "reason": r.reason, "detail": r.detail,
            "imported_at": None if r.imported_at is None else r.imported_at.isoformat(),
            "original_id": r.original_id}


# -- records (plain, immutable values handed out by the store) ---------------------------

@dataclass(frozen=True)
class PatientRecord:
    id: int
    code: str
    leg: dict[str, Any]
    device: str
    notes: str
    created_at: datetime
    updated_at: datetime
    version: int
    profile_hash: str
    limits: dict[str, Any] | None = None

    @property
    def profile(self) -> dict[str, Any]:
        return make_profile(self.leg, self.device)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class PlanRecord:
    id: int
    patient_id: int
    name: str
    trajectory: dict[str, Any]
    limits: dict[str, Any] | None
    valid: bool
    validation: dict[str, Any] | None
    profile: dict[str, Any] | None
    profile_hash: str | None
    stale: bool
    created_at: datetime
    validated_at: datetime | None

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class SessionRecord:
    """A session: a playback of a plan (``kind`` "playback") or a run on a device link
    (``kind`` "run", with how it ``ended``, its ``tracking`` summary and ``fault``; the
    trace is read with :meth:`Store.session_trace`)."""

    id: int
    patient_id: int | None
    plan_id: int | None
    plan_name: str
    started_at: datetime
    ended_at: datetime | None
    cycles_completed: int
    stopped_early: bool
    kind: str = "playback"
    ended: str | None = None
    leg: dict[str, Any] | None = None
    device: str | None = None
    link: dict[str, Any] | None = None
    trajectory: dict[str, Any] | None = None
    speed: float | None = None
    tracking: dict[str, Any] | None = None
    fault: dict[str, Any] | None = None
    repetitions: int | None = None
    trace_samples: int | None = None
    flushed_at: datetime | None = None

    @property
    def duration_s(self) -> float | None:
        return None if self.ended_at is None else (self.ended_at - self.started_at).total_seconds()

    def to_dict(self) -> dict[str, Any]:
        return asdict(self) | {"duration_s": self.duration_s}


@dataclass(frozen=True)
class AssessmentRecord:
    id: int
    patient_id: int
    date: date
    kind: str
    values: dict[str, Any]
    notes: str
    created_at: datetime
    created_by: str
    proposal: dict[str, Any] | None
    patient_version: int | None
    accepted_at: datetime | None
    accepted_by: str | None
    accept_reason: str | None

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


# -- profiles ----------------------------------------------------------------------------

def _canonical(value: Any) -> Any:
    """The form a profile is hashed in: numbers as floats (no -0.0), no None in objects."""
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    if isinstance(value, int | float):
        return float(value) + 0.0
    if isinstance(value, Mapping):
        return {str(k): _canonical(v) for k, v in value.items() if v is not None}
    if isinstance(value, list | tuple):
        return [_canonical(v) for v in value]
    raise TypeError(f"profile value of type {type(value).__name__} is not JSON")


def make_profile(leg: Mapping[str, Any], device: str) -> dict[str, Any]:
    """The profile a plan is validated against: the leg (mm/deg, as entered) and the device."""
    return {"leg": _canonical(leg), "device": device}


def profile_hash(profile: Mapping[str, Any]) -> str:
    """sha256 of the canonical JSON of a profile (64 hex digits)."""
    text = json.dumps(_canonical(profile), sort_keys=True, separators=(",", ":"),
                      ensure_ascii=True, allow_nan=False)
    return hashlib.sha256(text.encode("ascii")).hexdigest()


def _leg(leg: Mapping[str, Any]) -> dict[str, Any]:
    """A leg as stored: plain JSON, numbers as floats, no None fields."""
    return _canonical(_plain(dict(leg)))


def _plain(value: Any) -> Any:
    """A caller's value as plain JSON data (numpy arrays, tuples, pydantic models ok);
    non-finite floats become null, as in every API answer."""
    if value is None:
        return None

    def default(o):
        dump = getattr(o, "model_dump", None)
        if dump is not None:
            return dump(mode="json", exclude_none=True)
        raise TypeError(f"{type(o).__name__} is not JSON")

    return orjson.loads(orjson.dumps(value, default=default,
                                     option=orjson.OPT_SERIALIZE_NUMPY | orjson.OPT_NON_STR_KEYS))


# -- engines and migrations --------------------------------------------------------------

def sqlite_url(path: str | os.PathLike) -> str:
    return URL.create("sqlite+pysqlite", database=str(Path(path).resolve())).render_as_string()


def database_url(settings: Any) -> str:
    """The store's URL: ``settings.database_url``, else ``REHAB_CONSOLE_DATABASE_URL``,
    else the SQLite file ``rehab.sqlite3`` in ``settings.data_dir``."""
    url = getattr(settings, "database_url", None) or os.environ.get("REHAB_CONSOLE_DATABASE_URL")
    if url:
        return str(url)
    return sqlite_url(Path(settings.data_dir) / DB_FILENAME)


def _json_dumps(value: Any) -> str:
    return json.dumps(value, allow_nan=False, ensure_ascii=False, separators=(",", ":"))


def _create_private_file(path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with contextlib.suppress(FileExistsError):
        os.close(os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o600))


def _make_engine(url: str) -> Engine:
    u = make_url(url)
    if u.drivername in ("postgresql", "postgres"):
        u = u.set(drivername="postgresql+psycopg")
    if u.get_backend_name() != "sqlite":
        return create_engine(u, pool_pre_ping=True, pool_size=10, max_overflow=30,
                             json_serializer=_json_dumps)
    if not u.database or u.database == ":memory:" or u.database.startswith("file:"):
        raise StoreError(f"the SQLite store needs a file path, got {u.database!r}")
    _create_private_file(Path(u.database))
    engine = create_engine(
        u, connect_args={"timeout": BUSY_TIMEOUT_S, "check_same_thread": False},
        pool_size=8, max_overflow=56, pool_timeout=BUSY_TIMEOUT_S, json_serializer=_json_dumps)

    @event.listens_for(engine, "connect")
    def _on_connect(dbapi_conn, _record):
        dbapi_conn.isolation_level = None        # the "begin" hook below emits BEGIN itself
        cur = dbapi_conn.cursor()
        mode = cur.execute("PRAGMA journal_mode=WAL").fetchone()[0]
        if str(mode).lower() != "wal":
            log.warning("SQLite refused WAL (journal_mode=%s) for %s", mode, u.database)
        cur.execute("PRAGMA synchronous=FULL")
        cur.execute("PRAGMA foreign_keys=ON")
        cur.execute(f"PRAGMA busy_timeout={int(BUSY_TIMEOUT_S * 1000)}")
        cur.close()

    @event.listens_for(engine, "begin")
    def _on_begin(conn):
        write = conn.get_execution_options().get("rehab_write", False)
        conn.exec_driver_sql("BEGIN IMMEDIATE" if write else "BEGIN")

    return engine


def _alembic_config(connection=None):
    from alembic.config import Config

    cfg = Config()
    cfg.set_main_option("script_location", str(MIGRATIONS_DIR))
    cfg.set_main_option("path_separator", "os")
    if connection is not None:
        cfg.attributes["connection"] = connection
    return cfg


def migrate(engine: Engine) -> str:
    """Bring the schema to the newest revision in one transaction; return that revision."""
    from alembic import command
    from alembic.runtime.migration import MigrationContext
    from alembic.script import ScriptDirectory
    from alembic.util import CommandError

    with engine.connect() as conn, conn.begin():
        if conn.dialect.name == "postgresql":
            conn.exec_driver_sql(f"SELECT pg_advisory_xact_lock({_PG_MIGRATION_LOCK})")
        cfg = _alembic_config(conn)
        head = ScriptDirectory.from_config(cfg).get_current_head()
        try:
            command.upgrade(cfg, "head")
        except CommandError as e:
            current = MigrationContext.configure(conn).get_current_revision()
            raise StoreError(
                f"the database is at schema revision {current!r}, which this Rehab Console "
                f"does not know (its newest is {head!r}): was it written by a newer version? "
                f"({e})") from None
        current = MigrationContext.configure(conn).get_current_revision()
    if current != head:   # pragma: no cover - alembic guarantees it
        raise StoreError(f"migration ended at {current!r}, expected {head!r}")
    return head


# -- the store ---------------------------------------------------------------------------

class Store:
    """Patients, plans and sessions in one database (see the module docstring).

    Every method is one transaction and returns plain frozen records; the store is
    safe to share between threads.
    """

    def __init__(self, url: str, *, migrate_schema: bool = True):
        self._engine = _make_engine(url)
        self.url = self._engine.url
        self.dialect: str = self._engine.dialect.name
        self._write_engine = self._engine.execution_options(rehab_write=True)
        self._write_lock: contextlib.AbstractContextManager = (
            threading.Lock() if self.dialect == "sqlite" else contextlib.nullcontext())
        self.revision = migrate(self._write_engine) if migrate_schema else None
        log.info("store at %s, schema %s", self.url.render_as_string(hide_password=True),
                 self.revision)

    @classmethod
    def from_settings(cls, settings: Any) -> Store:
        return cls(database_url(settings))

    def close(self) -> None:
        self._engine.dispose()

    def __repr__(self) -> str:
        return f"Store({self.url.render_as_string(hide_password=True)!r})"

    # -- transactions --------------------------------------------------------------------
    @contextlib.contextmanager
    def _reading(self) -> Iterator[Session]:
        with Session(self._engine, expire_on_commit=False) as s, s.begin():
            yield s

    @contextlib.contextmanager
    def _writing(self) -> Iterator[Session]:
        with self._write_lock, Session(self._write_engine, expire_on_commit=False) as s, s.begin():
            yield s

    # -- patients ------------------------------------------------------------------------
    def create_patient(self, code: str, leg: Mapping[str, Any], device: str,
                       notes: str = "", *, limits: Mapping[str, Any] | None = None,
                       audit: AuditEvent | None = None) -> PatientRecord:
        """A new patient. ``leg`` in mm/deg as the API takes it (already checked);
        ``limits`` the patient's own limits and comfort share (already checked).

        Raises ConflictError (field ``code``) when another patient has ``code``."""
        now = _now()
        try:
            with self._writing() as s:
                self._code_free(s, code)
                p = Patient(code=code, leg=_leg(leg), device=device, notes=notes,
                            limits=_plain(limits) if limits else None,
                            created_at=now, updated_at=now)
                s.add(p)
                s.flush()
                _audit(s, audit, "patient.create", f"patient/{p.id}", p.id,
                       {"code": code, "device": device, "leg": p.leg})
                return _patient_record(p)
        except IntegrityError:
            raise _code_taken(code) from None

    def list_patients(self, *, code: str | None = None, limit: int | None = None,
                      offset: int = 0) -> list[PatientRecord]:
        q = select(Patient).order_by(Patient.id).offset(offset).limit(limit)
        if code is not None:
            q = q.where(Patient.code == code)
        with self._reading() as s:
            return [_patient_record(p) for p in s.scalars(q)]

    def get_patient(self, patient_id: int) -> PatientRecord:
        with self._reading() as s:
            return _patient_record(self._patient(s, patient_id))

    def patient_profile(self, patient_id: int) -> dict[str, Any]:
        """The patient's current profile ``{"leg", "device"}`` (what plans validate against)."""
        return self.get_patient(patient_id).profile

    def update_patient(self, patient_id: int, *, code: str, leg: Mapping[str, Any], device: str,
                       notes: str = "", expected_version: int | None = None,
                       limits: Mapping[str, Any] | None | EllipsisType = ...,
                       audit: AuditEvent | None = None) -> PatientRecord:
        """Replace a patient's code, leg, device and notes (and ``limits``, unless left
        ``...``: then they stay); ``version`` goes up by one.

        With ``expected_version``, refuse (ConflictError, field ``version``) unless the
        stored version is that: of concurrent updates of one version one wins, the
        others get ConflictError.  Without it, concurrent updates queue on the row."""
        try:
            with self._writing() as s:
                p = self._patient(s, patient_id, lock=True)
                if expected_version is not None and p.version != expected_version:
                    raise _outdated(expected_version, p.version)
                if code != p.code:
                    self._code_free(s, code)
                before = {"code": p.code, "device": p.device, "leg": dict(p.leg),
                          "notes_changed": p.notes != notes}
                p.code, p.leg, p.device, p.notes = code, _leg(leg), device, notes
                if limits is not ...:
                    p.limits = _plain(limits) if limits else None
                _audit(s, audit, "patient.update", f"patient/{p.id}", p.id,
                       {"before": before, "after": {"code": code, "device": device, "leg": p.leg}})
                p.updated_at = _now()
                s.flush()
                return _patient_record(p)
        except IntegrityError:
            raise _code_taken(code) from None
        except StaleDataError:   # pragma: no cover - the row lock prevents it
            raise _outdated(expected_version, None) from None

    def delete_patient(self, patient_id: int, *, audit: AuditEvent | None = None) -> None:
        """Delete a patient with their plans and sessions (their audit trail stays)."""
        with self._writing() as s:
            code = s.scalar(select(Patient.code).where(Patient.id == patient_id))
            if s.execute(delete(Patient).where(Patient.id == patient_id)).rowcount != 1:
                raise NotFoundError("patient", patient_id)
            _audit(s, audit, "patient.delete", f"patient/{patient_id}", patient_id, {"code": code})

    # -- plans ---------------------------------------------------------------------------
    def add_plan(self, patient_id: int, name: str, trajectory: Mapping[str, Any],
                 limits: Mapping[str, Any] | None, valid: bool,
                 validation: Mapping[str, Any] | None,
                 profile: Mapping[str, Any] | None = None, *,
                 audit: AuditEvent | None = None) -> PlanRecord:
        """Store a plan with its validation and the profile it was validated against.

        ``profile`` should be what :meth:`patient_profile` gave before validating; if
        the patient changed meanwhile, the plan is stored stale (never wrongly fresh).
        ``None``: the patient's profile now."""
        try:
            with self._writing() as s:
                p = self._patient(s, patient_id)
                snap = make_profile(p.leg, p.device) if profile is None else _plain(dict(profile))
                now = _now()
                plan = Plan(patient_id=p.id, name=name, trajectory=_plain(dict(trajectory)),
                            limits=_plain(limits), valid=bool(valid),
                            validation=_plain(validation), profile=snap,
                            profile_hash=profile_hash(snap), created_at=now, validated_at=now)
                s.add(plan)
                s.flush()
                _audit(s, audit, "plan.create", f"plan/{plan.id}", p.id,
                       {"name": name, "trajectory": plan.trajectory, "limits": plan.limits,
                        "valid": plan.valid})
                return _plan_record(plan, _patient_hash(p))
        except IntegrityError:   # the patient was deleted concurrently (PostgreSQL)
            raise NotFoundError("patient", patient_id) from None

    def list_plans(self, patient_id: int) -> list[PlanRecord]:
        with self._reading() as s:
            h = _patient_hash(self._patient(s, patient_id))
            q = select(Plan).where(Plan.patient_id == patient_id).order_by(Plan.id)
            return [_plan_record(pl, h) for pl in s.scalars(q)]

    def get_plan(self, plan_id: int, *, patient_id: int | None = None) -> PlanRecord:
        """A plan with ``stale`` computed now; ``patient_id`` checks whose it is."""
        with self._reading() as s:
            pl = self._plan(s, plan_id, patient_id)
            return _plan_record(pl, _patient_hash(self._patient(s, pl.patient_id)))

    def revalidate_plan(self, plan_id: int, *, valid: bool, validation: Mapping[str, Any] | None,
                        profile: Mapping[str, Any], patient_id: int | None = None,
                        audit: AuditEvent | None = None) -> PlanRecord:
        """Record a new validation of a stored plan (clears ``stale`` if ``profile`` is
        the patient's current one)."""
        with self._writing() as s:
            pl = self._plan(s, plan_id, patient_id)
            snap = _plain(dict(profile))
            pl.valid, pl.validation = bool(valid), _plain(validation)
            pl.profile, pl.profile_hash, pl.validated_at = snap, profile_hash(snap), _now()
            s.flush()
            _audit(s, audit, "plan.revalidate", f"plan/{pl.id}", pl.patient_id, {"valid": pl.valid})
            return _plan_record(pl, _patient_hash(self._patient(s, pl.patient_id)))

    def delete_plan(self, plan_id: int, *, patient_id: int | None = None,
                    audit: AuditEvent | None = None) -> None:
        """Delete a plan; its sessions stay in the history (with ``plan_id`` null)."""
        with self._writing() as s:
            pl = self._plan(s, plan_id, patient_id)
            _audit(s, audit, "plan.delete", f"plan/{pl.id}", pl.patient_id, {"name": pl.name})
            s.delete(pl)

    # -- sessions ------------------------------------------------------------------------
    def start_session(self, plan_id: int | None, *, started_at: datetime | None = None,
                      patient_id: int | None = None, name: str | None = None,
                      audit: AuditEvent | None = None) -> SessionRecord:
        """A session that has begun (``ended_at`` null until :meth:`finish_session`): a
        crash in the middle still leaves it in the history.  Without a plan
        (``plan_id`` None), an exercise played for ``patient_id``, called ``name``."""
        with self._writing() as s:
            if plan_id is None:
                if patient_id is None or not name:
                    raise ValueError("a session without a plan needs patient_id and name")
                p = self._patient(s, patient_id)
                pid, pname = None, name[:200]
            else:
                pl = self._plan(s, plan_id, None)
                p, pid, pname = None, pl.id, pl.name
            ps = PlaySession(plan_id=pid, patient_id=p.id if p else pl.patient_id, plan_name=pname,
                             started_at=started_at or _now(), ended_at=None,
                             cycles_completed=0, stopped_early=False, kind="playback")
            s.add(ps)
            s.flush()
            _audit(s, audit, "plan.play", f"session/{ps.id}", ps.patient_id,
                   {"plan_id": pid, "plan": pname})
            return _session_record(ps)

    def finish_session(self, session_id: int, *, cycles_completed: int, stopped_early: bool,
                       ended_at: datetime | None = None) -> SessionRecord:
        with self._writing() as s:
            ps = s.get(PlaySession, session_id)
            if ps is None:
                raise NotFoundError("session", session_id)
            ps.ended_at = _checked_end(ps.started_at, ended_at or _now())
            ps.cycles_completed = _checked_cycles(cycles_completed)
            ps.stopped_early = bool(stopped_early)
            ps.ended = "stopped" if stopped_early else "completed"
            s.flush()
            return _session_record(ps)

    def record_session(self, plan_id: int, *, started_at: datetime, ended_at: datetime | None,
                       cycles_completed: int, stopped_early: bool) -> SessionRecord:
        """One playback of a plan, recorded whole."""
        with self._writing() as s:
            pl = self._plan(s, plan_id, None)
            ps = PlaySession(plan_id=pl.id, patient_id=pl.patient_id, plan_name=pl.name,
                             started_at=started_at,
                             ended_at=None if ended_at is None else _checked_end(started_at, ended_at),
                             cycles_completed=_checked_cycles(cycles_completed),
                             stopped_early=bool(stopped_early), kind="playback",
                             ended=None if ended_at is None else
                             ("stopped" if stopped_early else "completed"))
            s.add(ps)
            s.flush()
            return _session_record(ps)

    # -- assessments ---------------------------------------------------------------------
    def add_assessment(self, patient_id: int, *, date: date, kind: str, values: Mapping[str, Any],
                       notes: str = "", created_by: str = "anonymous",
                       proposal: Mapping[str, Any] | None = None,
                       patient_version: int | None = None,
                       audit: AuditEvent | None = None) -> AssessmentRecord:
        """Store an assessment (and, for ROM, the limits it proposes, computed against the
        patient at ``patient_version``: the proposal is stored as not accepted)."""
        try:
            with self._writing() as s:
                p = self._patient(s, patient_id)
                a = Assessment(patient_id=p.id, date=date, kind=kind, values=_plain(dict(values)),
                               notes=notes, created_at=_now(), created_by=created_by[:64],
                               proposal=_plain(proposal), patient_version=patient_version)
                s.add(a)
                s.flush()
                _audit(s, audit, "assessment.create", f"assessment/{a.id}", p.id,
                       {"date": date.isoformat(), "kind": kind, "values": a.values,
                        "proposal": None if proposal is None else a.proposal.get("after")})
                return _assessment_record(a)
        except IntegrityError:   # the patient was deleted concurrently (PostgreSQL)
            raise NotFoundError("patient", patient_id) from None

    def list_assessments(self, patient_id: int, *, kind: str | None = None) -> list[AssessmentRecord]:
        """A patient's assessments by date (then as entered)."""
        q = (select(Assessment).where(Assessment.patient_id == patient_id)
             .order_by(Assessment.date, Assessment.id))
        if kind is not None:
            q = q.where(Assessment.kind == kind)
        with self._reading() as s:
            self._patient(s, patient_id)
            return [_assessment_record(a) for a in s.scalars(q)]

    def get_assessment(self, patient_id: int, assessment_id: int) -> AssessmentRecord:
        with self._reading() as s:
            return _assessment_record(self._assessment(s, patient_id, assessment_id))

    def delete_assessment(self, patient_id: int, assessment_id: int, *,
                          audit: AuditEvent | None = None) -> None:
        """Delete an assessment (limits it set when accepted stay: the trail says so)."""
        with self._writing() as s:
            a = self._assessment(s, patient_id, assessment_id)
            _audit(s, audit, "assessment.delete", f"assessment/{a.id}", patient_id,
                   {"date": a.date.isoformat(), "kind": a.kind, "values": a.values,
                    "accepted": a.accepted_at is not None})
            s.delete(a)

    def accept_assessment(self, patient_id: int, assessment_id: int, *, leg: Mapping[str, Any],
                          expected_version: int, accepted_by: str,
                          audit: AuditEvent | None = None) -> tuple[PatientRecord, AssessmentRecord]:
        """Apply a ROM assessment's proposal: the patient's leg becomes ``leg`` (the route
        built it from the proposal and checked it on the device) in one transaction with
        the assessment marked accepted and one audit record.  ConflictError when the
        assessment has no proposal or was accepted already, or when the patient is no
        longer at ``expected_version`` (the version the proposal was computed at)."""
        with self._writing() as s:
            p = self._patient(s, patient_id, lock=True)
            a = self._assessment(s, patient_id, assessment_id)
            if a.proposal is None:
                raise ConflictError("assessment_id", assessment_id, "a ROM assessment",
                                    f"assessment {assessment_id} ({a.kind}) proposes no limits")
            if a.patient_version is None and a.accepted_at is None:
                raise ConflictError("assessment_id", assessment_id, "a proposal made on this console",
                                    f"assessment {assessment_id} was imported: its proposal was made "
                                    "against the patient as exported; enter the measurement again "
                                    "for a proposal here")
            if a.accepted_at is not None:
                raise ConflictError("assessment_id", assessment_id, "an assessment not yet accepted",
                                    f"assessment {assessment_id} was accepted already "
                                    f"({a.accepted_at.isoformat()} by {a.accepted_by})")
            if p.version != expected_version or a.patient_version != expected_version:
                raise ConflictError(
                    "version", a.patient_version, f"the patient's current version ({p.version})",
                    f"the patient changed since this proposal (it was made at version "
                    f"{a.patient_version}, the patient is at {p.version}): enter the "
                    "measurement again for a new proposal")
            before = {k: p.leg.get(k) for k in LIMIT_FIELDS}
            p.leg = _leg(leg)
            p.updated_at = _now()
            a.accepted_at, a.accepted_by = p.updated_at, accepted_by[:64]
            a.accept_reason = audit.reason if audit is not None else None
            _audit(s, audit, "assessment.accept", f"assessment/{a.id}", p.id,
                   {"before": before, "after": {k: p.leg.get(k) for k in LIMIT_FIELDS},
                    "date": a.date.isoformat()})
            s.flush()
            return _patient_record(p), _assessment_record(a)

    # -- runs: sessions with a trace ------------------------------------------------------
    def start_run(self, *, patient_id: int | None, plan_id: int | None, name: str,
                  leg: Mapping[str, Any], device: str, link: Mapping[str, Any],
                  trajectory: Mapping[str, Any], speed: float, repetitions: int,
                  started_at: datetime | None = None) -> SessionRecord:
        """A run's session, ``ended`` "running" until :meth:`finish_run` (a server killed
        meanwhile leaves it so: :meth:`mark_interrupted` at the next start).  With
        ``plan_id`` the patient is the plan's."""
        with self._writing() as s:
            if plan_id is not None:
                pl = self._plan(s, plan_id, patient_id)
                patient_id = pl.patient_id
            elif patient_id is not None:
                self._patient(s, patient_id)
            ps = PlaySession(plan_id=plan_id, patient_id=patient_id, plan_name=name[:200],
                             started_at=started_at or _now(), ended_at=None, cycles_completed=0,
                             stopped_early=False, kind="run", ended="running", leg=_plain(dict(leg)),
                             device=device, link=_plain(dict(link)),
                             trajectory=_plain(dict(trajectory)), speed=float(speed),
                             repetitions=int(repetitions), trace_samples=0)
            s.add(ps)
            s.flush()
            return _session_record(ps)

    def append_trace(self, session_id: int, data: bytes, samples: int, *,
                     cycles_completed: int | None = None) -> int:
        """Append an encoded piece of a run's trace (one transaction, on disk when it
        returns); the samples stored so far."""
        with self._writing() as s:
            ps = s.get(PlaySession, session_id)
            if ps is None:
                raise NotFoundError("session", session_id)
            seq = s.scalar(select(func.count()).select_from(TraceChunk)
                           .where(TraceChunk.session_id == session_id)) or 0
            s.add(TraceChunk(session_id=session_id, seq=int(seq), samples=int(samples),
                             data=bytes(data)))
            ps.trace_samples = int(ps.trace_samples or 0) + int(samples)
            ps.flushed_at = _now()
            if cycles_completed is not None:
                ps.cycles_completed = _checked_cycles(cycles_completed)
            s.flush()
            return ps.trace_samples

    def finish_run(self, session_id: int, *, ended: str, tracking: Mapping[str, Any] | None,
                   fault: Mapping[str, Any] | None, cycles_completed: int,
                   ended_at: datetime | None = None) -> SessionRecord:
        if ended not in ("completed", "stopped", "guard"):
            raise ValueError(f"ended must be completed, stopped or guard, got {ended!r}")
        with self._writing() as s:
            ps = s.get(PlaySession, session_id)
            if ps is None:
                raise NotFoundError("session", session_id)
            ps.ended = ended
            ps.ended_at = _checked_end(ps.started_at, ended_at or _now())
            ps.tracking, ps.fault = _plain(tracking), _plain(fault)
            ps.cycles_completed = _checked_cycles(cycles_completed)
            ps.stopped_early = ended != "completed"
            s.flush()
            return _session_record(ps)

    def heartbeat(self, session_id: int) -> None:
        """A running run's sign of life without new samples (a move to its start, a
        stall): its ``flushed_at`` (the trace is complete up to now) moves on."""
        with self._writing() as s:
            ps = s.get(PlaySession, session_id)
            if ps is None:
                raise NotFoundError("session", session_id)
            if ps.ended == "running":
                ps.flushed_at = _now()
                s.flush()

    def mark_interrupted(self, console_id: str | None = None,
                         stale_after_s: float | None = None) -> list[int]:
        """Sessions a killed server left open: a run ``running`` becomes ``interrupted``
        (ended at its last flush, its trace kept up to there); a playback without an end
        is ``interrupted`` too.  The ids.

        ``console_id`` (a console's own id, kept in each run's ``link`` as
        ``console_id``): only this console's runs, runs that name no console (older
        rows), and runs whose last sign of life (flush or :meth:`heartbeat`, else their
        start) is older than ``stale_after_s`` are closed, so consoles sharing one
        database do not close each other's running runs.  None: every open session."""
        with self._writing() as s:
            q = select(PlaySession).where(
                (PlaySession.ended == "running")
                | (PlaySession.ended.is_(None) & PlaySession.ended_at.is_(None)))
            now = _now()
            ids = []
            for ps in s.scalars(q):
                if console_id is not None and ps.kind == "run":
                    owner = (ps.link or {}).get("console_id")
                    seen = ps.flushed_at or ps.started_at
                    if seen is not None and seen.tzinfo is None:
                        seen = seen.replace(tzinfo=now.tzinfo)
                    stale = stale_after_s is not None and seen is not None and \
                        (now - seen).total_seconds() > stale_after_s
                    if owner is not None and owner != console_id and not stale:
                        continue  # another console's live run
                ps.ended = "interrupted"
                if ps.kind == "run":
                    ps.ended_at = ps.flushed_at or ps.started_at
                    ps.stopped_early = True
                ids.append(ps.id)
            s.flush()
            return ids

    def get_session(self, session_id: int) -> SessionRecord:
        with self._reading() as s:
            ps = s.get(PlaySession, session_id)
            if ps is None:
                raise NotFoundError("session", session_id)
            return _session_record(ps)

    def session_trace(self, session_id: int) -> list[bytes]:
        """The encoded pieces of a session's trace, in order (NotFoundError if no such
        session; empty for a playback)."""
        with self._reading() as s:
            if s.get(PlaySession, session_id) is None:
                raise NotFoundError("session", session_id)
            q = (select(TraceChunk.data).where(TraceChunk.session_id == session_id)
                 .order_by(TraceChunk.seq))
            return [bytes(d) for d in s.scalars(q)]

    def list_sessions(self, patient: int | None = None, *, plan: int | None = None,
                      limit: int | None = None, offset: int = 0) -> list[SessionRecord]:
        """Sessions, oldest first; ``patient``/``plan`` filter (NotFoundError if the
        patient does not exist)."""
        q = select(PlaySession).order_by(PlaySession.started_at, PlaySession.id)
        if patient is not None:
            q = q.where(PlaySession.patient_id == patient)
        if plan is not None:
            q = q.where(PlaySession.plan_id == plan)
        with self._reading() as s:
            if patient is not None:
                self._patient(s, patient)
            return [_session_record(x) for x in s.scalars(q.offset(offset).limit(limit))]

    CSV_COLUMNS = ("session_id", "patient_id", "patient_code", "plan_id", "plan_name",
                   "started_at", "ended_at", "duration_s", "cycles_completed", "stopped_early")

    def sessions_csv(self, patient: int | None = None) -> str:
        """Sessions as CSV (RFC 4180, header row, UTC ISO 8601 times; a cell that a
        spreadsheet would run as a formula is prefixed with ``'``)."""
        q = (select(PlaySession, Patient.code).outerjoin(Patient, Patient.id == PlaySession.patient_id)
             .order_by(PlaySession.started_at, PlaySession.id))
        if patient is not None:
            q = q.where(PlaySession.patient_id == patient)
        out = io.StringIO()
        w = csv.writer(out, lineterminator="\r\n")
        w.writerow(self.CSV_COLUMNS)
        with self._reading() as s:
            if patient is not None:
                self._patient(s, patient)
            for ps, code in s.execute(q):
                r = _session_record(ps)
                w.writerow([r.id, "" if r.patient_id is None else r.patient_id, _cell(code or ""),
                            "" if r.plan_id is None else r.plan_id,
                            _cell(r.plan_name), r.started_at.isoformat(),
                            "" if r.ended_at is None else r.ended_at.isoformat(),
                            "" if r.duration_s is None else f"{r.duration_s:.3f}",
                            r.cycles_completed, "true" if r.stopped_early else "false"])
        return out.getvalue()

    # -- export and import ---------------------------------------------------------------
    def export_patient(self, patient_id: int) -> dict[str, Any]:
        """One patient with their plans as plain JSON data (times as ISO 8601 strings),
        in the format :meth:`import_patient` reads."""
        from .store_schemas import EXPORT_FORMAT, EXPORT_FORMAT_VERSION

        with self._reading() as s:
            p = self._patient(s, patient_id)
            h = _patient_hash(p)
            plans = [_plan_record(pl, h) for pl in
                     s.scalars(select(Plan).where(Plan.patient_id == p.id).order_by(Plan.id))]
            assessments = [_assessment_record(a) for a in s.scalars(
                select(Assessment).where(Assessment.patient_id == p.id)
                .order_by(Assessment.date, Assessment.id))]
            trail = [audit_dict(r) for r in s.scalars(
                select(AuditRow).where(AuditRow.patient_id == p.id).order_by(AuditRow.id))]
            patient = _patient_record(p)
        return _plain({
            "format": EXPORT_FORMAT,
            "format_version": EXPORT_FORMAT_VERSION,
            "exported_at": _now(),
            "patient": patient.to_dict(),
            "plans": [pl.to_dict() for pl in plans],
            "assessments": [a.to_dict() for a in assessments],
            "audit": trail,
        })

    def import_patient(self, data: Mapping[str, Any], *,
                       on_conflict: Literal["error", "suffix"] = "error") -> int:
        """Import an exported patient with their plans as new records; the new patient id.

        Ids are remapped (the file's are ignored).  If the code is taken:
        ``on_conflict="error"`` raises ConflictError (field ``patient.code``);
        ``"suffix"`` appends ``-2``, ``-3``, ... (the first free one, within 64
        characters).  Imported plans keep their validation and profile for the record
        but are stale until revalidated here.  The leg is not checked against the device
        here: the route does that (:func:`app.deps.to_leg`)."""
        return self.import_patient_with_plans(data, on_conflict=on_conflict)[0]

    def import_patient_with_plans(self, data: Mapping[str, Any], *,
                                  on_conflict: Literal["error", "suffix"] = "error",
                                  audit: AuditEvent | None = None,
                                  ) -> tuple[int, dict[str, int]]:
        """As :meth:`import_patient`; also the plan ids, old (as in the file) -> new."""
        from .store_schemas import PatientExportIn

        doc = data if isinstance(data, PatientExportIn) else PatientExportIn.model_validate(data)
        src = doc.patient
        now = _now()
        try:
            with self._writing() as s:
                code = self._import_code(s, src.code, on_conflict)
                p = Patient(code=code, leg=_leg(src.leg.model_dump(exclude_none=True)),
                            device=src.device or "orthosis-2014", notes=src.notes,
                            limits=(src.limits.model_dump(exclude_none=True) or None)
                            if src.limits is not None else None,
                            created_at=src.created_at or now, updated_at=now)
                s.add(p)
                s.flush()
                plans = []
                for x in doc.plans:
                    pl = Plan(patient_id=p.id, name=x.name,
                              trajectory=x.trajectory.model_dump(exclude_unset=True),
                              limits=None if x.limits is None else x.limits.model_dump(exclude_unset=True),
                              valid=x.valid, validation=x.validation, profile=x.profile,
                              profile_hash=None, created_at=x.created_at or now,
                              validated_at=x.validated_at)
                    s.add(pl)
                    s.flush()
                    plans.append((x.id, pl.id))
                for x in doc.assessments:   # an imported proposal is never accepted here
                    s.add(Assessment(patient_id=p.id, date=x.date, kind=x.kind, values=_plain(x.values),
                                     notes=x.notes, created_at=x.created_at or now,
                                     created_by=x.created_by,
                                     proposal=None if x.proposal is None else x.proposal.model_dump(),
                                     patient_version=None, accepted_at=x.accepted_at,
                                     accepted_by=x.accepted_by, accept_reason=x.accept_reason))
                # the trail as it was written there, marked imported; append-only here too
                for x in doc.audit:
                    s.add(AuditRow(at=x.at, user=x.user, role=x.role, client=x.client, action=x.action,
                                   target=x.target, patient_id=p.id, reason=x.reason,
                                   detail=_plain(x.detail), imported_at=now,
                                   original_id=x.original_id or x.id))
                _audit(s, audit, "patient.import", f"patient/{p.id}", p.id,
                       {"code": code, "code_in_file": src.code, "plans": len(plans),
                        "assessments": len(doc.assessments), "audit_records": len(doc.audit)})
                return p.id, {str(old): new for old, new in plans if old is not None}
        except IntegrityError:
            raise _code_taken(src.code, field="patient.code") from None

    # -- the audit trail (append-only) ----------------------------------------------------
    def record_audit(self, ev: AuditEvent, action: str, target: str | None = None, *,
                     patient_id: int | None = None,
                     detail: Mapping[str, Any] | None = None) -> None:
        """Append one audit record (for changes made outside this store: device files,
        runs, accounts)."""
        with self._writing() as s:
            _audit(s, ev, action, target, patient_id, detail)

    def list_audit(self, *, patient_id: int | None = None, user: str | None = None,
                   limit: int | None = None, offset: int = 0) -> list[dict[str, Any]]:
        """Audit records, oldest first; ``patient_id`` / ``user`` filter."""
        q = select(AuditRow).order_by(AuditRow.id)
        if patient_id is not None:
            q = q.where(AuditRow.patient_id == patient_id)
        if user is not None:
            q = q.where(AuditRow.user == user)
        with self._reading() as s:
            return [audit_dict(r) for r in s.scalars(q.offset(offset).limit(limit))]

    AUDIT_CSV_COLUMNS = ("id", "at", "user", "role", "client", "action", "target", "patient_id",
                         "reason", "detail")

    def audit_csv(self, *, patient_id: int | None = None) -> str:
        """The audit trail as CSV (RFC 4180; ``detail`` as JSON; cells a spreadsheet would
        evaluate prefixed with ``'``)."""
        out = io.StringIO()
        w = csv.writer(out, lineterminator="\r\n")
        w.writerow(self.AUDIT_CSV_COLUMNS)
        for r in self.list_audit(patient_id=patient_id):
            w.writerow([r["id"], r["at"], _cell(r["user"]), r["role"] or "", _cell(r["client"] or ""),
                        r["action"], _cell(r["target"] or ""),
                        "" if r["patient_id"] is None else r["patient_id"], _cell(r["reason"] or ""),
                        "" if r["detail"] is None else _cell(_json_dumps(r["detail"]))])
        return out.getvalue()

    # -- checks --------------------------------------------------------------------------
    def integrity_check(self) -> list[str]:
        """SQLite's ``PRAGMA integrity_check`` (``["ok"]`` when sound); ``["ok"]`` elsewhere."""
        if self.dialect != "sqlite":
            return ["ok"]
        with self._engine.connect() as c:
            return [r[0] for r in c.exec_driver_sql("PRAGMA integrity_check")]

    # -- helpers -------------------------------------------------------------------------
    @staticmethod
    def _patient(s: Session, patient_id: int, *, lock: bool = False) -> Patient:
        """The patient; ``lock``: ``SELECT ... FOR UPDATE`` (PostgreSQL; SQLite writes are
        serialised anyway)."""
        p = s.get(Patient, patient_id, with_for_update=True if lock else None)
        if p is None:
            raise NotFoundError("patient", patient_id)
        return p

    @staticmethod
    def _plan(s: Session, plan_id: int, patient_id: int | None) -> Plan:
        pl = s.get(Plan, plan_id)
        if pl is None or (patient_id is not None and pl.patient_id != patient_id):
            raise NotFoundError("plan", plan_id)
        return pl

    @staticmethod
    def _assessment(s: Session, patient_id: int, assessment_id: int) -> Assessment:
        a = s.get(Assessment, assessment_id)
        if a is None or a.patient_id != patient_id:
            Store._patient(s, patient_id)
            raise NotFoundError("assessment", assessment_id)
        return a

    @staticmethod
    def _code_free(s: Session, code: str) -> None:
        if s.scalar(select(Patient.id).where(Patient.code == code)) is not None:
            raise _code_taken(code)

    @staticmethod
    def _import_code(s: Session, code: str, on_conflict: str) -> str:
        def free(c: str) -> bool:
            return s.scalar(select(Patient.id).where(Patient.code == c)) is None

        if free(code):
            return code
        if on_conflict != "suffix":
            raise _code_taken(code, field="patient.code",
                              hint=" (import with on_conflict=suffix to take a new code)")
        n = 2
        while not free(candidate := code[:63 - len(str(n))] + f"-{n}"):
            n += 1
        return candidate


def _code_taken(code: str, *, field: str = "code", hint: str = "") -> ConflictError:
    return ConflictError(field, code, "a code no other patient has",
                         f"{field} = {code!r} is already another patient's code{hint}",
                         code="exists")


def _outdated(expected: int | None, current: int | None) -> ConflictError:
    now = "" if current is None else f" (it is {current} now)"
    return ConflictError("version", expected, "the patient's current version (GET it again)",
                         f"version = {expected} is not the patient's current version{now}: "
                         "someone else changed the patient", code="stale",
                         params={"current": current})


def _checked_end(start: datetime, end: datetime) -> datetime:
    if end < start:
        raise ValueError(f"ended_at {end.isoformat()} is before started_at {start.isoformat()}")
    return end


def _checked_cycles(n: int) -> int:
    if isinstance(n, bool) or not isinstance(n, int) or n < 0:
        raise ValueError(f"cycles_completed must be a whole number >= 0, got {n!r}")
    return n


def _cell(text: str) -> str:
    """A CSV cell a spreadsheet will not evaluate (OWASP CSV injection)."""
    return "'" + text if text[:1] in ("=", "+", "-", "@", "\t", "\r") else text


def _patient_hash(p: Patient) -> str:
    return profile_hash(make_profile(p.leg, p.device))


def _patient_record(p: Patient) -> PatientRecord:
    return PatientRecord(id=p.id, code=p.code, leg=dict(p.leg), device=p.device, notes=p.notes,
                         created_at=p.created_at, updated_at=p.updated_at, version=p.version,
                         profile_hash=_patient_hash(p),
                         limits=None if p.limits is None else dict(p.limits))


def _plan_record(pl: Plan, current_hash: str) -> PlanRecord:
    return PlanRecord(id=pl.id, patient_id=pl.patient_id, name=pl.name,
                      trajectory=pl.trajectory, limits=pl.limits, valid=pl.valid,
                      validation=pl.validation, profile=pl.profile, profile_hash=pl.profile_hash,
                      stale=pl.profile_hash is None or pl.profile_hash != current_hash,
                      created_at=pl.created_at, validated_at=pl.validated_at)


def _assessment_record(a: Assessment) -> AssessmentRecord:
    return AssessmentRecord(id=a.id, patient_id=a.patient_id, date=a.date, kind=a.kind,
                            values=dict(a.values), notes=a.notes, created_at=a.created_at,
                            created_by=a.created_by, proposal=a.proposal,
                            patient_version=a.patient_version, accepted_at=a.accepted_at,
                            accepted_by=a.accepted_by, accept_reason=a.accept_reason)


def _session_record(ps: PlaySession) -> SessionRecord:
    return SessionRecord(id=ps.id, patient_id=ps.patient_id, plan_id=ps.plan_id,
                         plan_name=ps.plan_name, started_at=ps.started_at, ended_at=ps.ended_at,
                         cycles_completed=ps.cycles_completed, stopped_early=ps.stopped_early,
                         kind=ps.kind or "playback", ended=ps.ended, leg=ps.leg, device=ps.device,
                         link=ps.link, trajectory=ps.trajectory, speed=ps.speed,
                         tracking=ps.tracking, fault=ps.fault, repetitions=ps.repetitions,
                         trace_samples=ps.trace_samples, flushed_at=ps.flushed_at)
