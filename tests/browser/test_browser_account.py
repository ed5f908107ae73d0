"""Who is signed in, on every page (issue 16, item 1): with accounts, the header names the
user and their role and has Sign out, which ends the session and comes back to the
sign-in page; in single-user mode the header says nobody signs in.  In a real browser."""

from __future__ import annotations

import httpx
import pytest

from app.accounts import Accounts
from app.main import create_app
from app.settings import Settings
from app.store import DB_FILENAME, Store, sqlite_url
from tests.conftest import serve_in_thread

pytestmark = [pytest.mark.browser, pytest.mark.xdist_group("browser")]
T = 60_000
PW = "therapist-pw-22"


@pytest.fixture(scope="module")
def accounts_server(tmp_path_factory):
    data = tmp_path_factory.mktemp("accounts-page")
    store = Store(sqlite_url(data / DB_FILENAME))
    accounts = Accounts(store)
    for name in ("theo", "lock-en", "lock-zh"):
        accounts.add_user(name, PW, "therapist")
    store.close()
    app = create_app(Settings(data_dir=data, enable_viewer=False, auth="accounts"))
    with serve_in_thread(app) as base:
        yield base
    app.state.store.close()


@pytest.mark.parametrize("path", ["/", "/static/mechanism.html", "/static/ankle.html"])
def test_a_signed_in_therapist_sees_their_name_on_each_page_and_sign_out_ends_the_session(
        browser, accounts_server, path, artifacts):
    ctx = browser.new_context(viewport={"width": 1024, "height": 768})
    pg = ctx.new_page()
    try:
        pg.goto(accounts_server + "/login?next=" + path)
        pg.fill("#login-user", "theo")
        pg.fill("#login-pass", PW)
        pg.click("#login-submit")
        pg.wait_for_url(accounts_server + path, timeout=T)
        pg.wait_for_selector("#account-name", timeout=T)
        assert pg.inner_text("#account-name") == "Signed in: theo (therapist)"
        assert pg.is_visible("#account-logout")
        if path == "/":  # the console works signed in: its workspace is drawn
            pg.wait_for_selector("#arc-S1", timeout=T)
            pg.screenshot(path=str(artifacts / "account-signed-in-1024x768.png"))
        cookies = {c["name"]: c["value"] for c in ctx.cookies()}
        assert httpx.get(accounts_server + "/api/me", cookies=cookies, timeout=30).status_code == 200
        pg.click("#account-logout")
        pg.wait_for_url("**/login?next=*", timeout=T)
        assert pg.is_visible("#login-form")
        # the session the page had is over on the server, not only forgotten by the page
        assert httpx.get(accounts_server + "/api/me", cookies=cookies, timeout=30).status_code == 401
    finally:
        ctx.close()


def test_in_single_user_mode_the_header_says_nobody_signs_in(browser, live_server):
    ctx = browser.new_context(viewport={"width": 1440, "height": 900})
    pg = ctx.new_page()
    try:
        pg.route("**/viewer/**", lambda route: route.fulfill(status=503, body="off"))
        pg.goto(live_server + "/")
        pg.wait_for_selector("#account", timeout=T)
        assert pg.inner_text("#account") == "Single user (no sign-in)"
        assert pg.locator("#account-logout").count() == 0
    finally:
        ctx.close()



@pytest.mark.parametrize(("lang", "wrong", "locked"), [
    ("en", "The username or the password is wrong.", "Too many wrong passwords: try again in "),
    ("zh", "用户名或密码错误", "密码错误次数过多：请在 ")])
def test_a_refused_sign_in_is_said_from_the_catalogue_in_the_pages_language(
        browser, accounts_server, lang, wrong, locked):
    """A wrong password says so; a locked user (429) is told how long to wait, from the
    answer's reason (locked, retry_after_s), not in the server's English."""
    from app.accounts import FREE_FAILURES

    user = f"lock-{lang}"
    ctx = browser.new_context(viewport={"width": 390, "height": 844})
    pg = ctx.new_page()
    try:
        pg.goto(accounts_server + f"/login?lang={lang}")
        pg.fill("#login-user", user)
        pg.fill("#login-pass", "not-the-password")
        pg.click("#login-submit")
        pg.wait_for_function(f"document.getElementById('login-error').textContent.includes({wrong!r})",
                             timeout=T)
        for _ in range(FREE_FAILURES):  # the rest of the free failures, and the lock
            httpx.post(accounts_server + "/api/auth/login",
                       json={"username": user, "password": "still-not-it"}, timeout=30)
        r = httpx.post(accounts_server + "/api/auth/login", json={"username": user, "password": PW},
                       timeout=30)
        assert r.status_code == 429 and r.json()["errors"][0]["reason"] == "locked", r.text
        wait_s = r.json()["errors"][0]["params"]["retry_after_s"]
        pg.fill("#login-pass", PW)
        pg.click("#login-submit")
        pg.wait_for_function(f"document.getElementById('login-error').textContent.includes({locked!r})",
                             timeout=T)
        said = pg.inner_text("#login-error")
        assert "too many" not in said  # not the server's English sentence
        # the wait said is the server's, in whole seconds (it counts down between the two)
        import re
        assert abs(int(re.search(r"(\d+)", said)[1]) - wait_s) <= 5, (said, wait_s)
    finally:
        ctx.close()
