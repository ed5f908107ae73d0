"""Every answer says who may frame it and what its page may load (Content-Security-Policy),
and every page passes its policy in a real browser; ``/docs`` works with no network
beyond the console's own origin."""

from __future__ import annotations

import base64
import hashlib
import re
import time

import httpx
import pytest

pytestmark = pytest.mark.http

PAGES = ["/", "/static/index.html", "/static/mechanism.html", "/static/ankle.html", "/docs"]
VIEWERS = ["/viewer/", "/ankle-viewer/"]


def _directives(policy: str) -> dict[str, list[str]]:
    out = {}
    for part in policy.split(";"):
        words = part.split()
        if words:
            out[words[0]] = words[1:]
    return out


def test_every_answer_says_it_may_be_framed_by_the_console_only(live_server):
    with httpx.Client(base_url=live_server, timeout=60) as c:
        answers = {
            "page": c.get("/"), "static js": c.get("/static/js/console/main.js"), "docs": c.get("/docs"),
            "json": c.get("/api/health"), "openapi": c.get("/openapi.json"),
            "422": c.post("/api/workspace", json={"leg": {}}),
            "404": c.get("/api/no-such-thing"),
            "403 host": c.get("/api/health", headers={"Host": "evil.example"}),
            "413": c.post("/api/workspace", content=b"x" * (3 * 1024 * 1024),
                          headers={"content-type": "application/json"}),
            "viewer": c.get("/viewer/"), "ankle viewer": c.get("/ankle-viewer/"),
        }
    for what, r in answers.items():
        csp = _directives(r.headers.get("content-security-policy", ""))
        assert csp.get("frame-ancestors") == ["'self'"], (what, r.headers)
        assert r.headers["x-frame-options"] == "SAMEORIGIN", what
        assert r.headers["x-content-type-options"] == "nosniff", what
        assert csp.get("object-src") == ["'none'"] and csp.get("base-uri") == ["'none'"], what
    assert answers["413"].status_code == 413 and answers["403 host"].status_code == 403


def test_the_console_pages_allow_no_inline_script_or_style_and_no_eval(live_server):
    for path in PAGES:
        r = httpx.get(live_server + path, timeout=30)
        assert r.status_code == 200, path
        csp = _directives(r.headers["content-security-policy"])
        assert csp["script-src"] == ["'self'"] and csp["style-src"] == ["'self'"], (path, csp)
        assert csp["default-src"] == ["'self'"] and csp["connect-src"] == ["'self'"], path
        # and the pages hold none: no <script> without src (but a data block, which no browser
        # runs: the console's defaults, app/pages.py), no style="" or on...= attribute
        html = r.text
        assert not re.search(r'<script(?![^>]*\bsrc=)(?![^>]*\btype="application/json")[^>]*>', html), path
        assert not re.search(r"<[^>]+\sstyle\s*=", html, re.I), path
        assert not re.search(r"<[^>]+\son[a-z]+\s*=", html, re.I), path
        assert "cdn." not in html and "https://" not in html, path  # nothing from elsewhere
    assert httpx.get(live_server + "/redoc", timeout=30).status_code == 404  # ReDoc is not served
    for asset in ("swagger-ui.css", "swagger-ui-bundle.js", "favicon.png"):
        assert httpx.get(f"{live_server}/docs/assets/{asset}", timeout=30).status_code == 200, asset


def test_viser_page_runs_only_its_own_loader(live_server):
    """viser's page is one HTML file with one inline loader: the 3D views' policy allows
    exactly that script, by the hash of what the console serves (computed here from the
    proxied page, not from the code that made the header)."""
    for path in VIEWERS:
        r = httpx.get(live_server + path, timeout=60)
        assert r.status_code == 200
        inline = [m.group(2) for m in re.finditer(r"<script\b([^>]*)>(.*?)</script>", r.text, re.S)
                  if not re.search(r"(^|\s)src\s*=", m.group(1))]
        assert len(inline) == 1
        want = "'sha256-" + base64.b64encode(hashlib.sha256(inline[0].encode()).digest()).decode() + "'"
        script_src = _directives(r.headers["content-security-policy"])["script-src"]
        assert want in script_src and "'strict-dynamic'" in script_src, script_src
        assert "'unsafe-inline'" not in script_src and "'self'" not in script_src
        assert not [s for s in script_src if s.startswith(("http", "*", "https:", "data:"))]


# -- in the browser ------------------------------------------------------------------------------

_WATCH = """() => {
  window.__csp = [];
  document.addEventListener('securitypolicyviolation',
    e => window.__csp.push(`${e.violatedDirective} ${e.blockedURI} ${e.sourceFile}:${e.lineNumber}`), true);
}"""


def _open(browser, base: str, path: str, *, only_console: bool = False):
    """A page with CSP violations recorded in it and in its frames, the console messages
    that mention the policy, and the websockets it opens (with their frame counts)."""
    ctx = browser.new_context(viewport={"width": 1440, "height": 900})
    ctx.add_init_script(f"({_WATCH})()")
    elsewhere: list[str] = []
    if only_console:
        def gate(route):
            if route.request.url.startswith(base + "/"):
                return route.continue_()
            elsewhere.append(route.request.url)
            return route.abort()
        ctx.route("**/*", gate)
    pg = ctx.new_page()
    said: list[str] = []
    errors: list[str] = []
    pg.on("console", lambda m: said.append(m.text) if "Content Security Policy" in m.text
          or "Content-Security-Policy" in m.text else None)
    pg.on("pageerror", lambda e: errors.append(str(e)))
    sockets: dict[str, int] = {}

    def on_ws(ws):
        sockets.setdefault(ws.url, 0)
        ws.on("framereceived", lambda _: sockets.__setitem__(ws.url, sockets[ws.url] + 1))

    pg.on("websocket", on_ws)
    pg.goto(base + path)
    return ctx, pg, {"said": said, "errors": errors, "sockets": sockets, "elsewhere": elsewhere}


def _violations(pg) -> list[str]:
    found = []
    for frame in pg.frames:
        try:
            found += [f"{frame.url}: {v}" for v in frame.evaluate("window.__csp || []")]
        except Exception as e:  # a frame that went away
            found.append(f"{frame.url}: not readable ({e})")
    return found


def _wait_for_3d(pg, seen: dict, suffix: str, timeout_s: float = 90) -> int:
    """Frames received on the 3D view's websocket (through the console's proxy)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        n = sum(v for u, v in seen["sockets"].items() if u.rstrip("/").endswith(suffix))
        if n >= 1:
            return n
        pg.wait_for_timeout(250)
    return sum(v for u, v in seen["sockets"].items() if u.rstrip("/").endswith(suffix))


@pytest.mark.browser
@pytest.mark.xdist_group("browser")
def test_the_console_page_and_its_3d_view_pass_their_policies(browser, live_server):
    ctx, pg, seen = _open(browser, live_server, "/")
    try:
        pg.wait_for_selector("#arc-S1", timeout=30_000)
        pg.click("#mode-circle")
        pg.click("#use-largest")
        pg.fill("#time-value", "20")
        pg.click("#validate")
        pg.wait_for_selector("#checklist li[data-check='joint_torque']", timeout=60_000)
        assert pg.locator(".plot").count() >= 3
        assert _wait_for_3d(pg, seen, "/viewer") >= 1, seen["sockets"]
        frame = next(f for f in pg.frames if "/viewer/" in f.url)
        frame.wait_for_selector("canvas", timeout=60_000)
        pg.wait_for_timeout(2000)
        assert _violations(pg) == [] and seen["said"] == [], (_violations(pg), seen["said"])
        assert seen["errors"] == [], seen["errors"]
    finally:
        ctx.close()


@pytest.mark.browser
@pytest.mark.xdist_group("browser")
def test_the_mechanism_studio_passes_its_policy(browser, live_server):
    ctx, pg, seen = _open(browser, live_server, "/static/mechanism.html")
    try:
        pg.wait_for_function("window.__mech && window.__mech.ready && window.__mech.state.refreshes >= 1",
                             timeout=30_000)
        assert pg.locator("#mech-plots .uplot").count() == 4
        pg.fill("#hip-a1_mm", "200")
        pg.wait_for_timeout(1500)
        assert _violations(pg) == [] and seen["said"] == [], (_violations(pg), seen["said"])
        assert seen["errors"] == [], seen["errors"]
    finally:
        ctx.close()


@pytest.mark.browser
@pytest.mark.xdist_group("browser")
def test_the_ankle_trainer_and_its_3d_view_pass_their_policies(browser, live_server):
    ctx, pg, seen = _open(browser, live_server, "/static/ankle.html")
    try:
        pg.wait_for_function("window.__ankle && window.__ankle.state.validations >= 1", timeout=60_000)
        assert pg.locator("#ankle-plots .uplot").count() == 4  # k, angles, joints, the lift r(t)
        # the failing-sample legend takes its colours from the style sheet, not style=""
        colours = pg.evaluate("""() => ['mark-unreachable', 'mark-k-low', 'mark-too-fast'].map(
            c => getComputedStyle(document.querySelector('.' + c)).color)""")
        assert colours == ["rgb(90, 0, 0)", "rgb(255, 143, 0)", "rgb(106, 27, 154)"], colours
        assert _wait_for_3d(pg, seen, "/ankle-viewer") >= 1, seen["sockets"]
        frame = next(f for f in pg.frames if "/ankle-viewer/" in f.url)
        frame.wait_for_selector("canvas", timeout=60_000)
        pg.wait_for_timeout(2000)
        assert _violations(pg) == [] and seen["said"] == [], (_violations(pg), seen["said"])
        assert seen["errors"] == [], seen["errors"]
    finally:
        ctx.close()


@pytest.mark.browser
@pytest.mark.xdist_group("browser")
def test_docs_lists_the_operations_with_no_network_but_the_console(browser, live_server):
    """Offline: every request to anything but the console's origin is blocked (and
    recorded); Swagger UI still loads and lists the operations, within its policy."""
    ctx, pg, seen = _open(browser, live_server, "/docs", only_console=True)
    try:
        pg.wait_for_selector(".opblock", timeout=60_000)
        n = pg.locator(".opblock").count()
        assert n >= 40, n
        assert "/api/workspace" in pg.inner_text("#swagger-ui")
        pg.locator(".opblock-summary").first.click()  # an operation opens
        pg.wait_for_selector(".opblock.is-open", timeout=10_000)
        assert seen["elsewhere"] == [], seen["elsewhere"]
        assert _violations(pg) == [] and seen["said"] == [], (_violations(pg), seen["said"])
        assert seen["errors"] == [], seen["errors"]
    finally:
        ctx.close()


@pytest.mark.browser
@pytest.mark.xdist_group("browser")
def test_a_page_elsewhere_cannot_frame_the_console(browser, live_server):
    """A page at another origin that puts a console page in an iframe gets an error page
    in the frame (frame-ancestors 'self'); the same iframe in a page of the console's own
    origin shows it."""
    ctx = browser.new_context()
    try:
        def framer(route):
            route.fulfill(status=200, content_type="text/html",
                          body=f'<iframe id="f" src="{live_server}/static/mechanism.html"></iframe>')

        ctx.route("http://evil.example/**", framer)
        ctx.route(f"{live_server}/framer.html", framer)  # served as if by the console itself
        shown = {}
        for origin in ("http://evil.example", live_server):
            pg = ctx.new_page()
            pg.goto(origin + "/framer.html")
            pg.wait_for_timeout(3000)
            [frame] = [f for f in pg.frames if f is not pg.main_frame]
            try:
                title = frame.evaluate("document.title")
            except Exception:
                title = None
            shown[origin] = (frame.url, title)
            pg.close()
        url, title = shown["http://evil.example"]
        assert url.startswith("chrome-error://") and "Mechanism" not in (title or ""), shown
        url, title = shown[live_server]
        assert url == f"{live_server}/static/mechanism.html" and "Mechanism" in title, shown
    finally:
        ctx.close()
