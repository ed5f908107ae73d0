"""Response schemas of the accounts (``/api/auth/login``, ``/api/me*``, ``/api/users*``):
what :mod:`app.accounts` hands out (never a password hash, a token's secret only once)."""

from __future__ import annotations

from datetime import datetime
from typing import Literal

from pydantic import Field

from .schemas import Out
from .state import AuthMode

__all__ = ["UserOut", "LoginOut", "MeOut", "TokenOut", "NewTokenOut"]

RoleOut = Literal["therapist", "administrator"]


class UserOut(Out):
    id: int
    username: str
    role: RoleOut
    disabled: bool
    failed_logins: int = Field(description="wrong passwords in a row")
    locked_until: datetime | None
    created_at: datetime
    password_changed_at: datetime


class LoginOut(Out):
    user: UserOut
    expires_in_s: float = Field(description="the session cookie's lifetime, s")


class MeOut(Out):
    username: str
    role: RoleOut
    via: Literal["single-user", "shared-token", "session", "api-token"]
    user_id: int | None = Field(description="the account's id; null for the single user and "
                                "the shared token")
    auth: AuthMode = Field(description="the console's sign-in mode")


class TokenOut(Out):
    """An API token's record (never its secret)."""

    id: int
    user_id: int = Field(description="the account it belongs to")
    name: str
    created_at: datetime
    expires_at: datetime | None = Field(description="null: it does not expire")
    revoked_at: datetime | None = Field(description="null: not revoked")
    last_used_at: datetime | None = Field(description="null: never used")
    active: bool = Field(description="not revoked")


class NewTokenOut(TokenOut):
    token: str = Field(description="the secret, shown once: 'Authorization: Bearer <token>'")
