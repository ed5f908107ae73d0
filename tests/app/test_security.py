"""Safe defaults over real HTTP: `python -m app serve` in a subprocess.

Remote mode binds 0.0.0.0 (so the refusal and the token are the real thing) but every
request here goes to 127.0.0.1: nothing is sent to any other address.

The rule for the token (DESIGN: "mutating routes need the token"): every POST, PUT, PATCH
and DELETE needs it, the computations (POST /api/workspace, /api/validate, PSO ...)
included.  They change nothing stored, but some start a playback and some take seconds
of CPU (a 200 x 5000 PSO), so an unauthenticated client on the network must not be able
to run them; it is also the one rule a client can follow without a list.  GETs stay open
(as DESIGN says), and so does the viewer's page; the viewer's websocket needs the token.

- (a) a non-loopback address without a usable token refuses to start: non-zero exit, a
  message naming the address and the setting, nothing bound;
- (b) with REHAB_CONSOLE_TOKEN: every mutating operation in the OpenAPI gets 401 without
  the token or with a wrong one, and works with ``Authorization: Bearer <token>``; GETs
  work; the viewer websocket is refused without the token;
- (c) REHAB_CONSOLE_TOKEN_FILE works the same;
- (d) no CORS at all (no ``Access-Control-Allow-Origin``, let alone ``*``), and a browser
  request from another site's page that would change something gets 403;
- (e) bodies over the limit (2 MiB, or REHAB_CONSOLE_MAX_BODY_BYTES) get 413, with and
  without Content-Length, before authentication, and the next request is answered;
- (f) NaN, Infinity and -Infinity literals, and numbers that overflow to infinity,
  anywhere in a JSON body give 422 naming the field, in strict JSON.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import httpx
import pytest

from app.security import is_private
from tests.conftest import ORTHOSIS_LEG, ROOT, free_port

pytestmark = pytest.mark.http

TOKEN = "s3cret-token-for-the-tests-0123456789"
FILE_TOKEN = "another-token-from-a-file-9876543210"
SMALL_LIMIT = 4096
MiB = 1024 * 1024


# -- servers -------------------------------------------------------------------------------

def _env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("REHAB_CONSOLE_")}
    env.update(extra)
    return env


def _serve(host: str, data: Path, env: dict[str, str], port: int | None = None):
    port = port or free_port()
    log = open(data / "server.log", "w+b")  # noqa: SIM115 - closed with the process
    proc = subprocess.Popen(
        [sys.executable, "-m", "app", "serve", "--host", host, "--port", str(port),
         "--data-dir", str(data), "--log-level", "warning"],
        cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT)
    return proc, port, log


def _wait_up(proc, port: int, timeout_s: float = 180.0) -> str:
    base = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"server exited with {proc.returncode}")
        try:
            if httpx.get(base + "/api/health", timeout=1.0).status_code == 200:
                return base
        except httpx.HTTPError:
            pass
        time.sleep(0.1)
    raise TimeoutError(base)


def _stop(proc, log) -> None:
    proc.terminate()
    try:
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
    log.close()


@pytest.fixture(scope="module")
def remote(tmp_path_factory):
    """Remote mode: --host 0.0.0.0 with REHAB_CONSOLE_TOKEN; reached at 127.0.0.1."""
    data = tmp_path_factory.mktemp("remote")
    proc, port, log = _serve("0.0.0.0", data, _env(REHAB_CONSOLE_TOKEN=TOKEN))
    try:
        yield _wait_up(proc, port)
    finally:
        _stop(proc, log)


@pytest.fixture(scope="module")
def remote_file(tmp_path_factory):
    """Remote mode with the token in a file, and a small body limit."""
    data = tmp_path_factory.mktemp("remote-file")
    token_file = data / "token"
    token_file.write_text(FILE_TOKEN + "\n", encoding="utf-8")
    token_file.chmod(0o600)
    proc, port, log = _serve("0.0.0.0", data, _env(REHAB_CONSOLE_TOKEN_FILE=str(token_file),
                                                    REHAB_CONSOLE_MAX_BODY_BYTES=str(SMALL_LIMIT)))
    try:
        yield _wait_up(proc, port)
    finally:
        _stop(proc, log)


@pytest.fixture(scope="module")
def local(tmp_path_factory):
    """The default: loopback, no token, 2 MiB limit."""
    data = tmp_path_factory.mktemp("local")
    proc, port, log = _serve("127.0.0.1", data, _env())
    try:
        yield _wait_up(proc, port)
    finally:
        _stop(proc, log)


def _auth(token: str = TOKEN) -> dict[str, str]:
    return {"Authorization": f"Bearer {token}"}


# -- (a) refusing to start -------------------------------------------------------------------

@pytest.mark.parametrize("host", ["0.0.0.0", "::", "0"])
@pytest.mark.parametrize("token_env", [{}, {"REHAB_CONSOLE_TOKEN": ""},
                                       {"REHAB_CONSOLE_TOKEN": "   "}],
                         ids=["unset", "empty", "blank"])
def test_non_loopback_without_a_token_refuses_to_start(tmp_path, host, token_env):
    port = free_port()
    proc, _, log = _serve(host, tmp_path, _env(**token_env), port=port)
    try:
        code = proc.wait(timeout=60)
    finally:
        log.seek(0)
        out = log.read().decode("utf-8", "replace")
        _stop(proc, log)
    assert code != 0, out
    assert f"refusing to serve on {host}" in out, out
    assert "REHAB_CONSOLE_TOKEN" in out and "REHAB_CONSOLE_TOKEN_FILE" in out
    assert "Traceback" not in out  # a message, not a crash
    assert "Rehab Console on" not in out and "Uvicorn running" not in out  # never got as far
    assert not (tmp_path / "rehab.db").exists() and not any(tmp_path.glob("*.db"))
    with socket.socket() as s:  # nothing was left listening on the port
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        s.bind(("127.0.0.1", port))


@pytest.mark.parametrize("case", ["short-token", "missing-file", "empty-file"])
def test_unusable_tokens_refuse_to_start(tmp_path, case):
    if case == "short-token":
        env, expect = _env(REHAB_CONSOLE_TOKEN="abc123"), "at least 16"
    elif case == "missing-file":
        env = _env(REHAB_CONSOLE_TOKEN_FILE=str(tmp_path / "nope"))
        expect = "cannot read the token file"
    else:
        (tmp_path / "token").write_text("\n  \n", encoding="utf-8")
        (tmp_path / "token").chmod(0o600)
        env, expect = _env(REHAB_CONSOLE_TOKEN_FILE=str(tmp_path / "token")), "needs an access token"
    proc, _, log = _serve("0.0.0.0", tmp_path, env)
    try:
        code = proc.wait(timeout=60)
    finally:
        log.seek(0)
        out = log.read().decode("utf-8", "replace")
        _stop(proc, log)
    assert code != 0 and expect in out and "Traceback" not in out, out


def test_loopback_needs_no_token(local):
    r = httpx.post(local + "/api/workspace", json={"leg": ORTHOSIS_LEG}, timeout=120)
    assert r.status_code == 200, r.text


# -- (b) the token ---------------------------------------------------------------------------

def _mutating_operations(base: str) -> list[tuple[str, str]]:
    spec = httpx.get(base + "/openapi.json", timeout=120).json()
    ops = []
    for path, item in spec["paths"].items():
        for method in item:
            if method in ("post", "put", "patch", "delete"):
                ops.append((method.upper(), path.replace("{patient_id}", "1")
                            .replace("{plan_id}", "1")))
    return ops


def test_every_mutating_operation_needs_the_token(remote):
    # signing in and out is open to all (a login needs no credential: app.security._OPEN_PATHS)
    ops = [(m, p) for m, p in _mutating_operations(remote) if not p.startswith("/api/auth/")]
    assert len(ops) >= 30
    # a generous timeout: with the token, {} runs some computations with their defaults (a
    # PSO design among them), which a loaded CI machine may take a while to answer
    with httpx.Client(base_url=remote, timeout=300) as c:
        for method, path in ops:
            for headers in ({}, _auth("wrong-" + TOKEN), _auth(TOKEN[:-1]),
                            {"Authorization": f"Basic {TOKEN}"}, {"Authorization": TOKEN},
                            {"Authorization": "Bearer"}, {"X-Token": TOKEN}):
                r = c.request(method, path, json={"leg": ORTHOSIS_LEG}, headers=headers)
                assert r.status_code == 401, (method, path, headers, r.status_code, r.text)
                assert r.headers["www-authenticate"] == "Bearer"
                assert "Bearer" in r.json()["detail"]
            # with the token the request reaches the route: whatever it answers, not a 401
            r = c.request(method, path, json={}, headers=_auth())
            assert r.status_code not in (401, 403) and r.status_code < 500, (method, path, r.text)


def test_with_the_token_a_patient_is_created_read_updated_and_deleted(remote):
    with httpx.Client(base_url=remote, timeout=30) as c:
        before = c.get("/api/patients", headers=_auth()).json()
        body = {"code": "SEC-1", "leg": ORTHOSIS_LEG}
        assert c.post("/api/patients", json=body).status_code == 401
        assert c.get("/api/patients", headers=_auth()).json() == before  # nothing was stored
        r = c.post("/api/patients", json=body, headers=_auth())
        assert r.status_code == 201, r.text
        pid = r.json()["id"]
        # patient data: in remote mode reading it needs the token as well
        for path in (f"/api/patients/{pid}", "/api/patients", f"/api/patients/{pid}/export",
                     f"/api/patients/{pid}/plans", "/api/sessions", "/api/sessions.csv",
                     f"/api/sessions?patient={pid}"):
            assert c.get(path).status_code == 401, path
            assert c.get(path, headers=_auth("x" * 40)).status_code == 401, path
            assert c.get(path, headers=_auth()).status_code == 200, path
        upd = {**body, "notes": "changed"}
        assert c.put(f"/api/patients/{pid}", json=upd).status_code == 401
        assert c.put(f"/api/patients/{pid}", json=upd, headers=_auth("x" * 40)).status_code == 401
        r = c.put(f"/api/patients/{pid}", json=upd, headers=_auth())
        assert r.status_code == 200 and r.json()["notes"] == "changed"
        assert c.delete(f"/api/patients/{pid}").status_code == 401
        assert c.get(f"/api/patients/{pid}", headers=_auth()).status_code == 200
        # the scheme is case-insensitive (RFC 7235)
        assert c.delete(f"/api/patients/{pid}",
                        headers={"Authorization": f"bearer {TOKEN}"}).status_code == 204
        assert c.get(f"/api/patients/{pid}", headers=_auth()).status_code == 404


def test_computations_need_the_token_too(remote):
    with httpx.Client(base_url=remote, timeout=30) as c:
        assert c.post("/api/workspace", json={"leg": ORTHOSIS_LEG}).status_code == 401
        r = c.post("/api/workspace", json={"leg": ORTHOSIS_LEG}, headers=_auth())
        assert r.status_code == 200 and r.json()["area_mm2"] > 0
        for path in ("/api/health", "/api/devices", "/api/playback", "/", "/openapi.json"):
            assert c.get(path).status_code == 200, path


def test_the_schema_documents_the_token(remote):
    spec = httpx.get(remote + "/openapi.json", timeout=120).json()
    assert spec["components"]["securitySchemes"]["bearer"] == {
        "type": "http", "scheme": "bearer",
        "description": "the access token of a console served on a non-loopback address"}
    private = 0
    for path, item in spec["paths"].items():
        for method, op in item.items():
            if method in ("post", "put", "patch", "delete") or is_private(path):
                assert "401" in op["responses"] and op["security"] == [{"bearer": []}], path
                private += method == "get"
            else:
                assert "401" not in op["responses"], path
    assert private >= 6  # the reads of patient data


def _ws_status(url: str, **kw) -> int:
    """101 if the websocket opens, else the HTTP status of the refusal."""
    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect

    try:
        with connect(url, open_timeout=20, **kw):
            return 101
    except InvalidStatus as e:
        return e.response.status_code


def test_the_viewer_websocket_needs_the_token(remote):
    ws = remote.replace("http://", "ws://") + "/viewer"
    assert _ws_status(ws) == 403
    assert _ws_status(ws, additional_headers=_auth("wrong")) == 403
    assert _ws_status(ws, additional_headers=_auth()) == 101
    # not in the query string: that would write the token into every access log
    assert _ws_status(ws + f"?token={TOKEN}") == 403
    assert httpx.get(remote + "/api/health", timeout=120).status_code == 200


def test_the_page_gets_a_viewer_cookie_for_the_websocket(remote):
    """Browsers cannot send a header on a websocket (and viser's client drops the page's
    query string): POST /api/viewer-access, with the token, sets an HttpOnly,
    SameSite=Strict cookie that opens the viewer websocket and nothing else."""
    health = httpx.get(remote + "/api/health", timeout=120).json()
    assert health["token_required"] is True
    assert httpx.post(remote + "/api/viewer-access", timeout=120).status_code == 401
    r = httpx.post(remote + "/api/viewer-access", headers=_auth(), timeout=120)
    assert r.status_code == 200 and r.json() == {"token_required": True, "cookie_set": True}
    set_cookie = r.headers["set-cookie"]
    attrs = {a.strip().split("=")[0].lower() for a in set_cookie.split(";")}
    assert {"httponly", "samesite", "path"} <= attrs, set_cookie
    assert "samesite=strict" in set_cookie.lower() and "path=/" in set_cookie.lower()
    assert "max-age" not in attrs and "expires" not in attrs  # a session cookie
    value = r.cookies["rehab_viewer"]
    assert TOKEN not in value and len(value) == 64
    ws = remote.replace("http://", "ws://") + "/viewer"
    assert _ws_status(ws, additional_headers={"Cookie": f"rehab_viewer={value}"}) == 101
    assert _ws_status(ws, additional_headers={"Cookie": f"other=1; rehab_viewer={value}"}) == 101
    assert _ws_status(ws, additional_headers={"Cookie": "rehab_viewer=" + "0" * 64}) == 403
    assert _ws_status(ws, additional_headers={"Cookie": 'rehab_viewer="unterminated'}) == 403
    # the cookie is for the viewer websocket only: it does not authorise a change
    r2 = httpx.post(remote + "/api/patients", json={"code": "SEC-COOKIE", "leg": ORTHOSIS_LEG},
                    headers={"Cookie": f"rehab_viewer={value}"}, timeout=120)
    assert r2.status_code == 401
    # and from another site's page it is refused even with the cookie
    assert _ws_status(ws, additional_headers={"Cookie": f"rehab_viewer={value}",
                                              "Origin": "http://evil.example"}) == 403
    gone = httpx.delete(remote + "/api/viewer-access", headers=_auth(), timeout=120)
    assert gone.status_code == 204 and "rehab_viewer=" in gone.headers["set-cookie"]
    assert "max-age=0" in gone.headers["set-cookie"].lower()


@pytest.mark.browser
@pytest.mark.xdist_group("browser")
def test_remote_mode_in_a_browser_asks_once_and_the_3d_view_connects(remote, browser, artifacts):
    """The page in remote mode, as a therapist uses it: it asks for the token once (however
    many requests were refused), the workspace appears, a plan validates and plays, and
    the embedded 3D view's websocket is let in by the viewer cookie.  A browser without
    the cookie is kept out of the websocket."""
    ctx = browser.new_context(viewport={"width": 1500, "height": 1000})
    native: list[str] = []  # the page asks in its own dialog, never with window.prompt
    errors: list[str] = []
    try:
        pg = ctx.new_page()
        pg.on("dialog", lambda d: (native.append(d.message), d.dismiss()))
        pg.on("pageerror", lambda e: errors.append(str(e)))
        # count every time the page's dialog opens (however many requests were refused)
        pg.add_init_script("""window.__asked = 0; new MutationObserver((ms) => { for (const m of ms)
          if (m.attributeName === 'open' && m.target.id === 'rc-dialog' && m.target.open) window.__asked++; })
          .observe(document, { attributes: true, subtree: true, attributeFilter: ['open'] });""")
        pg.goto(remote + "/")
        pg.wait_for_selector("#rc-dialog[open] #rc-dialog-input", timeout=30_000)
        pg.fill("#rc-dialog-input", TOKEN)
        pg.click("#rc-dialog-ok")
        pg.wait_for_selector("#arc-S1", timeout=30_000)
        pg.wait_for_function("document.getElementById('viewer')"
                             " && document.getElementById('viewer').src.endsWith('/viewer/')",
                             timeout=30_000)
        assert pg.evaluate("window.__asked") == 1 and native == []
        cookies = {c["name"]: c for c in ctx.cookies()}
        c = cookies["rehab_viewer"]
        assert c["httpOnly"] is True and c["sameSite"] == "Strict" and c["value"] != TOKEN
        assert pg.evaluate("document.cookie") == ""  # HttpOnly: the page's scripts cannot read it
        pg.click("#mode-circle")
        pg.click("#use-largest")
        pg.fill("#time-value", "40")
        pg.click("#validate")
        pg.wait_for_selector("#checklist li", timeout=30_000)
        pg.click("#play")
        pg.wait_for_function("!document.getElementById('pause').disabled", timeout=45_000)
        # a viewer client with this browser's cookie connects through /viewer and gets
        # the pose stream (the embedded iframe does the same; its lazy load time varies)
        frames, _ = _count_viewer_frames(ctx.new_page(), remote)
        print(f"\nremote mode: viewer websocket frames while playing: {frames}")
        assert frames > 10
        pg.locator("#viewer").scroll_into_view_if_needed()
        pg.wait_for_timeout(6000)
        pg.screenshot(path=str(artifacts / "remote-mode.png"), timeout=120_000)
        assert pg.evaluate("window.__asked") == 1 and native == []
        httpx.post(remote + "/api/playback/stop", headers=_auth(), timeout=120)
    finally:
        ctx.close()
    assert not errors, errors
    # another browser, no cookie: the websocket is refused (viser's client keeps retrying)
    other = browser.new_context()
    try:
        frames, tried = _count_viewer_frames(other.new_page(), remote, wait_s=6)
        assert tried and frames == 0
    finally:
        other.close()


def _count_viewer_frames(page, base: str, wait_s: float = 60) -> tuple[int, bool]:
    """Open viser's page at /viewer/: the websocket frames it receives, and whether it
    tried to open the websocket at all."""
    got = {"n": 0, "open": False}

    def on_ws(ws):
        if ws.url.rstrip("/").endswith("/viewer"):
            got["open"] = True
            ws.on("framereceived", lambda _: got.__setitem__("n", got["n"] + 1))

    page.on("websocket", on_ws)
    page.goto(base + "/viewer/")
    deadline = time.time() + wait_s
    while time.time() < deadline and got["n"] < 20:
        page.wait_for_timeout(250)
    page.close()
    return got["n"], got["open"]


# -- (c) the token from a file -----------------------------------------------------------------

def test_the_token_from_a_file(remote_file):
    with httpx.Client(base_url=remote_file, timeout=30) as c:
        body = {"code": "SEC-FILE", "leg": ORTHOSIS_LEG}
        assert c.post("/api/patients", json=body).status_code == 401
        assert c.post("/api/patients", json=body, headers=_auth(TOKEN)).status_code == 401
        r = c.post("/api/patients", json=body, headers=_auth(FILE_TOKEN))
        assert r.status_code == 201, r.text
        assert c.get(f"/api/patients/{r.json()['id']}").status_code == 401
        assert c.get(f"/api/patients/{r.json()['id']}", headers=_auth(FILE_TOKEN)).status_code == 200
    ws = remote_file.replace("http://", "ws://") + "/viewer"
    assert _ws_status(ws) == 403
    assert _ws_status(ws, additional_headers=_auth(FILE_TOKEN)) == 101


# -- (d) no CORS, no cross-site changes ---------------------------------------------------------

EVIL = "http://evil.example"


@pytest.mark.parametrize("server", ["local", "remote"])
def test_no_cors(request, server):
    base = request.getfixturevalue(server)
    with httpx.Client(base_url=base, timeout=30) as c:
        for path in ("/api/patients", "/api/workspace", "/api/patients/1", "/api/health"):
            r = c.options(path, headers={"Origin": EVIL, "Access-Control-Request-Method": "POST",
                                         "Access-Control-Request-Headers": "authorization,content-type"})
            assert r.status_code >= 400, (path, r.status_code)  # the preflight fails
            assert not any(h.lower().startswith("access-control-") for h in r.headers), r.headers
        for path in ("/api/health", "/api/devices", "/api/patients", "/openapi.json", "/"):
            r = c.get(path, headers={"Origin": EVIL, **(_auth() if server == "remote" else {})})
            # patient data in remote mode is guarded like a change: cross-site is refused
            assert r.status_code == (403 if server == "remote" and path == "/api/patients" else 200)
            assert "access-control-allow-origin" not in r.headers, (path, r.headers)
            assert "access-control-allow-credentials" not in r.headers


@pytest.mark.parametrize("headers", [
    {"Origin": EVIL, "Sec-Fetch-Site": "cross-site"},
    {"Origin": "http://127.0.0.1:1", "Sec-Fetch-Site": "same-site"},  # another port, same host
    {"Origin": EVIL},                                                # a browser without Sec-Fetch
    {"Origin": "null"},                                              # a sandboxed or file page
], ids=["cross-site", "same-site", "origin-only", "null-origin"])
def test_a_page_elsewhere_cannot_change_anything(local, headers):
    """Without a token (loopback), a page on another site could still send a 'simple'
    POST (no preflight): start a stored plan playing, stop one, import a patient."""
    with httpx.Client(base_url=local, timeout=30) as c:
        n = len(c.get("/api/patients").json())
        for method, path, body in [("POST", "/api/patients", {"code": "X-SITE", "leg": ORTHOSIS_LEG}),
                                   ("POST", "/api/patients/1/plans/1/play", None),
                                   ("POST", "/api/playback/stop", None),
                                   ("DELETE", "/api/patients/1", None)]:
            r = c.request(method, path, json=body, headers=headers)
            assert r.status_code == 403, (path, r.text)
            [item] = r.json()["detail"]
            assert item["field"] == "origin" and "cross-site" in item["msg"]
        assert len(c.get("/api/patients").json()) == n
        # the console's own page (same origin) and programs (no Origin) are unaffected
        same = {"Origin": local, "Sec-Fetch-Site": "same-origin"}
        assert c.post("/api/workspace", json={"leg": ORTHOSIS_LEG}, headers=same).status_code == 200
        assert c.post("/api/workspace", json={"leg": ORTHOSIS_LEG},
                      headers={"Origin": local}).status_code == 200
        assert c.post("/api/workspace", json={"leg": ORTHOSIS_LEG}).status_code == 200
        assert c.get("/api/patients", headers=headers).status_code == 200  # reads are not changes
    ws = local.replace("http://", "ws://") + "/viewer"
    assert _ws_status(ws, origin=EVIL) == 403
    assert _ws_status(ws, origin=local) == 101


def test_dns_rebinding_is_refused_on_a_loopback_console(local):
    """A page at evil.example whose name is made to resolve to 127.0.0.1 is the *same
    origin* to the browser: it sends its own Host.  A browser request (Origin or
    Sec-Fetch-* headers) whose Host is not a loopback name gets 403; loopback names, and
    programs that send no browser headers, are unaffected."""
    port = local.rsplit(":", 1)[1]
    evil_host = f"evil.example:{port}"
    rebound = {"Host": evil_host, "Origin": f"http://{evil_host}", "Sec-Fetch-Site": "same-origin"}
    nav = {"Host": evil_host, "Sec-Fetch-Site": "none", "Sec-Fetch-Mode": "navigate"}
    with httpx.Client(base_url=local, timeout=30) as c:
        for method, path, body, headers in [
                ("GET", "/", None, nav),
                ("GET", "/api/patients", None, rebound),
                ("GET", "/api/sessions.csv", None, rebound),
                ("POST", "/api/playback/stop", {}, rebound),
                ("POST", "/api/patients", {"code": "REBIND", "leg": ORTHOSIS_LEG}, rebound)]:
            r = c.request(method, path, json=body, headers=headers)
            assert r.status_code == 403, (method, path, r.status_code, r.text)
            [item] = r.json()["detail"]
            assert item["field"] == "host" and evil_host in item["value"]
            assert "127.0.0.1" in item["allowed"] and "localhost" in item["allowed"]
        assert all(p["code"] != "REBIND" for p in c.get("/api/patients").json())
        for host in (f"127.0.0.1:{port}", f"localhost:{port}", f"[::1]:{port}", "127.0.0.1",
                     f"app.localhost:{port}"):
            r = c.get("/api/health", headers={"Host": host, "Sec-Fetch-Site": "same-origin"})
            assert r.status_code == 200, host
        for host in (f"127.0.0.1.evil.example:{port}", f"localhost.evil.example:{port}",
                     f"0.0.0.0:{port}", f"127.0.0.256:{port}", ""):
            r = c.get("/api/health", headers={"Host": host, "Sec-Fetch-Site": "same-origin"})
            assert r.status_code == 403, host
        # a program naming another host gets the same answer (see the next test)
        assert c.get("/api/health", headers={"Host": evil_host}).status_code == 403
    ws = local.replace("http://", "ws://") + "/viewer"
    assert _ws_status(ws, additional_headers={"Host": evil_host},
                      origin=f"http://{evil_host}") == 403
    assert _ws_status(ws, origin=local) == 101


def test_a_loopback_console_checks_the_host_of_every_request(local):
    """Not only browser requests: every request to a console bound to loopback must name
    a loopback host (a DNS-rebinding page need not send Origin on a simple GET, and a
    proxy that forwards a public name to the loopback console was not meant to exist).
    What programs send (curl: ``Host: 127.0.0.1:8000``) is accepted."""
    port = _port(local)
    with httpx.Client(base_url=local, timeout=30) as c:
        for host in (f"127.0.0.1:{port}", "127.0.0.1", f"localhost:{port}", f"LOCALHOST:{port}",
                     f"[::1]:{port}", f"127.1.2.3:{port}", f"localhost.:{port}"):
            r = c.get("/api/health", headers={"Host": host})
            assert r.status_code == 200, (host, r.text)
        for method, path in (("GET", "/api/health"), ("GET", "/"), ("GET", "/docs"),
                             ("GET", "/openapi.json"), ("GET", "/static/js/console/main.js"),
                             ("GET", "/viewer/"), ("POST", "/api/workspace")):
            for host in (f"evil.example:{port}", f"192.168.1.20:{port}", f"127.0.0.1.nip.io:{port}",
                         f"[::ffff:7f00:1]:{port}", f"0.0.0.0:{port}"):
                r = c.request(method, path, headers={"Host": host},
                              json={"leg": ORTHOSIS_LEG} if method == "POST" else None)
                assert r.status_code == 403, (method, path, host, r.status_code)
                [item] = r.json()["detail"]
                assert item["field"] == "host" and host.lower() in item["value"], item
                assert "open the console at http://127.0.0.1" in item["msg"], item
    # without a Host at all (HTTP/1.0, as a raw socket sends it)
    answer = _raw(port, b"GET /api/health HTTP/1.0\r\n\r\n")
    assert _status(answer) == 403 and b"(none)" in answer, answer[:300]
    answer = _raw(port, f"GET /api/health HTTP/1.0\r\nHost: 127.0.0.1:{port}\r\n\r\n".encode())
    assert _status(answer) == 200, answer[:300]
    ws = local.replace("http://", "ws://") + "/viewer"
    assert _ws_status(ws, additional_headers={"Host": f"evil.example:{port}"}) == 403
    assert _ws_status(ws) == 101


def test_a_remote_console_answers_any_host_name(remote):
    """Bound to 0.0.0.0 with a token, a console is reached by whatever name the network
    gives it: the Host is not checked (the token is)."""
    for host in ("rehab.example.org", f"192.168.1.20:{_port(remote)}"):
        r = httpx.get(remote + "/api/health", headers={"Host": host}, timeout=120)
        assert r.status_code == 200, (host, r.text)
        r = httpx.post(remote + "/api/workspace", json={"leg": ORTHOSIS_LEG},
                       headers={"Host": host, **_auth()}, timeout=120)
        assert r.status_code == 200, (host, r.text)


# -- (e) the body limit -----------------------------------------------------------------------

def _raw(port: int, head: bytes, body_chunks=(), timeout_s: float = 30.0) -> bytes:
    """Send ``head`` and then ``body_chunks`` (in a thread, so a server that answers early
    and closes does not block us), and return the whole answer."""
    s = socket.create_connection(("127.0.0.1", port), timeout=timeout_s)

    def send_body():
        try:
            for chunk in body_chunks:
                s.sendall(chunk)
        except OSError:
            pass  # the server answered and closed: what we are testing

    s.sendall(head)
    sender = threading.Thread(target=send_body, daemon=True)
    sender.start()
    answer = b""
    try:
        while b"\r\n\r\n" not in answer or not _complete(answer):
            data = s.recv(65536)
            if not data:
                break
            answer += data
    except (ConnectionResetError, TimeoutError):
        pass
    finally:
        s.close()
    sender.join(timeout=5)
    return answer


def _complete(answer: bytes) -> bool:
    head, _, body = answer.partition(b"\r\n\r\n")
    for line in head.split(b"\r\n")[1:]:
        name, _, value = line.partition(b":")
        if name.strip().lower() == b"content-length":
            return len(body) >= int(value)
    return False


def _port(base: str) -> int:
    return int(base.rsplit(":", 1)[1])


def _status(answer: bytes) -> int:
    return int(answer.split(b" ", 2)[1])


def _json_body(n: int) -> bytes:
    """A JSON object of exactly ``n`` bytes."""
    pad = n - len(b'{"notes": ""}')
    return b'{"notes": "' + b"a" * pad + b'"}'


def _refused(r: httpx.Response, limit: int) -> None:
    assert r.status_code == 413, r.text[:300]
    [item] = r.json()["detail"]
    assert item["field"] == "body" and item["allowed"] == f"at most {limit} bytes"


def _chunks(total: int, size: int = 64 * 1024):
    sent = 0
    while sent < total:
        n = min(size, total - sent)
        sent += n
        yield b'{"a":"' + b"x" * (n - 8) + b'"}' if n >= 8 else b"x" * n


@pytest.mark.parametrize("server, limit", [("local", 2 * MiB), ("remote_file", SMALL_LIMIT)])
def test_an_oversize_body_gets_413_and_the_next_request_is_answered(request, server, limit):
    base = request.getfixturevalue(server)
    headers = {"content-type": "application/json"} | (
        _auth(FILE_TOKEN) if server == "remote_file" else {})
    with httpx.Client(base_url=base, timeout=60) as c:
        # with Content-Length
        _refused(c.post("/api/patients", content=_json_body(limit + 1), headers=headers), limit)
        assert c.get("/api/health").status_code == 200  # the same client, straight after
        # at the limit: read and judged on its content (a 422), not refused for its size
        r = c.post("/api/patients", content=_json_body(limit), headers=headers)
        assert r.status_code == 422 and r.json()["detail"][0]["field"] != "body", r.text[:300]
        # without Content-Length (chunked), a little over and far over the limit
        for total in (limit + 1, 3 * limit):
            r = c.post("/api/validate", content=_chunks(total), headers=headers)
            _refused(r, limit)
            assert "content-length" not in r.request.headers
            assert r.request.headers["transfer-encoding"] == "chunked"
            assert c.get("/api/health").status_code == 200
        # the size is checked before the token: a stranger cannot make it buffer anything
        _refused(c.post("/api/patients", content=_json_body(limit + 1),
                        headers={"content-type": "application/json"}), limit)
    # a declared Content-Length over the limit is refused before a byte of body is sent
    port = _port(base)
    head = (f"POST /api/patients HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n"
            f"Content-Type: application/json\r\nContent-Length: {limit * 3}\r\n"
            + (f"Authorization: Bearer {FILE_TOKEN}\r\n" if server == "remote_file" else "")
            + "\r\n").encode()
    answer = _raw(port, head)  # no body is ever sent: an answer at all means it did not wait
    assert _status(answer) == 413, answer[:300]
    # ... and while the client goes on sending it, on a raw socket, chunked
    head = (f"POST /api/validate HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n"
            "Content-Type: application/json\r\nTransfer-Encoding: chunked\r\n\r\n").encode()
    chunk = b"x" * 65536
    body = (b"%x\r\n%s\r\n" % (len(chunk), chunk) for _ in range(3 * limit // len(chunk) + 2))
    assert _status(_raw(port, head, body)) == 413
    # the server stays up and answers, again and again
    with httpx.Client(base_url=base, timeout=60) as c:
        for _ in range(10):
            _refused(c.post("/api/workspace", content=_json_body(limit + 10), headers=headers), limit)
            assert c.get("/api/health").status_code == 200
        r = c.post("/api/workspace", json={"leg": ORTHOSIS_LEG}, headers=_auth(FILE_TOKEN)
                   if server == "remote_file" else {})
        assert r.status_code == 200


def test_the_413_is_documented(local):
    spec = httpx.get(local + "/openapi.json", timeout=120).json()
    n = 0
    for path, item in spec["paths"].items():
        for method, op in item.items():
            if "requestBody" in op:
                n += 1
                assert {"413", "422"} <= set(op["responses"]), (method, path)
    assert n >= 25


# -- (f) NaN and Infinity -----------------------------------------------------------------------

_LEG = json.dumps(ORTHOSIS_LEG)


def _leg_with(field: str, literal: str) -> str:
    return _LEG.replace(f'"{field}": {ORTHOSIS_LEG[field]}', f'"{field}": {literal}')


NON_FINITE = [
    # (method, path, body with the literal, the field the 422 must name)
    ("POST", "/api/workspace", '{"leg": %s}' % _leg_with("thigh_mm", "NaN"), "leg.thigh_mm"),
    ("POST", "/api/workspace/contains", '{"leg": %s, "points_mm": [[400, -400], [1, -Infinity]]}'
     % _LEG, "points_mm[1][1]"),
    ("POST", "/api/plans/circles", '{"leg": %s, "min_radius_mm": Infinity}' % _LEG, "min_radius_mm"),
    ("POST", "/api/plans/lines", '{"leg": %s, "angle_step_deg": NaN}' % _LEG, "angle_step_deg"),
    ("POST", "/api/plans/freeform", '{"waypoints_mm": [[0, 0], [Infinity, 1]], "duration_s": 2}',
     "waypoints_mm[1][0]"),
    ("POST", "/api/plans/freeform", '{"waypoints_mm": [[0, 0], [1, 1]], "duration_s": 1e999}',
     "duration_s"),  # overflows to infinity
    ("POST", "/api/validate", '{"leg": %s, "trajectory": {"kind": "circle", "center_mm": '
     '[400, -400], "radius_mm": -Infinity, "period_s": 5}}' % _LEG, "trajectory.radius_mm"),
    ("POST", "/api/validate", '{"leg": %s, "trajectory": {"kind": "samples", "t_s": [0, NaN], '
     '"points_mm": [[400, -400], [401, -400]]}}' % _LEG, "trajectory.t_s[1]"),
    ("POST", "/api/validate", '{"leg": %s, "trajectory": {"kind": "circle", "center_mm": '
     '[400, -400], "radius_mm": 5, "period_s": 5}, "limits": {"margin_deg": NaN}}' % _LEG,
     "limits.margin_deg"),
    ("POST", "/api/plans/fastest", '{"leg": %s, "trajectory": {"kind": "line", "start_mm": '
     '[400, -400], "end_mm": [420, -400], "duration_s": 4}, "max_duration_s": -1e400}' % _LEG,
     "max_duration_s"),
    ("POST", "/api/mechanism/hip", '{"force_n": NaN}', "force_n"),
    ("POST", "/api/mechanism/knee", '{"knee_min_deg": -Infinity}', "knee_min_deg"),
    ("POST", "/api/design/hip", '{"bounds": {"a1_mm": [100, Infinity]}}', "bounds.a1_mm[1]"),
    ("POST", "/api/ankle/mean-index", '{"lambdas": [1, 1, NaN, 5, 4, 1.5]}', "lambdas[2]"),
    ("POST", "/api/ankle/ik", '{"lambdas": [1, 1, 2.5, 5, 4, 1.5], "psi_deg": 0, "theta_deg": NaN}',
     "theta_deg"),
    ("POST", "/api/playback", '{"leg": %s, "trajectory": {"kind": "circle", "center_mm": '
     '[400, -400], "radius_mm": 5, "period_s": 5}, "speed": Infinity}' % _LEG, "speed"),
    ("POST", "/api/playback/seek", '{"t_s": NaN}', "t_s"),
    ("POST", "/api/playback/speed", '{"speed": -Infinity}', "speed"),
    ("POST", "/api/patients", '{"code": "NAN-1", "leg": %s}' % _leg_with("shank_mm", "Infinity"),
     "leg.shank_mm"),
    ("PUT", "/api/patients/1", '{"code": "NAN-1", "leg": %s}' % _leg_with("hip_min_deg", "-Infinity"),
     "leg.hip_min_deg"),
    ("POST", "/api/patients/1/plans", '{"name": "p", "trajectory": {"kind": "freeform", '
     '"waypoints_mm": [[400, -400], [NaN, -390]], "duration_s": 4}}', "trajectory.waypoints_mm[1][0]"),
    ("POST", "/api/patients/import", '{"format": "rehab-console.patient", "format_version": 1, '
     '"patient": {"code": "NAN-2", "leg": %s}, "plans": [{"name": "p", "valid": true, '
     '"trajectory": {"kind": "circle", "center_mm": [400, -400], "radius_mm": 5, "period_s": 5}, '
     '"validation": {"checks": [{"worst": NaN}]}}]}' % _LEG, "plans[0].validation"),
]


def _strict(text: str):
    def refuse(name):
        raise ValueError(f"non-standard JSON constant {name} in the answer")
    return json.loads(text, parse_constant=refuse)


@pytest.mark.parametrize("method, path, body, field", NON_FINITE,
                         ids=[f"{m} {p} {f}" for m, p, _, f in NON_FINITE])
def test_non_finite_numbers_give_422_naming_the_field(local, method, path, body, field):
    r = httpx.request(method, local + path, content=body.encode(),
                      headers={"content-type": "application/json"}, timeout=30)
    assert r.status_code == 422, (r.status_code, r.text[:400])
    detail = _strict(r.text)["detail"]
    hit = [d for d in detail if d["field"] == field]
    assert hit, [d["field"] for d in detail]
    item = hit[0]
    assert item["msg"].startswith(field), item
    if field != "plans[0].validation":
        assert item["value"] in ("NaN", "Infinity", "-Infinity"), item
        assert item["allowed"] and "finite" in item["allowed"], item
    else:
        assert "worst" in item["msg"] and "finite numbers only" in item["msg"], item


# -- (g) lone surrogates and duplicate keys ---------------------------------------------------

def _resolve(spec: dict, schema: dict) -> dict:
    while "$ref" in schema:
        name = schema["$ref"].rsplit("/", 1)[1]
        schema = spec["components"]["schemas"][name]
    return schema


def _string_fields(spec: dict, schema: dict, loc: tuple = (), depth: int = 0):
    """Every location (tuple of keys and indices) where ``schema`` has a string, through
    $refs, unions, objects and arrays (a few levels deep)."""
    schema = _resolve(spec, schema)
    if depth > 6:
        return
    for key in ("anyOf", "oneOf", "allOf"):
        for sub in schema.get(key, []):
            yield from _string_fields(spec, sub, loc, depth + 1)
    if schema.get("type") == "string" or isinstance(schema.get("const"), str) \
            or any(isinstance(v, str) for v in schema.get("enum", [])):
        yield loc
    for name, sub in (schema.get("properties") or {}).items():
        yield from _string_fields(spec, sub, (*loc, name), depth + 1)
    extra = schema.get("additionalProperties")
    if isinstance(extra, dict):
        yield from _string_fields(spec, extra, (*loc, "any-key"), depth + 1)
    for i, sub in enumerate(schema.get("prefixItems", [])):
        yield from _string_fields(spec, sub, (*loc, i), depth + 1)
    if isinstance(schema.get("items"), dict):
        yield from _string_fields(spec, schema["items"], (*loc, 0), depth + 1)


def _placed(loc: tuple, value) -> object:
    """A JSON value holding ``value`` at ``loc`` (lists padded with zeros)."""
    for part in reversed(loc):
        value = [0] * part + [value] if isinstance(part, int) else {part: value}
    return value


def _dotted(loc: tuple) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else ("." if out else "") + part
    return out


def _body_operations(base: str):
    spec = httpx.get(base + "/openapi.json", timeout=120).json()
    for path, item in spec["paths"].items():
        for method, op in item.items():
            content = (op.get("requestBody") or {}).get("content", {})
            if "application/json" in content:
                url = path.replace("{patient_id}", "1").replace("{plan_id}", "1")
                yield spec, method.upper(), url, content["application/json"]["schema"]


ITEM_KEYS = {"field", "value", "allowed", "msg", "loc", "type", "reason", "params"}


def test_a_lone_surrogate_in_any_string_field_of_any_route_is_a_422_naming_it(local):
    """Every operation that takes a JSON body, every string field its schema has (nested
    ones, list items and union members included): the field set to the JSON escape
    ``"\\ud800"`` gets a 422 naming that field, in the app's error shape, and nothing is
    stored.  (Python's json decodes the escape to a string no UTF-8 encoder takes: before,
    echoing it back was a 500.)"""
    with httpx.Client(base_url=local, timeout=30) as c:
        patients = c.get("/api/patients").json()
        n_ops = n_fields = 0
        for spec, method, url, schema in _body_operations(local):
            locs = sorted(set(_string_fields(spec, schema)), key=str)
            n_ops += 1
            if not locs:  # no string in the schema: any field given one is refused the same way
                locs = [(next(iter(_resolve(spec, schema).get("properties") or {"body": 0})),)]
            for loc in locs:
                body = json.dumps(_placed(loc, "\ud800"))  # ensure_ascii: the escape \ud800
                assert "\\ud800" in body
                r = c.request(method, url, content=body.encode(),
                              headers={"content-type": "application/json"})
                assert r.status_code == 422, (method, url, loc, r.status_code, r.text[:300])
                [item] = r.json()["detail"]
                assert set(item) == ITEM_KEYS, item
                assert item["field"] == _dotted(loc) and item["loc"] == ["body", *loc], (url, item)
                assert item["value"] == "\\ud800" and item["type"] == "string_unicode", item
                assert item["reason"] == "bad_unicode" and r.json()["errors"] == [item]
                assert item["msg"].startswith(f"{_dotted(loc)}: ") and "surrogate" in item["msg"]
                n_fields += 1
        assert n_ops >= 30 and n_fields >= 70, (n_ops, n_fields)
        assert c.get("/api/patients").json() == patients
        assert c.get("/api/health").status_code == 200


@pytest.mark.parametrize("text, where", [
    ("\udc00", 0),            # a low surrogate alone
    ("abc\ud83d", 3),         # a high surrogate at the end
    ("\ud83dx\ude00", 0),     # a pair broken by a character
    ("\ude00\ud83d", 0),      # a pair in the wrong order
], ids=["low", "high-at-end", "broken-pair", "reversed-pair"])
def test_every_kind_of_lone_surrogate_is_refused_and_a_real_pair_is_kept(local, text, where):
    leg = {"thigh_mm": 350, "shank_mm": 380, "hip_min_deg": 0, "hip_max_deg": 70,
           "knee_min_deg": -130, "knee_max_deg": -10}
    with httpx.Client(base_url=local, timeout=30) as c:
        body = json.dumps({"code": "SUR-1", "notes": text, "leg": leg})
        r = c.post("/api/patients", content=body, headers={"content-type": "application/json"})
        assert r.status_code == 422, r.text
        [item] = r.json()["detail"]
        assert item["field"] == "notes" and f"at character {where}" in item["msg"], item
        # in a key, and deep in a list
        body = json.dumps({"leg": leg, "points_mm": [[1, 2], {text: 1}]})
        r = c.post("/api/workspace/contains", content=body, headers={"content-type": "application/json"})
        assert r.status_code == 422 and r.json()["detail"][0]["loc"][:3] == ["body", "points_mm", 1]
        # a surrogate pair is one character (U+1F600): stored and given back as it was sent
        body = json.dumps({"code": "SUR-OK", "notes": "smile \ud83d\ude00", "leg": leg})
        assert "\\ud83d\\ude00" in body
        r = c.post("/api/patients", content=body, headers={"content-type": "application/json"})
        assert r.status_code == 201 and r.json()["notes"] == "smile \U0001F600", r.text
        assert c.delete(f"/api/patients/{r.json()['id']}").status_code == 204


DUPLICATES = [
    # (body, the field the 422 names, the values given)
    ('{"leg": %s, "leg": %s}' % (_LEG, _LEG), "leg", None),
    ('{"leg": {"thigh_mm": 350, "shank_mm": 380, "hip_min_deg": 0, "hip_max_deg": 70, '
     '"knee_min_deg": -130, "knee_max_deg": -10, "thigh_mm": 400}}', "leg.thigh_mm", [350, 400]),
    ('{"waypoints_mm": [[0, 0], [1, 1]], "duration_s": 2, "duration_s": 3}', "duration_s", [2, 3]),
    ('{"waypoints_mm": [[0, 0], [1, 1]], "duration_s": 2, "duration\\u005fs": 3}', "duration_s", [2, 3]),
    ('{"format": "rehab-console.patient", "format_version": 1, "patient": {"code": "DUP", "leg": %s}, '
     '"plans": [{"name": "a", "valid": true, "trajectory": {"kind": "circle", "center_mm": [400, -400], '
     '"radius_mm": 5, "period_s": 5, "radius_mm": 500}}]}' % _LEG, "plans[0].trajectory.radius_mm", [5, 500]),
]


@pytest.mark.parametrize("body, field, values", DUPLICATES, ids=[f for _, f, _ in DUPLICATES])
def test_a_duplicate_key_at_any_depth_is_a_422_naming_it(local, body, field, values):
    path = {"leg": "/api/workspace", "leg.thigh_mm": "/api/workspace",
            "duration_s": "/api/plans/freeform"}.get(field, "/api/patients/import")
    with httpx.Client(base_url=local, timeout=30) as c:
        n = len(c.get("/api/patients").json())
        r = c.post(path, content=body.encode(), headers={"content-type": "application/json"})
        assert r.status_code == 422, r.text[:300]
        [item] = r.json()["detail"]
        assert set(item) == ITEM_KEYS and item["type"] == "json_duplicate_key", item
        assert item["reason"] == "duplicate_key", item
        assert item["field"] == field and item["msg"].startswith(field + ": given 2 times"), item
        if values is not None:
            assert item["value"] == values, item
        assert len(c.get("/api/patients").json()) == n
        # the same body without the repeat is answered on its merits
        r = c.post("/api/plans/freeform", json={"waypoints_mm": [[0, 0], [1, 1]], "duration_s": 2})
        assert r.status_code == 200, r.text[:300]


def test_the_json_check_comes_after_the_token_and_within_the_body_limit(remote_file):
    """A stranger gets 401 whatever the body holds; an oversize body is a 413, not parsed."""
    body = b'{"code": "\\ud800", "code": 1}'
    r = httpx.post(remote_file + "/api/patients", content=body,
                   headers={"content-type": "application/json"}, timeout=120)
    assert r.status_code == 401
    r = httpx.post(remote_file + "/api/patients", content=body,
                   headers={"content-type": "application/json", **_auth(FILE_TOKEN)}, timeout=120)
    assert r.status_code == 422 and r.json()["detail"][0]["type"] == "json_duplicate_key"
    big = b'{"notes": "\\ud800' + b"a" * SMALL_LIMIT + b'"}'
    _refused(httpx.post(remote_file + "/api/patients", content=big,
                        headers={"content-type": "application/json", **_auth(FILE_TOKEN)},
                        timeout=120), SMALL_LIMIT)


# -- (h) the Cookie header ----------------------------------------------------------------------

def test_the_cookie_parser_finds_the_cookie_in_the_headers_browsers_send():
    from app.security import VIEWER_COOKIE, cookie_value

    v = "a" * 64
    for header, want in [
        (f"rehab_viewer={v}", v),
        (f"other=1; rehab_viewer={v}", v),
        (f"other=1;rehab_viewer={v};third=x", v),
        (f'  rehab_viewer="{v}" ; other=2', v),
        (f"rehab_viewer={v}; rehab_viewer=second", v),  # the first wins (RFC 6265 5.4)
        (f"rehab_viewerx={v}; xrehab_viewer={v}", None),
        ("rehab_viewer", None),
        ("", None),
        ('rehab_viewer="unterminated', '"unterminated'),
        ("rehab_viewer=a=b=c", "a=b=c"),
    ]:
        assert cookie_value(header.encode("latin-1"), VIEWER_COOKIE) == want, header
        assert cookie_value(header, VIEWER_COOKIE) == want, header


def test_the_cookie_parser_does_not_read_a_header_over_its_cap():
    """CVE-2024-7592: ``http.cookies`` takes quadratic time on runs of backslashes inside
    quotes.  The parser here splits on ``;`` and ``=`` once each (linear) and does not even
    look at a header over :data:`COOKIE_MAX_BYTES`."""
    import app.security as security
    from app.security import COOKIE_MAX_BYTES, VIEWER_COOKIE, cookie_value

    source = open(security.__file__, encoding="utf-8").read()
    assert "from http.cookies" not in source and "import http.cookies" not in source
    v = "b" * 64
    cap = COOKIE_MAX_BYTES

    class Unread(bytes):
        """A header whose content must not be touched (only its length)."""

        def __getattribute__(self, name):
            if name in ("decode", "split", "partition", "find", "index", "__iter__", "__getitem__"):
                raise AssertionError(f"the parser read a header over the cap ({name})")
            return super().__getattribute__(name)

    huge = Unread(('"' + "\\" * cap + f'"; rehab_viewer={v}').encode())
    assert len(huge) > cap and cookie_value(huge, VIEWER_COOKIE) is None
    huge_mib = Unread(b'a="' + b"\\" * (2 * MiB) + b'"')
    assert cookie_value(huge_mib, VIEWER_COOKIE) is None
    # at the cap a pathological header is parsed, and to the right answer
    tail = f'"; rehab_viewer={v}'.encode()
    at_cap = b'a="' + b"\\" * (cap - 3 - len(tail)) + tail
    assert len(at_cap) == cap and cookie_value(at_cap, VIEWER_COOKIE) == v
    mixed = (b'\\"' * cap)[: cap - len(b"; rehab_viewer=" + v.encode())] + b"; rehab_viewer=" + v.encode()
    assert len(mixed) == cap and cookie_value(mixed, VIEWER_COOKIE) == v
    assert cookie_value(b" " + mixed, VIEWER_COOKIE) is None  # one byte over: not read


def test_an_oversize_cookie_does_not_open_the_viewer_websocket(remote):
    """Over real HTTP: the right viewer cookie at the end of a header over the cap does not
    open the websocket (403 from the parser, or 400 from the websocket server, which
    takes header lines of at most 8 KiB itself); the same cookie in a normal header, after
    a quoted run of backslashes, does."""
    from app.security import COOKIE_MAX_BYTES

    value = httpx.post(remote + "/api/viewer-access", headers=_auth(), timeout=120).cookies["rehab_viewer"]
    ws = remote.replace("http://", "ws://") + "/viewer"
    pad = 'junk="' + "\\" * COOKIE_MAX_BYTES + '"'
    assert _ws_status(ws, additional_headers={"Cookie": f"{pad}; rehab_viewer={value}"}) in (400, 403)
    assert _ws_status(ws, additional_headers={"Cookie": f'junk="\\\\"; rehab_viewer={value}'}) == 101
    assert httpx.get(remote + "/api/health", timeout=120).status_code == 200
