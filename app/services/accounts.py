"""The accounts of one console (:class:`app.accounts.Accounts` on the app's state) and how
their refusals answer: a missing sign-in is 401 with ``WWW-Authenticate: Bearer``, a
signed-in user without the right role 403 (what :mod:`app.routes.auth` and every route
needing a user rely on)."""

from __future__ import annotations

from fastapi import FastAPI, Request

from ..accounts import Accounts
from ..api_errors import Forbidden, Unauthorized
from ..audit import NotSignedIn, PermissionDenied
from ..state import app_state

__all__ = ["install_accounts"]


def install_accounts(app: FastAPI, settings) -> Accounts:
    """Put the console's accounts on its state and answer their refusals (401, 403)."""
    state = app_state(app)
    accounts = Accounts(state.store, session_ttl_s=settings.session_ttl_s)
    state.accounts = accounts
    app.add_exception_handler(PermissionDenied, _forbidden)
    app.add_exception_handler(NotSignedIn, _unauthorized)
    return accounts


async def _forbidden(request: Request, exc: PermissionDenied):
    return Forbidden(str(exc), field="user").response()


async def _unauthorized(request: Request, exc: NotSignedIn):
    return Unauthorized("not signed in: POST /api/auth/login or send "
                        "'Authorization: Bearer <token>'", field="user",
                        headers={"WWW-Authenticate": "Bearer"}).response()
