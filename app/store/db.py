"""The database: its URL, the engine (SQLite pragmas and write transactions, PostgreSQL
pool), the alembic migrations run at start-up, and the transactions every repository uses."""

from __future__ import annotations

import contextlib
import logging
import os
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any, Self

from sqlalchemy import Engine, create_engine, event
from sqlalchemy.engine import URL, make_url
from sqlalchemy.orm import Session

from .errors import StoreError
from .values import _json_dumps

log = logging.getLogger("rehab_console.store")

DB_FILENAME = "rehab.sqlite3"
MIGRATIONS_DIR = Path(__file__).resolve().parent.parent / "migrations"
BUSY_TIMEOUT_S = 30.0
_PG_MIGRATION_LOCK = 0x7265686162  # "rehab": pg_advisory_xact_lock key


def sqlite_url(path: str | os.PathLike) -> str:
    return URL.create("sqlite+pysqlite", database=str(Path(path).resolve())).render_as_string()


def database_url(settings: Any) -> str:
    """The store's URL: ``settings.database_url``, else ``REHAB_CONSOLE_DATABASE_URL``,
    else the SQLite file ``rehab.sqlite3`` in ``settings.data_dir``."""
    url = getattr(settings, "database_url", None) or os.environ.get("REHAB_CONSOLE_DATABASE_URL")
    if url:
        return str(url)
    return sqlite_url(Path(settings.data_dir) / DB_FILENAME)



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




class Database:
    """One database and its transactions: every method of :class:`app.store.Store` is one
    :meth:`_reading` or :meth:`_writing` transaction (SQLite writers serialised in-process)."""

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
    def from_settings(cls, settings: Any) -> Self:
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

    # -- checks --------------------------------------------------------------------------
    def integrity_check(self) -> list[str]:
        """SQLite's ``PRAGMA integrity_check`` (``["ok"]`` when sound); ``["ok"]`` elsewhere."""
        if self.dialect != "sqlite":
            return ["ok"]
        with self._engine.connect() as c:
            return [r[0] for r in c.exec_driver_sql("PRAGMA integrity_check")]
