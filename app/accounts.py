"""Therapist and administrator accounts: passwords (argon2 through ``pwdlib``), the pages'
login sessions, per-user API tokens, and the slow-down after failed logins.

Secrets are never stored: a password as its argon2id hash, a session or API token as the
sha256 of a random 256-bit value (a fast hash is enough for a random secret; the value
itself is handed out once).  Who makes a request is a :class:`Principal`:

- ``single-user``: a console on loopback with no accounts and no token (password-free,
  said so at start): every request is the local user ``local``, an administrator;
- ``shared-token``: the console's ``REHAB_CONSOLE_TOKEN`` (remote mode before accounts):
  the user ``token``, an administrator;
- ``session``: a page signed in with ``POST /api/auth/login`` (cookie :data:`SESSION_COOKIE`);
- ``api-token``: ``Authorization: Bearer rc_...``, a user's revocable token.

Failed logins: after :data:`FREE_FAILURES` wrong passwords in a row a user is locked for
``LOCK_BASE_S * 2**(n - FREE_FAILURES)`` seconds (at most :data:`LOCK_MAX_S`); a login
while locked is refused with 429 and ``Retry-After`` without the password being checked;
a success resets the count.
"""

from __future__ import annotations

import functools
import hashlib
import re
import secrets
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from typing import Any

from pwdlib import PasswordHash
from pwdlib.hashers.argon2 import Argon2Hasher
from sqlalchemy import func, select, update
from sqlalchemy.exc import IntegrityError

from .store import AuthToken, ConflictError, NotFoundError, Store, User

__all__ = ["Principal", "ROLES", "SESSION_COOKIE", "API_TOKEN_PREFIX", "Accounts", "LoginRefused",
           "USERNAME_PATTERN", "MIN_PASSWORD_LENGTH", "FREE_FAILURES", "LOCK_BASE_S", "LOCK_MAX_S",
           "SINGLE_USER", "SHARED_TOKEN_USER"]

ROLES = ("therapist", "administrator")
SESSION_COOKIE = "rehab_session"
API_TOKEN_PREFIX = "rc_"
USERNAME_PATTERN = r"^[a-z0-9][a-z0-9_.-]{0,63}$"
MIN_PASSWORD_LENGTH = 10
MAX_PASSWORD_LENGTH = 1024
FREE_FAILURES = 5
LOCK_BASE_S = 30.0
LOCK_MAX_S = 15 * 60.0

_HASHER = PasswordHash((Argon2Hasher(),))


@functools.cache
def _dummy_hash() -> str:
    """Verified against when the user does not exist, so that an unknown name costs as
    long as a known one (made on first use: an argon2 hash costs 0.3-2 s of start-up)."""
    return _HASHER.hash(secrets.token_urlsafe(16))


@dataclass(frozen=True)
class Principal:
    """Who makes a request: ``user`` (name), ``role``, ``via`` (single-user, shared-token,
    session, api-token), the ``user_id`` and ``token_id`` of an account's credential."""

    user: str
    role: str
    via: str
    user_id: int | None = None
    token_id: int | None = None

    @property
    def admin(self) -> bool:
        return self.role == "administrator"

    def to_dict(self) -> dict[str, Any]:
        return {"username": self.user, "role": self.role, "via": self.via,
                "user_id": self.user_id}


SINGLE_USER = Principal("local", "administrator", "single-user")
SHARED_TOKEN_USER = Principal("token", "administrator", "shared-token")


class LoginRefused(Exception):
    """A login that does not sign in: ``status`` 401 (wrong name or password, disabled)
    or 429 (locked: ``retry_after_s``)."""

    def __init__(self, status: int, message: str, retry_after_s: float | None = None):
        self.status = status
        self.retry_after_s = retry_after_s
        super().__init__(message)


def _now() -> datetime:
    return datetime.now(UTC)


def _sha(secret: str) -> str:
    return hashlib.sha256(secret.encode()).hexdigest()


def check_username(name: str) -> str:
    if not isinstance(name, str) or not re.fullmatch(USERNAME_PATTERN, name):
        raise ValueError(f"username {name!r}: allowed: 1-64 of a-z, 0-9, '_', '.', '-', "
                         "starting with a letter or digit")
    return name


def check_password(password: str) -> str:
    if not isinstance(password, str) or not MIN_PASSWORD_LENGTH <= len(password) <= MAX_PASSWORD_LENGTH:
        raise ValueError(f"password: allowed: {MIN_PASSWORD_LENGTH} to {MAX_PASSWORD_LENGTH} "
                         "characters")
    return password


def lock_seconds(failures: int) -> float:
    """How long a user with ``failures`` wrong passwords in a row is locked (0 for the
    first :data:`FREE_FAILURES`)."""
    if failures < FREE_FAILURES:
        return 0.0
    return min(LOCK_MAX_S, LOCK_BASE_S * 2.0 ** (failures - FREE_FAILURES))


class Accounts:
    """Users, sessions and tokens in the store's database (every method one transaction)."""

    def __init__(self, store: Store, *, session_ttl_s: float = 8 * 3600.0):
        self.store = store
        self.session_ttl_s = float(session_ttl_s)

    # -- users ---------------------------------------------------------------------------
    def count(self) -> int:
        with self.store._reading() as s:
            return int(s.scalar(select(func.count()).select_from(User)) or 0)

    def add_user(self, username: str, password: str, role: str = "therapist") -> dict[str, Any]:
        check_username(username)
        check_password(password)
        if role not in ROLES:
            raise ValueError(f"role {role!r}: allowed: {', '.join(ROLES)}")
        now = _now()
        try:
            with self.store._writing() as s:
                if s.scalar(select(User.id).where(User.username == username)) is not None:
                    raise _taken(username)
                u = User(username=username, role=role, password_hash=_HASHER.hash(password),
                         disabled=False, failed_logins=0, locked_until=None, created_at=now,
                         password_changed_at=now)
                s.add(u)
                s.flush()
                return _user_dict(u)
        except IntegrityError:
            raise _taken(username) from None

    def list_users(self) -> list[dict[str, Any]]:
        with self.store._reading() as s:
            return [_user_dict(u) for u in s.scalars(select(User).order_by(User.id))]

    def get_user(self, user_id: int) -> dict[str, Any]:
        with self.store._reading() as s:
            return _user_dict(self._user(s, user_id))

    def update_user(self, user_id: int, *, role: str | None = None, disabled: bool | None = None,
                    password: str | None = None) -> dict[str, Any]:
        """Change a role, disable/enable (disabling revokes the user's sessions and
        tokens), or set a new password (which also unlocks and ends the sessions)."""
        if role is not None and role not in ROLES:
            raise ValueError(f"role {role!r}: allowed: {', '.join(ROLES)}")
        if password is not None:
            check_password(password)
        with self.store._writing() as s:
            u = self._user(s, user_id)
            if role is not None:
                u.role = role
            if disabled is not None:
                u.disabled = bool(disabled)
            if password is not None:
                u.password_hash = _HASHER.hash(password)
                u.password_changed_at = _now()
                u.failed_logins, u.locked_until = 0, None
            if disabled or password is not None:
                s.execute(update(AuthToken).where(AuthToken.user_id == u.id,
                                                  AuthToken.revoked_at.is_(None))
                          .values(revoked_at=_now()))
            s.flush()
            return _user_dict(u)

    # -- login ---------------------------------------------------------------------------
    def login(self, username: str, password: str, *, now: datetime | None = None) -> tuple[str, dict]:
        """Check a password; a new session's secret and the user.  Raises LoginRefused."""
        now = now or _now()
        refusal: LoginRefused | None = None
        with self.store._writing() as s:   # a refusal is raised after the commit (the count)
            u = s.scalar(select(User).where(User.username == username))
            if u is None:
                _HASHER.verify(password, _dummy_hash())
                refusal = LoginRefused(401, "wrong username or password")
            elif u.locked_until is not None and u.locked_until > now:
                wait = (u.locked_until - now).total_seconds()
                refusal = LoginRefused(429, f"too many wrong passwords: try again in {wait:.0f} s",
                                       retry_after_s=wait)
            elif not _HASHER.verify(password, u.password_hash):
                u.failed_logins += 1
                lock = lock_seconds(u.failed_logins)
                u.locked_until = now + timedelta(seconds=lock) if lock else None
                refusal = _Failed(u.failed_logins, lock)
            elif u.disabled:  # the same answer as a wrong password, and nothing counted
                refusal = LoginRefused(401, "wrong username or password")
            else:
                u.failed_logins, u.locked_until = 0, None
                secret = secrets.token_urlsafe(32)
                s.add(AuthToken(user_id=u.id, kind="session", name="login", token_hash=_sha(secret),
                                created_at=now,
                                expires_at=now + timedelta(seconds=self.session_ttl_s),
                                revoked_at=None, last_used_at=now))
                s.flush()
                user = _user_dict(u)
        if refusal is not None:
            raise refusal
        return secret, user

    def logout(self, secret: str) -> bool:
        with self.store._writing() as s:
            n = s.execute(update(AuthToken).where(AuthToken.token_hash == _sha(secret),
                                                  AuthToken.kind == "session",
                                                  AuthToken.revoked_at.is_(None))
                          .values(revoked_at=_now())).rowcount
            return bool(n)

    # -- tokens --------------------------------------------------------------------------
    def create_token(self, user_id: int, name: str, *, expires_days: float | None = None
                     ) -> tuple[str, dict[str, Any]]:
        """A new API token for the user: the secret (shown once) and its record."""
        now = _now()
        secret = API_TOKEN_PREFIX + secrets.token_urlsafe(32)
        with self.store._writing() as s:
            self._user(s, user_id)
            t = AuthToken(user_id=user_id, kind="api", name=name[:100], token_hash=_sha(secret),
                          created_at=now, revoked_at=None, last_used_at=None,
                          expires_at=None if expires_days is None else now + timedelta(days=expires_days))
            s.add(t)
            s.flush()
            return secret, _token_dict(t)

    def list_tokens(self, user_id: int) -> list[dict[str, Any]]:
        with self.store._reading() as s:
            q = (select(AuthToken).where(AuthToken.user_id == user_id, AuthToken.kind == "api")
                 .order_by(AuthToken.id))
            return [_token_dict(t) for t in s.scalars(q)]

    def revoke_token(self, token_id: int, *, user_id: int | None = None) -> dict[str, Any]:
        """Revoke an API token (``user_id``: only if it is that user's)."""
        with self.store._writing() as s:
            t = s.get(AuthToken, token_id)
            if t is None or t.kind != "api" or (user_id is not None and t.user_id != user_id):
                raise NotFoundError("token", token_id)
            if t.revoked_at is None:
                t.revoked_at = _now()
            s.flush()
            return _token_dict(t)

    # -- who is it -----------------------------------------------------------------------
    def resolve(self, secret: str, kind: str, *, now: datetime | None = None) -> Principal | None:
        """The principal of a session cookie (``kind`` "session") or an API token ("api"),
        or None if unknown, expired, revoked or its user disabled."""
        now = now or _now()
        # a read: every request with a cookie or token comes here, and a page asks for
        # many things at once; the store's write lock (one SQLite writer) is taken only to
        # note when the credential was last used, at most once a minute
        with self.store._reading() as s:
            row = s.execute(select(AuthToken, User).join(User, User.id == AuthToken.user_id)
                            .where(AuthToken.token_hash == _sha(secret), AuthToken.kind == kind)
                            ).first()
            if row is None:
                return None
            t, u = row
            if t.revoked_at is not None or u.disabled or (t.expires_at is not None and t.expires_at <= now):
                return None
            stale = t.last_used_at is None or (now - t.last_used_at).total_seconds() > 60
            principal = Principal(u.username, u.role, "session" if kind == "session" else "api-token",
                                  user_id=u.id, token_id=t.id)
        if stale:
            with self.store._writing() as s:
                s.execute(update(AuthToken).where(AuthToken.id == principal.token_id)
                          .values(last_used_at=now))
        return principal

    @staticmethod
    def _user(s, user_id: int) -> User:
        u = s.get(User, user_id)
        if u is None:
            raise NotFoundError("user", user_id)
        return u


class _Failed(LoginRefused):
    def __init__(self, failures: int, lock_s: float):
        msg = "wrong username or password"
        if lock_s:
            msg += f" ({failures} in a row: locked for {lock_s:.0f} s)"
        super().__init__(401, msg, retry_after_s=lock_s or None)
        self.failures = failures


def _taken(username: str) -> ConflictError:
    return ConflictError("username", username, "a name no other user has",
                         f"username = {username!r} is taken", code="exists")


def _user_dict(u: User) -> dict[str, Any]:
    return {"id": u.id, "username": u.username, "role": u.role, "disabled": u.disabled,
            "failed_logins": u.failed_logins,
            "locked_until": None if u.locked_until is None else u.locked_until.isoformat(),
            "created_at": u.created_at.isoformat(),
            "password_changed_at": u.password_changed_at.isoformat()}


def _token_dict(t: AuthToken) -> dict[str, Any]:
    return {"id": t.id, "user_id": t.user_id, "name": t.name, "created_at": t.created_at.isoformat(),
            "expires_at": None if t.expires_at is None else t.expires_at.isoformat(),
            "revoked_at": None if t.revoked_at is None else t.revoked_at.isoformat(),
            "last_used_at": None if t.last_used_at is None else t.last_used_at.isoformat(),
            "active": t.revoked_at is None}
