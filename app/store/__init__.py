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
duplicate code, an outdated version), which :func:`app.services.storage.install_store`
turns into 404 and 409.

Where things are: :mod:`.db` (URL, engine, migrations, transactions), :mod:`.tables` (the
SQLAlchemy tables), :mod:`.records` (the frozen values handed out), :mod:`.profiles` (a
plan's profile and its hash), :mod:`.errors`, :mod:`.values` (plain JSON, times, CSV cells),
and one repository per concept: :mod:`.patients`, :mod:`.plans`, :mod:`.sessions` (played),
:mod:`.runs` (on a device link, with a trace), :mod:`.assessments`, :mod:`.transfer` (export
and import) and :mod:`.audit` (the append-only trail).  :class:`Store` is all of them on one
database.
"""

from __future__ import annotations

from .assessments import LIMIT_FIELDS, AssessmentRepository
from .audit import AuditEvent, AuditRepository, audit_dict
from .db import (
    BUSY_TIMEOUT_S,
    DB_FILENAME,
    MIGRATIONS_DIR,
    _alembic_config,
    _make_engine,
    database_url,
    migrate,
    sqlite_url,
)
from .errors import ConflictError, NotFoundError, StoreError
from .patients import PatientRepository
from .plans import PlanRepository
from .profiles import make_profile, profile_hash
from .records import AssessmentRecord, PatientRecord, PlanRecord, SessionRecord
from .runs import RunRepository
from .sessions import SessionRepository
from .tables import (
    Assessment,
    AuditRow,
    AuthToken,
    Base,
    Patient,
    Plan,
    PlaySession,
    TraceChunk,
    User,
)
from .transfer import TransferRepository

__all__ = [
    "DB_FILENAME", "Store", "StoreError", "NotFoundError", "ConflictError",
    "PatientRecord", "PlanRecord", "SessionRecord", "database_url", "sqlite_url",
    "make_profile", "profile_hash", "migrate", "MIGRATIONS_DIR", "AuditEvent", "audit_dict",
    "User", "AuthToken", "AuditRow", "AssessmentRecord",
    # also imported by name elsewhere (the app, the migrations, the tests)
    "LIMIT_FIELDS", "BUSY_TIMEOUT_S", "Base", "Patient", "Plan", "PlaySession", "TraceChunk",
    "Assessment", "_alembic_config", "_make_engine",
]


class Store(PatientRepository, PlanRepository, SessionRepository, RunRepository,
            AssessmentRepository, TransferRepository, AuditRepository):
    """Patients, plans and sessions in one database (see the module docstring).

    Every method is one transaction and returns plain frozen records; the store is
    safe to share between threads.
    """
