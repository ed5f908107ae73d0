"""viser's own port is not a side door to the 3D views.

The console proxies each 3D view (``/viewer`` for the leg, ``/ankle-viewer`` for the
ankle trainer) to a viser server on a loopback port of its own, after its own checks
(token, viewer cookie, Origin, Host).  Anyone on the machine can connect to that port:
a direct connection, without the per-process secret the proxy adds, must get no page and
no scene message, while the proxied views keep working.
"""

from __future__ import annotations

import asyncio

import httpx
import pytest

from tests.app.test_viewer import decode_frame
from tests.conftest import serve_in_thread

pytestmark = pytest.mark.http

VIEWS = [("/viewer", "scene"), ("/ankle-viewer", "ankle_scene")]


@pytest.fixture(scope="module")
def console(tmp_path_factory):
    from app.main import create_app
    from app.settings import Settings

    app = create_app(Settings(data_dir=tmp_path_factory.mktemp("viser-port")))
    with serve_in_thread(app) as base:
        for path, _ in VIEWS:  # start both viser servers through the proxy
            assert httpx.get(base + path + "/", timeout=60).status_code == 200
        yield app, base


async def _first_messages(url: str, headers: dict | None = None, wait_s: float = 10.0) -> list[dict]:
    """Open a viser websocket at ``url`` and return the scene messages it sends within
    ``wait_s`` (decoded); raises what the connection raises when it is refused."""
    import viser
    from websockets.asyncio.client import connect

    got: list[dict] = []
    async with connect(url, subprotocols=[f"viser-v{viser.__version__}"], compression=None,
                       max_size=None, proxy=None, ping_interval=None, open_timeout=20,
                       additional_headers=headers) as ws:
        loop = asyncio.get_running_loop()
        end = loop.time() + wait_s
        while loop.time() < end and not got:
            try:
                data = await asyncio.wait_for(ws.recv(), timeout=end - loop.time())
            except TimeoutError:
                break
            if isinstance(data, bytes | bytearray):
                got += decode_frame(bytes(data))
    return got


@pytest.mark.parametrize("path, scene_attr", VIEWS, ids=["leg", "ankle"])
def test_viser_port_refuses_a_direct_websocket_and_the_proxied_view_still_streams(console, path, scene_attr):
    from websockets.exceptions import InvalidStatus

    from app.viewer.base import UPSTREAM_HEADER, upstream_headers

    app, base = console
    port = getattr(app.state, scene_attr).port
    assert port and port != int(base.rsplit(":", 1)[1])
    direct = f"ws://127.0.0.1:{port}"
    for headers in (None, {UPSTREAM_HEADER: "guess"}, {UPSTREAM_HEADER: ""},
                    {UPSTREAM_HEADER.lower(): upstream_headers()[UPSTREAM_HEADER][:-1]},
                    {"Origin": base, "Cookie": "rehab_viewer=x"}):
        with pytest.raises(InvalidStatus) as refused:
            asyncio.run(_first_messages(direct, headers))
        assert refused.value.response.status_code == 403, headers
        assert b"proxy only" in refused.value.response.body
    # the console's proxy gets the scene (and so does anything holding the secret: the
    # test itself, in the console's process, shows the refusal above is not a broken port)
    through_proxy = asyncio.run(_first_messages(base.replace("http://", "ws://") + path))
    assert through_proxy, "no scene message through the proxy"
    assert any(m.get("type", "").endswith("Message") for m in through_proxy)
    assert asyncio.run(_first_messages(direct, upstream_headers()))


@pytest.mark.parametrize("path, scene_attr", VIEWS, ids=["leg", "ankle"])
def test_viser_port_serves_no_page_without_the_secret(console, path, scene_attr):
    app, base = console
    port = getattr(app.state, scene_attr).port
    for asset in ("", "index.html", "favicon.svg", "no-such-file"):
        r = httpx.get(f"http://127.0.0.1:{port}/{asset}", timeout=30)
        assert r.status_code == 403 and b"<html" not in r.content.lower(), (asset, r.status_code)
    r = httpx.get(base + path + "/", timeout=30)
    assert r.status_code == 200 and b"<title>Viser</title>" in r.content


def test_the_guard_is_on_viser_only_and_a_server_built_around_it_is_refused(monkeypatch):
    """The wrapped ``serve`` is what viser's module sees; the ``websockets`` package the
    rest of the process uses (uvicorn, the proxy's client) is the real one.  If viser ever
    built its server another way, starting a scene fails instead of serving unguarded."""
    import websockets.asyncio.server
    from viser.infra import _infra

    import app.viewer.base as vs

    vs._guard_viser()
    assert _infra.websockets.asyncio.server.serve is not websockets.asyncio.server.serve
    assert _infra.websockets.exceptions is websockets.exceptions  # the rest passes through
    assert websockets.asyncio.server.serve.__module__ == "websockets.asyncio.server"

    monkeypatch.setattr(_infra, "websockets", websockets)  # as if viser bypassed the guard
    monkeypatch.setattr(vs, "_guard_viser", lambda: None)
    scene = vs.ViserScene(label="unguarded")
    with pytest.raises(RuntimeError, match="not built through the upstream guard"):
        scene.start()
    assert not scene.started


@pytest.mark.browser
@pytest.mark.xdist_group("browser")
def test_a_page_in_the_browser_cannot_open_viser_port_itself(console, browser):
    """A page (here the console's own, which a hostile page could only do worse than) that
    opens viser's port directly gets no connection; the embedded view, through the proxy,
    connects."""
    import viser

    app, base = console
    ctx = browser.new_context(viewport={"width": 1024, "height": 768})
    try:
        pg = ctx.new_page()
        pg.goto(base + "/api/health")
        for path, scene_attr in VIEWS:
            port = getattr(app.state, scene_attr).port
            outcome = pg.evaluate("""([url, proto]) => new Promise(done => {
                const ws = new WebSocket(url, proto);
                ws.binaryType = "arraybuffer";
                let n = 0;
                ws.onmessage = () => { n += 1; };
                ws.onopen = () => setTimeout(() => { done({open: true, n}); ws.close(); }, 3000);
                ws.onerror = () => done({open: false, n});
                setTimeout(() => done({open: ws.readyState === 1, n}), 15000);
            })""", [f"ws://127.0.0.1:{port}", f"viser-v{viser.__version__}"])
            assert outcome == {"open": False, "n": 0}, (path, outcome)
            proxied = pg.evaluate("""([url, proto]) => new Promise(done => {
                const ws = new WebSocket(url, proto);
                ws.binaryType = "arraybuffer";
                ws.onmessage = () => { done({open: true, message: true}); ws.close(); };
                ws.onerror = () => done({open: false, message: false});
                setTimeout(() => done({open: ws.readyState === 1, message: false}), 15000);
            })""", [base.replace("http://", "ws://") + path, f"viser-v{viser.__version__}"])
            assert proxied == {"open": True, "message": True}, (path, proxied)
    finally:
        ctx.close()
