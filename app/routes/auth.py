"""Accounts over REST: the pages' login (``POST /api/auth/login``, ``/logout``), who is
signed in (``GET /api/me``), a user's own API tokens (``/api/me/tokens``), the users
(``/api/users``, administrators only) and the audit trail (``GET /api/audit``,
``/api/audit.csv``, ``GET /api/patients/{id}/audit``).  See :mod:`app.accounts`."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, Path, Query, Request, Response
from pydantic import Field

from ..accounts import (
    MAX_PASSWORD_LENGTH,
    MIN_PASSWORD_LENGTH,
    SESSION_COOKIE,
    USERNAME_PATTERN,
    Accounts,
    LoginRefused,
)
from ..api_errors import ApiError
from ..audit import AdminUser, CurrentUser, audit_event
from ..deps import StoreDep, state_of
from ..params import PatientId
from ..responses import FastJSON
from ..schemas import In
from ..schemas_accounts import LoginOut, MeOut, NewTokenOut, TokenOut, UserOut
from ..store import ConflictError, NotFoundError
from ..store_schemas import MAX_ID, AuditRecordOut, ConflictOut, NotFoundOut

__all__ = ["router", "accounts_of"]

router = APIRouter(tags=["accounts"])

_NOT_AN_ACCOUNT = {409: {"model": ConflictOut, "description": "the signed-in user is not an "
                                                              "account (single user, shared token)"}}
_NO_TOKEN = {404: {"model": NotFoundOut, "description": "no such token (of this user)"}}
_NO_USER = {404: {"model": NotFoundOut, "description": "no such user"}}
_TAKEN = {409: {"model": ConflictOut, "description": "another user has this username"}}

Id = Annotated[int, Path(ge=1, le=MAX_ID)]
Username = Annotated[str, Field(min_length=1, max_length=64, pattern=USERNAME_PATTERN)]
Password = Annotated[str, Field(min_length=1, max_length=MAX_PASSWORD_LENGTH)]
NewPassword = Annotated[str, Field(min_length=MIN_PASSWORD_LENGTH, max_length=MAX_PASSWORD_LENGTH)]
TokenName = Annotated[str, Field(min_length=1, max_length=100, pattern=r"^[^\x00-\x1f\x7f]*$")]
Role = Literal["therapist", "administrator"]


class LoginIn(In):
    username: Annotated[str, Field(min_length=1, max_length=64)]
    password: Password


class UserIn(In):
    username: Username
    password: NewPassword
    role: Role = "therapist"


class UserUpdateIn(In):
    role: Role | None = None
    disabled: bool | None = None
    password: NewPassword | None = None


class TokenIn(In):
    name: TokenName
    expires_days: float | None = Field(None, gt=0, le=3650)


def accounts_of(request: Request) -> Accounts:
    return state_of(request).accounts


# -- login -------------------------------------------------------------------------------

@router.post("/api/auth/login", response_model=LoginOut, operation_id="login",
             responses={401: {"description": "wrong username or password"},
                        429: {"description": "locked after too many wrong passwords"}})
def login(req: LoginIn, request: Request, store: StoreDep):
    """Sign a page in: sets the session cookie (HttpOnly, SameSite=Strict, Secure over
    HTTPS; it expires after ``session_ttl_s``).  Wrong passwords lock the user for a while
    after a few (429 with Retry-After)."""
    accounts = accounts_of(request)
    try:
        secret, user = accounts.login(req.username, req.password)
    except LoginRefused as e:
        store.record_audit(audit_event(request, user=req.username[:64]), "auth.login-refused",
                           f"user/{req.username[:64]}", detail={"status": e.status})
        headers = {"Retry-After": str(max(1, round(e.retry_after_s)))} if e.retry_after_s else {}
        raise ApiError(str(e), field="username", value=req.username[:64], status=e.status,
                       shape="text", headers=headers,
                       reason="locked" if e.status == 429 else "unauthorized",
                       params={"retry_after_s": e.retry_after_s} if e.retry_after_s else {}) from None
    store.record_audit(audit_event(request, user=user["username"]), "auth.login",
                       f"user/{user['id']}")
    resp = FastJSON({"user": user, "expires_in_s": accounts.session_ttl_s})
    resp.set_cookie(SESSION_COOKIE, secret, max_age=int(accounts.session_ttl_s), httponly=True,
                    samesite="strict", path="/", secure=request.url.scheme == "https")
    return resp


@router.post("/api/auth/logout", status_code=204, response_class=Response, operation_id="logout")
def logout(request: Request, store: StoreDep):
    """End this page's session (the cookie is cleared and the session revoked)."""
    from ..security import cookie_value

    secret = cookie_value(request.headers.get("cookie", ""), SESSION_COOKIE)
    if secret and accounts_of(request).logout(secret):
        store.record_audit(audit_event(request), "auth.logout", None)
    resp = Response(status_code=204)
    resp.delete_cookie(SESSION_COOKIE, path="/", httponly=True, samesite="strict")
    return resp


@router.get("/api/me", response_model=MeOut, operation_id="read_me")
def read_me(who: CurrentUser, request: Request):
    """Who is signed in: ``username``, ``role``, ``via`` (single-user, shared-token,
    session, api-token) and the console's ``auth`` mode."""
    return FastJSON(who.to_dict() | {"auth": state_of(request).auth_mode})


# -- a user's own API tokens -------------------------------------------------------------

def _own(who) -> int:
    """The account id of the signed-in user (409 for the single user and the shared token:
    API tokens belong to accounts)."""
    if who.user_id is None:
        raise ConflictError("user", who.user, "an account (rehab-console users add)",
                            f"{who.user} ({who.via}) is not an account: API tokens belong to accounts")
    return who.user_id


@router.post("/api/me/tokens", status_code=201, response_model=NewTokenOut, operation_id="create_token",
             responses=_NOT_AN_ACCOUNT)
def create_token(req: TokenIn, who: CurrentUser, request: Request, store: StoreDep):
    """A new API token for the signed-in user (``token`` is shown once; send it as
    ``Authorization: Bearer <token>``)."""
    secret, rec = accounts_of(request).create_token(_own(who), req.name, expires_days=req.expires_days)
    store.record_audit(audit_event(request), "token.create", f"token/{rec['id']}",
                       detail={"name": req.name, "for": who.user})
    return FastJSON(rec | {"token": secret}, status_code=201)


@router.get("/api/me/tokens", response_model=list[TokenOut], operation_id="list_tokens")
def list_tokens(who: CurrentUser, request: Request):
    """The signed-in user's API tokens (never their secrets)."""
    if who.user_id is None:
        return FastJSON([])
    return FastJSON(accounts_of(request).list_tokens(who.user_id))


@router.delete("/api/me/tokens/{token_id}", response_model=TokenOut, operation_id="revoke_token",
                responses=_NO_TOKEN)
def revoke_token(token_id: Id, who: CurrentUser, request: Request, store: StoreDep):
    """Revoke one of the user's tokens (it is refused from then on)."""
    if who.user_id is None:
        raise NotFoundError("token", token_id)
    rec = accounts_of(request).revoke_token(token_id, user_id=who.user_id)
    store.record_audit(audit_event(request), "token.revoke", f"token/{token_id}")
    return FastJSON(rec)


# -- users (administrators) --------------------------------------------------------------

@router.get("/api/users", response_model=list[UserOut], operation_id="list_users")
def list_users(admin: AdminUser, request: Request):
    return FastJSON(accounts_of(request).list_users())


@router.post("/api/users", status_code=201, response_model=UserOut, operation_id="create_user",
             responses=_TAKEN)
def create_user(req: UserIn, admin: AdminUser, request: Request, store: StoreDep):
    try:
        user = accounts_of(request).add_user(req.username, req.password, req.role)
    except ValueError as e:
        from robot.errors import InputError

        raise InputError("password", None, f"{MIN_PASSWORD_LENGTH}+ characters", str(e)) from None
    store.record_audit(audit_event(request), "user.create", f"user/{user['id']}",
                       detail={"username": user["username"], "role": user["role"]})
    return FastJSON(user, status_code=201)


@router.patch("/api/users/{user_id}", response_model=UserOut, operation_id="update_user",
              responses=_NO_USER)
def update_user(user_id: Id, req: UserUpdateIn, admin: AdminUser, request: Request,
                store: StoreDep):
    """Change a user's role, disable them (their sessions and tokens end), or set a new
    password (unlocks them)."""
    user = accounts_of(request).update_user(user_id, role=req.role, disabled=req.disabled,
                                            password=req.password)
    store.record_audit(audit_event(request), "user.update", f"user/{user_id}",
                       detail={"role": req.role, "disabled": req.disabled,
                               "password_changed": req.password is not None})
    return FastJSON(user)


@router.get("/api/users/{user_id}/tokens", response_model=list[TokenOut], operation_id="list_user_tokens",
            responses=_NO_USER)
def list_user_tokens(user_id: Id, admin: AdminUser, request: Request):
    accounts_of(request).get_user(user_id)
    return FastJSON(accounts_of(request).list_tokens(user_id))


@router.delete("/api/users/{user_id}/tokens/{token_id}", response_model=TokenOut,
                operation_id="revoke_user_token",
                responses={404: {"model": NotFoundOut, "description": "no such user or token"}})
def revoke_user_token(user_id: Id, token_id: Id, admin: AdminUser, request: Request,
                      store: StoreDep):
    rec = accounts_of(request).revoke_token(token_id, user_id=user_id)
    store.record_audit(audit_event(request), "token.revoke", f"token/{token_id}",
                       detail={"of": f"user/{user_id}"})
    return FastJSON(rec)


# -- the audit trail (read only: there is no route that changes it) ------------------------

Limit = Annotated[int, Query(ge=1, le=100_000)]
Offset = Annotated[int, Query(ge=0, le=MAX_ID)]


@router.get("/api/audit", response_model=list[AuditRecordOut], operation_id="list_audit")
def list_audit(store: StoreDep, who: CurrentUser,
               patient_id: Annotated[int | None, Query(ge=1, le=MAX_ID)] = None,
               limit: Limit = 10_000, offset: Offset = 0):
    """Append-only records ``{at, user, role, client, action, target, patient_id, reason,
    detail}``, oldest first; ``patient_id`` keeps one patient's."""
    return FastJSON(store.list_audit(patient_id=patient_id, limit=limit, offset=offset))


@router.get("/api/audit.csv", response_class=Response, operation_id="audit_csv")
def audit_csv(store: StoreDep, who: CurrentUser,
              patient_id: Annotated[int | None, Query(ge=1, le=MAX_ID)] = None):
    """The audit trail as CSV (one row per record, ``detail`` as JSON)."""
    name = "audit.csv" if patient_id is None else f"audit-patient-{patient_id}.csv"
    return Response(store.audit_csv(patient_id=patient_id), media_type="text/csv; charset=utf-8",
                    headers={"Content-Disposition": f'attachment; filename="{name}"'})


@router.get("/api/patients/{patient_id}/audit", response_model=list[AuditRecordOut],
            operation_id="patient_audit")
def patient_audit(patient_id: PatientId, store: StoreDep, who: CurrentUser,
                  limit: Limit = 10_000, offset: Offset = 0):
    """The patient's audit trail (also after the patient was deleted)."""
    return FastJSON(store.list_audit(patient_id=patient_id, limit=limit, offset=offset))
