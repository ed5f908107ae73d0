"""Access token for remote mode, cross-site and DNS-rebinding refusal, the request-body
size limit, and the security headers of every answer (pure ASGI middleware)."""

from __future__ import annotations

import hashlib
import hmac
import ipaddress
from collections.abc import Callable, Sequence
from urllib.parse import urlsplit

from .api_errors import ApiError, Unauthorized

__all__ = ["BodyLimitMiddleware", "TokenMiddleware", "VIEWER_COOKIE", "PRIVATE_PREFIXES", "cross_site",
           "foreign_host", "is_private", "viewer_cookie_value", "cookie_value", "COOKIE_MAX_BYTES",
           "SecurityHeadersMiddleware", "content_security_policy", "viewer_csp", "PAGE_CSP"]

#: The cookie that lets a browser's 3D viewer open its websocket in remote mode (browsers
#: cannot put an ``Authorization`` header on a websocket, and viser's client drops the
#: page's query string).  ``POST /api/viewer-access`` sets it (HttpOnly, SameSite=Strict).
VIEWER_COOKIE = "rehab_viewer"

#: A ``Cookie`` header longer than this is ignored (not parsed at all): browsers keep a
#: cookie under 4096 bytes, and the console sets one of 77.
COOKIE_MAX_BYTES = 8192

_MUTATING = {"POST", "PUT", "PATCH", "DELETE"}
#: Patient data: in remote mode reading it needs the token too (not only changing it).
PRIVATE_PREFIXES = ("/api/patients", "/api/sessions", "/api/audit", "/api/me", "/api/users")
#: Reachable without a credential when one is required (a login must be possible).
_OPEN_PATHS = {"/api/auth/login", "/api/auth/logout"}
SESSION_COOKIE = "rehab_session"  # app.accounts.SESSION_COOKIE


class BodyLimitMiddleware:
    """Refuse bodies over ``max_bytes`` with 413, with or without Content-Length."""

    def __init__(self, app, max_bytes: int):
        self.app = app
        self.max_bytes = max_bytes

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        limit = self.max_bytes
        for name, value in scope.get("headers", []):
            if name == b"content-length":
                try:
                    if int(value) > limit:
                        return await self._refuse(scope, receive, send)
                except ValueError:
                    pass
        # Read the body here (at most `limit` bytes), then replay it: the app never sees
        # a body over the limit, whether or not the client sent a Content-Length.
        chunks: list[bytes] = []
        seen = 0
        while True:
            message = await receive()
            if message["type"] == "http.disconnect":
                return
            body = message.get("body", b"")
            seen += len(body)
            if seen > limit:
                return await self._refuse(scope, receive, send)
            chunks.append(body)
            if not message.get("more_body", False):
                break
        replayed = False

        async def replay():
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": b"".join(chunks), "more_body": False}
            return await receive()

        await self.app(scope, replay, send)

    async def _refuse(self, scope, receive, send):
        resp = ApiError(f"request body too large; allowed: at most {self.max_bytes} bytes",
                        field="body", allowed=f"at most {self.max_bytes} bytes", reason="too_large",
                        params={"max_bytes": self.max_bytes}, status=413).response()
        await resp(scope, receive, send)


def viewer_cookie_value(token: str | bytes) -> str:
    """What the viewer cookie holds: an HMAC of a fixed label under the token, not the
    token itself, so a cookie that leaks opens the 3D view's websocket and nothing else."""
    key = token.encode() if isinstance(token, str) else token
    return hmac.new(key, b"rehab-console viewer websocket", hashlib.sha256).hexdigest()


def cross_site(scope) -> str | None:
    """Why a browser request comes from another site's page, or None if it does not.

    Browsers say where a request comes from: ``Sec-Fetch-Site`` (anything but
    ``same-origin`` or ``none`` is another origin: another site, or another port of this
    host) and ``Origin`` (compared with ``Host`` when ``Sec-Fetch-Site`` is missing; the
    opaque ``null`` origin of sandboxed and file pages counts as foreign).  Programs that
    send neither (scripts, a robot controller, curl) are not affected.
    """
    site = origin = host = None
    for name, value in scope.get("headers", []):
        if name == b"sec-fetch-site":
            site = value.decode("latin-1").strip().lower()
        elif name == b"origin":
            origin = value.decode("latin-1").strip()
        elif name == b"host":
            host = value.decode("latin-1").strip().lower()
    if site is not None:
        return None if site in ("same-origin", "none") else f"Sec-Fetch-Site: {site}"
    if origin is None:
        return None
    try:
        netloc = urlsplit(origin).netloc.lower()
    except ValueError:
        netloc = ""
    if origin.lower() == "null" or not netloc or netloc != host:
        return f"Origin: {origin}"
    return None


def is_private(path: str) -> bool:
    """Whether ``path`` serves patient data (see :data:`PRIVATE_PREFIXES`)."""
    return any(path == p or path.startswith(p + "/") or path.startswith(p + ".")
               for p in PRIVATE_PREFIXES)


def _loopback_name(host: str) -> bool:
    if host.startswith("["):  # [::1]:8000
        name = host[1:host.find("]")] if "]" in host else host[1:]
    else:
        name = host.rsplit(":", 1)[0] if host.count(":") == 1 else host
    name = name.rstrip(".")
    if name in ("localhost", "::1") or name.endswith(".localhost"):
        return True
    parts = name.split(".")
    return len(parts) == 4 and parts[0] == "127" and all(p.isdigit() and int(p) < 256 for p in parts)


def _host_header(scope) -> str:
    """The Host header, lower case; several are joined with ``, `` (RFC 9112 allows one:
    no loopback name has a comma, so they are refused)."""
    hosts = [value.decode("latin-1").strip().lower()
             for name, value in scope.get("headers", []) if name == b"host"]
    return ", ".join(hosts)


def _on_a_socket(scope) -> bool:
    """Whether the request came in over a network socket (the ASGI server names the local
    address in ``scope["server"]``; an in-process client such as Starlette's TestClient
    names a made-up host, ``testserver``)."""
    server = scope.get("server")
    if not server:
        return False
    try:
        ipaddress.ip_address(str(server[0]))
    except ValueError:
        return False
    return True


def foreign_host(scope, *, every_request: bool = False) -> str | None:
    """Why a request to a loopback console names another host, or None.

    DNS rebinding: a page at ``http://evil.example:8000`` whose name is made to resolve to
    127.0.0.1 reaches a loopback console *as the same origin*, so neither CORS nor
    :func:`cross_site` stops it.  The ``Host`` it sends is still ``evil.example:8000``.
    With ``every_request`` (a console bound to a loopback address), every request that
    came in over a socket must name a loopback host (localhost, 127.x.x.x, [::1], with
    or without the port): curl and a robot controller on the machine send
    ``Host: 127.0.0.1:8000`` and are unaffected.  Without it, only browser requests (with
    ``Origin`` or ``Sec-Fetch-*`` headers) are checked.
    """
    browser = False
    host = _host_header(scope)
    for name, _ in scope.get("headers", []):
        if name == b"origin" or name.startswith(b"sec-fetch-"):
            browser = True
            break
    checked = browser or (every_request and _on_a_socket(scope))
    if not checked or _loopback_name(host):
        return None
    return f"Host: {host or '(none)'}"


class TokenMiddleware:
    """Who may change things: with a token set, mutating routes need
    ``Authorization: Bearer <token>`` (401 otherwise) and the viewer websockets need that
    header or the viewer cookie (:data:`VIEWER_COOKIE`, closed with 4401 / refused with 403
    otherwise); so do the routes of patient data (:data:`PRIVATE_PREFIXES`), reads
    included.  On a console bound to loopback (``loopback``), every request whose Host is
    not a loopback name is refused with 403, and without a token so is any browser
    request through such a name (:func:`foreign_host`, DNS rebinding).
    Always, token or not, a
    mutating request or a websocket that a browser sends from another site's page is
    refused with 403 (:func:`cross_site`): a page elsewhere must not be able to start a
    playback on a console that serves on loopback without a token (a cross-site
    ``fetch(..., {method: "POST", mode: "no-cors"})`` needs no CORS to be sent)."""

    def __init__(self, app, token: str | None, loopback: bool = True, accounts=None,
                 accounts_required: bool = False):
        self.app = app
        self.token = token.encode() if token else None
        self.cookie = viewer_cookie_value(self.token).encode() if self.token else None
        self.loopback = bool(loopback)
        #: app.accounts.Accounts (sessions and API tokens of users), or None
        self.accounts = accounts
        #: every request that changes something or reads patient data needs a credential
        #: (the shared token, a user's API token or a page's session cookie)
        self.required = self.token is not None or bool(accounts_required)

    async def _principal(self, scope):
        """Who sends the request (app.accounts.Principal), or None."""
        from .accounts import SHARED_TOKEN_USER, SINGLE_USER

        bearer = cookie = None
        for name, value in scope.get("headers", []):
            if name == b"authorization" and value[:7].lower() == b"bearer ":
                bearer = value[7:].strip()
            elif name == b"cookie":
                cookie = value
        if bearer is not None:
            if self.token is not None and hmac.compare_digest(bearer, self.token):
                return SHARED_TOKEN_USER
            if self.accounts is not None and bearer.startswith(b"rc_"):
                return await self._resolve(bearer.decode("latin-1"), "api")
            return None
        if cookie is not None:
            session = cookie_value(cookie, SESSION_COOKIE) if self.accounts is not None else None
            if session:
                who = await self._resolve(session, "session")
                if who is not None:
                    return who
            if scope["type"] == "websocket" and self.cookie is not None:
                got = cookie_value(cookie, VIEWER_COOKIE)
                if got is not None and hmac.compare_digest(got.encode(), self.cookie):
                    return SHARED_TOKEN_USER
        return None if self.required else SINGLE_USER

    async def _resolve(self, secret: str, kind: str):
        import anyio.to_thread

        if len(secret) > 200:
            return None
        return await anyio.to_thread.run_sync(self.accounts.resolve, secret, kind)

    async def __call__(self, scope, receive, send):
        if scope["type"] not in ("http", "websocket"):
            return await self.app(scope, receive, send)
        if self.token is None or self.loopback:
            rebound = foreign_host(scope, every_request=self.loopback)
            if rebound is not None:
                return await self._refuse(scope, receive, send, "host", rebound,
                                          "a loopback name: localhost, 127.0.0.1 or [::1]",
                                          f"request through another host name refused ({rebound}): "
                                          "open the console at http://127.0.0.1 or http://localhost")
        path = scope.get("path", "")
        needs = scope["type"] == "websocket" or scope.get("method") in _MUTATING \
            or (self.required and is_private(path))
        principal = await self._principal(scope)
        scope.setdefault("state", {})["principal"] = principal
        if not needs:
            return await self.app(scope, receive, send)
        foreign = cross_site(scope)
        if foreign is not None:
            return await self._refuse(scope, receive, send, "origin", foreign,
                                      "requests from this console's own pages (same origin)",
                                      f"cross-site request refused ({foreign}): open the console's "
                                      "own page to make changes")
        if self.required and principal is None and path not in _OPEN_PATHS:
            if scope["type"] == "websocket":
                await send({"type": "websocket.close", "code": 4401})
                return
            resp = Unauthorized("missing or wrong access token: send "
                                "'Authorization: Bearer <token>' (or sign in: POST /api/auth/login)",
                                field="token", headers={"WWW-Authenticate": "Bearer"}).response()
            return await resp(scope, receive, send)
        return await self.app(scope, receive, send)

    @staticmethod
    async def _refuse(scope, receive, send, field: str, value: str, allowed: str, msg: str):
        if scope["type"] == "websocket":
            await send({"type": "websocket.close", "code": 4403})
            return
        resp = ApiError(msg, field=field, value=value, allowed=allowed, reason="cross_site",
                        status=403).response()
        await resp(scope, receive, send)


def cookie_value(header: bytes | str, name: str, *, max_bytes: int = COOKIE_MAX_BYTES) -> str | None:
    """The value of the cookie ``name`` in a ``Cookie`` header, or None.

    One split on ``;`` and one on ``=`` per pair: linear in the header's length, unlike
    ``http.cookies.SimpleCookie`` (quadratic on runs of backslashes and quotes,
    CVE-2024-7592).  A header over ``max_bytes`` is not read at all (None).  The first
    pair with that name wins; surrounding white space and one pair of double quotes are
    dropped (RFC 6265 ``cookie-value``); no escape sequences are decoded.
    """
    if len(header) > max_bytes:
        return None
    text = header.decode("latin-1") if isinstance(header, bytes) else header
    for pair in text.split(";"):
        key, eq, value = pair.partition("=")
        if eq and key.strip() == name:
            value = value.strip()
            if len(value) >= 2 and value[0] == value[-1] == '"':
                value = value[1:-1]
            return value
    return None


# -- response headers: framing and content security policy ------------------------------------

#: The console's own pages (/, /static/*.html, /docs): scripts, styles, images and
#: connections (fetch, websockets) from this origin only, no inline script or style,
#: framed only by this origin's pages.
PAGE_CSP = ("default-src 'self'; script-src 'self'; style-src 'self'; img-src 'self' data:; "
            "font-src 'self'; connect-src 'self'; worker-src 'self'; frame-src 'self'; "
            "frame-ancestors 'self'; base-uri 'none'; form-action 'self'; object-src 'none'")
_PAGE_CSP = PAGE_CSP.encode()
VIEWER_PREFIXES = ("/viewer", "/ankle-viewer")


def viewer_csp(script_hashes: Sequence[str] = ()) -> str:
    """The policy of viser's page (proxied at /viewer/ and /ankle-viewer/, inside the
    pages' iframes).  viser's built client is one HTML file whose inline loader
    decompresses the app (WebAssembly: ``'wasm-unsafe-eval'``) and inserts it as an
    inline module script and an inline ``<style>``: the loader is allowed by its hash
    (``script_hashes``, from viser's file) and what it inserts by ``'strict-dynamic'``;
    no other inline script runs.  One of its WebAssembly modules is bound with
    Emscripten's embind, which builds its call wrappers with ``Function(...)``:
    ``'unsafe-eval'``, in this page only (the console's own pages never allow it).
    It fetches its own ``data:`` URLs (WebAssembly, textures).  Styles need
    ``'unsafe-inline'`` (the inserted sheet, and the style attributes its components
    set)."""
    scripts = " ".join(f"'{h}'" for h in script_hashes)
    return (f"default-src 'self'; script-src {scripts} 'strict-dynamic' 'wasm-unsafe-eval' 'unsafe-eval'; "
            "style-src 'self' 'unsafe-inline'; img-src 'self' data: blob:; font-src 'self' data:; "
            "connect-src 'self' data: blob:; worker-src 'self' blob:; frame-ancestors 'self'; "
            "base-uri 'none'; form-action 'self'; object-src 'none'")


def content_security_policy(path: str, script_hashes: Sequence[str] = ()) -> str:
    """The Content-Security-Policy of the answer to ``path`` (``script_hashes``: those
    of viser's inline loader, for the 3D views)."""
    return viewer_csp(script_hashes) if _is_viewer(path) else PAGE_CSP


def _is_viewer(path: str) -> bool:
    return any(path == p or path.startswith(p + "/") for p in VIEWER_PREFIXES)


class SecurityHeadersMiddleware:
    """Add to every HTTP answer (refusals included) a Content-Security-Policy
    (:func:`content_security_policy`), ``X-Frame-Options: SAMEORIGIN`` (what
    ``frame-ancestors 'self'`` says, for older browsers), ``X-Content-Type-Options:
    nosniff`` and ``Referrer-Policy: same-origin``; headers a route set itself are kept."""

    def __init__(self, app, viewer_script_hashes: Callable[[], Sequence[str]] | Sequence[str] = ()):
        self.app = app
        self._hashes = viewer_script_hashes
        self._viewer: bytes | None = None

    def _policy(self, path: str) -> bytes:
        if not _is_viewer(path):
            return _PAGE_CSP
        if self._viewer is None:  # once (viser's file is read on the first 3D view)
            hashes = self._hashes() if callable(self._hashes) else self._hashes
            self._viewer = viewer_csp(tuple(hashes)).encode()
        return self._viewer

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        extra = [(b"content-security-policy", self._policy(scope.get("path", ""))),
                 (b"x-frame-options", b"SAMEORIGIN"),
                 (b"x-content-type-options", b"nosniff"),
                 (b"referrer-policy", b"same-origin")]

        async def send_with_headers(message):
            if message["type"] == "http.response.start":
                headers = list(message.get("headers", []))
                have = {name.lower() for name, _ in headers}
                headers += [(n, v) for n, v in extra if n not in have]
                message = {**message, "headers": headers}
            await send(message)

        await self.app(scope, receive, send_with_headers)
