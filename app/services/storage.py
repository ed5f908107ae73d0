"""The app's store: opened (and migrated) from the settings, kept on ``AppState.store``,
its errors answered as 404 / 409 / 503."""

from __future__ import annotations

import logging
from typing import Any

from fastapi import FastAPI, Request
from sqlalchemy.exc import OperationalError

from ..api_errors import Conflict, NotFound, Unavailable
from ..state import app_state
from ..store import ConflictError, NotFoundError, Store

__all__ = ["install_store"]

log = logging.getLogger("rehab_console.store")


def install_store(app: FastAPI, settings: Any, *, url: str | None = None) -> Store:
    """Open (and migrate) the store named by ``settings`` (or ``url``), keep it on
    ``AppState.store`` and turn its errors into 404/409 (503 if the database is
    unreachable or stays locked).  Returns the store."""
    store = Store(url) if url else Store.from_settings(settings)
    app_state(app).store = store
    app.add_exception_handler(NotFoundError, _not_found)
    app.add_exception_handler(ConflictError, _conflict)
    app.add_exception_handler(OperationalError, _unavailable)
    return store


async def _not_found(request: Request, exc: NotFoundError):
    return NotFound(str(exc), field=exc.what, value=exc.id,
                    params={"what": exc.what, "id": exc.id}).response()


async def _conflict(request: Request, exc: ConflictError):
    return Conflict(str(exc), field=exc.field, value=exc.value, allowed=exc.allowed,
                    reason=exc.code, params=exc.params).response()


async def _unavailable(request: Request, exc: OperationalError):
    log.error("database unavailable on %s %s: %s", request.method, request.url.path, exc.orig)
    return Unavailable("the database is unavailable or busy; try again", field="database",
                       headers={"Retry-After": "1"}).response()
