"""Accounts: argon2 password hashes (never the password, in the database or the log),
login sessions in HttpOnly SameSite cookies that expire, lockout after wrong passwords,
roles (a therapist cannot manage users), revocable per-user API tokens, the shared
token as the administrator ``token``, single-user mode on loopback, and the
``rehab-console users add`` command."""

from __future__ import annotations

import logging
import sqlite3
import subprocess
import sys
from datetime import UTC, datetime, timedelta
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from app.accounts import FREE_FAILURES, LOCK_BASE_S, Accounts, LoginRefused, lock_seconds
from app.main import create_app
from app.settings import Settings
from app.store import DB_FILENAME, Store, sqlite_url
from tests.conftest import ORTHOSIS_LEG, ROOT

ADMIN_PW = "admin-secret-Pw-1"
THERA_PW = "therapist-pw-22"
SHARED = "s" * 24


def _app(tmp_path: Path, **kw):
    """A console with accounts (an administrator and a therapist added before it starts)."""
    store = Store(sqlite_url(tmp_path / DB_FILENAME))
    acc = Accounts(store)
    if acc.count() == 0:
        acc.add_user("ada", ADMIN_PW, "administrator")
        acc.add_user("theo", THERA_PW, "therapist")
    store.close()
    settings = Settings(data_dir=tmp_path, enable_viewer=False, **kw)
    return create_app(settings)


@pytest.fixture
def console(tmp_path):
    app = _app(tmp_path)
    with TestClient(app, base_url="http://127.0.0.1:8000") as c:
        yield c
    app.state.store.close()


def _login(c, user="theo", pw=THERA_PW):
    return c.post("/api/auth/login", json={"username": user, "password": pw})


def _bearer(t):
    return {"Authorization": f"Bearer {t}"}


def test_passwords_are_stored_as_argon2_hashes_and_never_in_clear_or_in_the_log(tmp_path, caplog):
    caplog.set_level(logging.DEBUG)
    app = _app(tmp_path)
    with TestClient(app, base_url="http://127.0.0.1:8000") as c:
        assert _login(c).status_code == 200
        assert _login(c, pw="wrong-password-x").status_code == 401
        new = c.post("/api/users", json={"username": "nia", "password": "nia-password-9",
                                         "role": "therapist"},
                     cookies=_login(c, "ada", ADMIN_PW).cookies)
        assert new.status_code == 201, new.text
        assert "password" not in new.json() and "password_hash" not in new.json()
        users = c.get("/api/users").json()
        assert {u["username"] for u in users} == {"ada", "theo", "nia"}
        assert all("password_hash" not in u for u in users)
    app.state.store.close()
    db = sqlite3.connect(tmp_path / DB_FILENAME)
    rows = dict(db.execute("SELECT username, password_hash FROM users"))
    for name, pw in (("ada", ADMIN_PW), ("theo", THERA_PW), ("nia", "nia-password-9")):
        assert rows[name].startswith("$argon2id$") and pw not in rows[name]
    dump = "\n".join(db.iterdump())
    db.close()
    raw = b"".join(p.read_bytes() for p in tmp_path.glob(DB_FILENAME + "*"))
    for pw in (ADMIN_PW, THERA_PW, "nia-password-9", "wrong-password-x"):
        assert pw not in dump and pw.encode() not in raw
        assert pw not in caplog.text


def test_login_sets_an_httponly_samesite_cookie_that_expires_and_logout_ends_it(tmp_path):
    app = _app(tmp_path, session_ttl_s=120)
    with TestClient(app, base_url="http://127.0.0.1:8000") as c:
        r = _login(c)
        assert r.status_code == 200 and r.json()["user"]["role"] == "therapist"
        cookie = r.headers["set-cookie"].lower()
        assert "rehab_session=" in cookie and "httponly" in cookie and "samesite=strict" in cookie
        assert "max-age=120" in cookie and "path=/" in cookie
        me = c.get("/api/me")
        assert me.status_code == 200 and me.json()["username"] == "theo"
        assert me.json()["via"] == "session" and me.json()["auth"] == "accounts"
        secret = c.cookies["rehab_session"]
        # the session is over after its lifetime: resolved at a later time, it is refused
        acc = app.state.accounts
        assert acc.resolve(secret, "session") is not None
        later = datetime.now(UTC) + timedelta(seconds=121)
        assert acc.resolve(secret, "session", now=later) is None
        assert c.post("/api/auth/logout").status_code == 204
        c.cookies.clear()
        assert c.get("/api/me", cookies={"rehab_session": secret}).status_code == 401
        assert c.get("/api/patients", cookies={"rehab_session": secret}).status_code == 401
    app.state.store.close()


def test_an_expired_session_cookie_is_refused_by_the_server(tmp_path):
    app = _app(tmp_path, session_ttl_s=60)
    with TestClient(app, base_url="http://127.0.0.1:8000") as c:
        assert _login(c).status_code == 200
        secret = c.cookies["rehab_session"]
        c.cookies.clear()
        db = sqlite3.connect(tmp_path / DB_FILENAME)
        past = (datetime.now(UTC) - timedelta(seconds=1)).replace(tzinfo=None).isoformat(" ")
        db.execute("UPDATE auth_tokens SET expires_at = ? WHERE kind = 'session'", (past,))
        db.commit()
        db.close()
        assert c.get("/api/patients", cookies={"rehab_session": secret}).status_code == 401
        assert c.get("/", cookies={"rehab_session": secret}, follow_redirects=False).status_code == 303
    app.state.store.close()


def test_wrong_passwords_lock_the_user_with_a_growing_wait_and_the_right_one_is_refused_meanwhile(console):
    for i in range(1, FREE_FAILURES):
        r = _login(console, pw=f"wrong-{i}-xxxxx")
        assert r.status_code == 401 and "Retry-After" not in r.headers, r.text
    r = _login(console, pw="wrong-last-xxxx")
    assert r.status_code == 401 and int(r.headers["Retry-After"]) == LOCK_BASE_S
    # locked: even the right password is refused without being checked (429)
    r = _login(console)
    assert r.status_code == 429 and 0 < int(r.headers["Retry-After"]) <= LOCK_BASE_S, r.text
    assert "rehab_session" not in r.headers.get("set-cookie", "")
    assert lock_seconds(FREE_FAILURES + 1) == 2 * LOCK_BASE_S and lock_seconds(99) == 15 * 60
    # an administrator's new password unlocks
    admin = _bearer(_token(console, "ada", ADMIN_PW))
    theo = next(u for u in console.get("/api/users", headers=admin).json() if u["username"] == "theo")
    assert theo["failed_logins"] == FREE_FAILURES and theo["locked_until"] is not None
    assert console.patch(f"/api/users/{theo['id']}", json={"password": "a-new-password"},
                         headers=admin).status_code == 200
    assert _login(console, pw="a-new-password").status_code == 200


def test_the_lock_expires_and_a_success_resets_the_count(tmp_path):
    store = Store(sqlite_url(tmp_path / DB_FILENAME))
    acc = Accounts(store)
    acc.add_user("theo", THERA_PW)
    t0 = datetime.now(UTC)
    for _ in range(FREE_FAILURES):
        with pytest.raises(LoginRefused) as e:
            acc.login("theo", "nope-nope-nope", now=t0)
        assert e.value.status == 401
    with pytest.raises(LoginRefused) as e:
        acc.login("theo", THERA_PW, now=t0 + timedelta(seconds=LOCK_BASE_S - 1))
    assert e.value.status == 429
    acc.login("theo", THERA_PW, now=t0 + timedelta(seconds=LOCK_BASE_S + 1))
    assert acc.list_users()[0]["failed_logins"] == 0
    with pytest.raises(LoginRefused) as e:
        acc.login("nobody", THERA_PW)
    assert e.value.status == 401
    store.close()


def _token(c, user, pw, name="script"):
    cookies = _login(c, user, pw).cookies
    r = c.post("/api/me/tokens", json={"name": name}, cookies=cookies)
    assert r.status_code == 201, r.text
    c.cookies.clear()
    return r.json()["token"]


def test_a_therapist_cannot_manage_users(console):
    t = _bearer(_token(console, "theo", THERA_PW))
    assert console.get("/api/me", headers=t).json()["role"] == "therapist"
    for method, path, body in (("GET", "/api/users", None),
                               ("POST", "/api/users", {"username": "eve", "password": "eve-password-1",
                                                       "role": "administrator"}),
                               ("PATCH", "/api/users/1", {"role": "therapist"}),
                               ("PATCH", "/api/users/2", {"role": "administrator"}),
                               ("GET", "/api/users/1/tokens", None),
                               ("DELETE", "/api/users/1/tokens/1", None)):
        r = console.request(method, path, json=body, headers=t)
        assert r.status_code == 403, (method, path, r.text)
    admin = _bearer(_token(console, "ada", ADMIN_PW))
    names = {u["username"]: u for u in console.get("/api/users", headers=admin).json()}
    assert set(names) == {"ada", "theo"} and names["theo"]["role"] == "therapist"
    # but a therapist does clinical work
    r = console.post("/api/patients", json={"code": "AC-1", "leg": ORTHOSIS_LEG}, headers=t)
    assert r.status_code == 201, r.text


def test_revoked_tokens_are_refused_and_a_disabled_user_loses_every_credential(console):
    tok = _token(console, "theo", THERA_PW)
    t = _bearer(tok)
    assert console.get("/api/patients", headers=t).status_code == 200
    mine = console.get("/api/me/tokens", headers=t).json()
    assert len(mine) == 1 and mine[0]["active"] and "token" not in mine[0]
    assert console.delete(f"/api/me/tokens/{mine[0]['id']}", headers=t).status_code == 200
    for path in ("/api/patients", "/api/me"):
        assert console.get(path, headers=t).status_code == 401
    assert console.post("/api/workspace", json={"leg": ORTHOSIS_LEG}, headers=t).status_code == 401
    # an administrator revokes someone else's token; disabling a user ends all of theirs
    tok2 = _bearer(_token(console, "theo", THERA_PW, "second"))
    admin = _bearer(_token(console, "ada", ADMIN_PW))
    assert console.get("/api/me", headers=tok2).status_code == 200
    theo = next(u for u in console.get("/api/users", headers=admin).json() if u["username"] == "theo")
    cookies = _login(console).cookies
    console.cookies.clear()
    r = console.patch(f"/api/users/{theo['id']}", json={"disabled": True}, headers=admin)
    assert r.status_code == 200
    assert console.get("/api/me", headers=tok2).status_code == 401
    assert console.get("/api/me", cookies=cookies).status_code == 401
    assert _login(console).status_code == 401  # the same answer as a wrong password
    # someone else's token id is not the user's to revoke
    other = console.get(f"/api/users/{theo['id']}/tokens", headers=admin).json()
    assert console.delete(f"/api/me/tokens/{other[0]['id']}", headers=admin).status_code == 404


def test_without_a_credential_changes_and_patient_data_are_refused_and_pages_go_to_login(console):
    assert console.post("/api/workspace", json={"leg": ORTHOSIS_LEG}).status_code == 401
    for path in ("/api/patients", "/api/sessions", "/api/audit", "/api/me", "/api/users"):
        assert console.get(path).status_code == 401, path
    r = console.get("/", follow_redirects=False)
    assert r.status_code == 303 and r.headers["location"] == "/login"
    assert console.get("/login").status_code == 200
    assert console.get("/api/health").status_code == 200
    _login(console)
    assert console.get("/", follow_redirects=False).status_code == 200


def test_a_login_from_another_site_is_refused_and_samesite_keeps_the_cookie_home(console):
    """CSRF: the session cookie is SameSite=Strict (a browser does not send it from another
    site), and every change a browser sends from another origin is refused anyway."""
    r = _login(console)
    assert "samesite=strict" in r.headers["set-cookie"].lower()
    for headers in ({"Origin": "https://evil.example"}, {"Sec-Fetch-Site": "cross-site"},
                    {"Origin": "null"}):
        r = console.post("/api/patients", json={"code": "X-1", "leg": ORTHOSIS_LEG}, headers=headers)
        assert r.status_code == 403, r.text
        r = console.post("/api/auth/login", json={"username": "theo", "password": THERA_PW},
                         headers=headers)
        assert r.status_code == 403
    ok = console.post("/api/patients", json={"code": "X-1", "leg": ORTHOSIS_LEG},
                      headers={"Origin": "http://127.0.0.1:8000", "Sec-Fetch-Site": "same-origin"})
    assert ok.status_code == 201, ok.text


def test_the_shared_token_works_as_the_administrator_token(tmp_path):
    app = _app(tmp_path, host="0.0.0.0", token=SHARED)
    with TestClient(app, base_url="http://127.0.0.1:8000") as c:
        me = c.get("/api/me", headers=_bearer(SHARED)).json()
        assert me == {"username": "token", "role": "administrator", "via": "shared-token",
                      "user_id": None, "auth": "accounts"}
        assert c.get("/api/users", headers=_bearer(SHARED)).status_code == 200
        assert c.get("/api/users", headers=_bearer("x" * 24)).status_code == 401
        # and accounts sign in beside it
        assert c.get("/api/patients", cookies=_login(c).cookies).status_code == 200
    app.state.store.close()


def test_on_loopback_without_accounts_the_console_is_single_user_and_password_free(tmp_path):
    app = create_app(Settings(data_dir=tmp_path, enable_viewer=False))
    with TestClient(app, base_url="http://127.0.0.1:8000") as c:
        assert app.state.auth_mode == "single-user"
        me = c.get("/api/me").json()
        assert me["username"] == "local" and me["via"] == "single-user"
        assert c.post("/api/patients", json={"code": "SU-1", "leg": ORTHOSIS_LEG}).status_code == 201
        assert c.get("/", follow_redirects=False).status_code == 200
    app.state.store.close()
    # with auth="accounts" the same loopback console asks for a sign-in
    app = create_app(Settings(data_dir=tmp_path, enable_viewer=False, auth="accounts"))
    with TestClient(app, base_url="http://127.0.0.1:8000") as c:
        assert c.get("/api/patients").status_code == 401
    app.state.store.close()


def test_single_user_mode_refuses_to_start_off_loopback():
    with pytest.raises(SystemExit, match="single-user mode is for loopback only"):
        Settings(host="0.0.0.0", auth="single-user", token=SHARED).check_safe()
    Settings(host="0.0.0.0").check_safe(users=1)  # accounts, no token: starts
    with pytest.raises(SystemExit, match="needs an access token"):
        Settings(host="0.0.0.0").check_safe(users=0)


def _cli(*args, stdin: str):
    return subprocess.run([sys.executable, "-m", "app", *args], input=stdin, capture_output=True,
                          text=True, cwd=ROOT, timeout=120)


def test_users_add_takes_the_password_from_stdin_and_has_no_default(tmp_path):
    r = _cli("users", "add", "ada", "--admin", "--data-dir", str(tmp_path), stdin="a-long-password\n")
    assert r.returncode == 0, r.stderr
    assert "a-long-password" not in r.stdout + r.stderr
    r = _cli("users", "add", "bob", "--data-dir", str(tmp_path), stdin="\n")  # no password: refused
    assert r.returncode != 0 and "password" in r.stderr
    r = _cli("users", "add", "ada", "--data-dir", str(tmp_path), stdin="another-password\n")
    assert r.returncode != 0 and "taken" in r.stderr
    r = _cli("users", "list", "--data-dir", str(tmp_path), stdin="")
    assert r.stdout.split() == ["ada", "administrator"]
    store = Store(sqlite_url(tmp_path / DB_FILENAME))
    acc = Accounts(store)
    secret, user = acc.login("ada", "a-long-password")
    assert user["role"] == "administrator"
    with pytest.raises(LoginRefused):
        acc.login("bob", "")
    assert [a["action"] for a in store.list_audit()] == ["user.create"]
    store.close()
