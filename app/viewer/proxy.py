"""viser's HTTP server and websocket through the FastAPI origin (infrastructure, no route
of its own): :func:`add_viewer_proxy` registers, on a router, a scene's page and assets at
``{path}/`` and its websocket at ``{path}`` (viser's client opens it at the page URL with
the trailing slash stripped), relayed both ways to the scene's loopback server with the
``viser-v<version>`` subprotocol passed through (viser refuses a client without it)."""

from __future__ import annotations

import asyncio
import contextlib
import logging
from collections.abc import Callable
from typing import Any

import httpx
from fastapi import APIRouter, Request, WebSocket
from fastapi.responses import RedirectResponse, Response
from starlette.concurrency import run_in_threadpool
from starlette.websockets import WebSocketDisconnect, WebSocketState

from ..api_errors import BadGateway, Unavailable
from ..deps import state_of
from ..i18n import LANGUAGES
from ..responses import FastJSON
from .base import upstream_headers

__all__ = ["add_viewer_proxy", "proxy_get", "relay_socket"]

log = logging.getLogger("rehab_console.viewer")

_HOP_HEADERS = {"content-type", "content-encoding", "cache-control", "etag", "last-modified"}
_PAGE_CACHE_MAX = 32


def _disabled() -> FastJSON:
    return Unavailable("the 3D viewer is disabled on this server", field="viewer", value=False,
                       allowed="enable_viewer=true", shape="items").response()


def add_viewer_proxy(target: APIRouter, path: str, scene_of: Callable[[Any], Any], name: str) -> None:
    """Serve the viser server of the scene ``scene_of(request)`` at ``{path}/`` (page and assets)
    and ``{path}`` (its websocket, where viser's client opens it: the page URL without the
    trailing slash); ``GET {path}`` redirects to ``{path}/``.  ``name`` prefixes the routes'
    names (``scene_page``, ``ankle_scene_socket``, ...)."""

    async def no_slash(request: Request):
        query = request.url.query
        return RedirectResponse(f"{path}/" + (f"?{query}" if query else ""), status_code=307)

    async def page(request: Request):
        scene = scene_of(request)
        got = await proxy_get(request, "", scene)
        # ?lang=en|zh: the page that opens the view asks for its GUI panel in its language
        lang = request.query_params.get("lang")
        if got.status_code == 200 and lang in LANGUAGES and hasattr(scene, "set_language"):
            await run_in_threadpool(scene.set_language, lang)
        return got

    async def asset(asset_path: str, request: Request):
        return await proxy_get(request, asset_path, scene_of(request))

    async def socket(ws: WebSocket):
        await relay_socket(ws, scene_of(ws))

    target.add_api_route(path, no_slash, methods=["GET"], include_in_schema=False, name=f"{name}_redirect")
    target.add_api_route(f"{path}/", page, methods=["GET"], include_in_schema=False, name=f"{name}_page")
    target.add_api_route(f"{path}/{{asset_path:path}}", asset, methods=["GET"], include_in_schema=False,
                         name=f"{name}_asset")
    target.add_api_websocket_route(path, socket, name=f"{name}_socket")


async def proxy_get(request: Request, path: str, scene: Any) -> Response:
    """GET ``path`` from the viser server of ``scene`` (anything with ``port`` and
    ``start()``; started on first use), cached per scene: viser's page and assets do not
    change while the server runs."""
    if scene is None:
        return _disabled()
    port = scene.port or await run_in_threadpool(scene.start)
    gzip_ok = "gzip" in request.headers.get("accept-encoding", "")
    key = (id(scene), port, path, gzip_ok)
    cache: dict = state_of(request).viewer_page_cache
    hit = cache.get(key)
    if hit is None:
        url = f"http://127.0.0.1:{port}/{path}"
        headers = {"accept-encoding": "gzip" if gzip_ok else "identity", **upstream_headers()}
        try:
            async with httpx.AsyncClient(trust_env=False, timeout=10.0) as client:
                async with client.stream("GET", url, headers=headers) as r:
                    body = b"".join([chunk async for chunk in r.aiter_raw()])
                    hit = (r.status_code, body,
                           {k: v for k, v in r.headers.items() if k.lower() in _HOP_HEADERS})
        except httpx.HTTPError as e:
            log.warning("viewer proxy: %s", e)
            return BadGateway("the 3D viewer did not answer", field="viewer").response()
        if hit[0] == 200 and len(cache) < _PAGE_CACHE_MAX:
            cache[key] = hit
    status, body, headers = hit
    return Response(content=body, status_code=status, headers=headers)


async def relay_socket(ws: WebSocket, scene: Any) -> None:
    """Relay a browser's websocket to the viser server of ``scene``, both ways."""
    if scene is None:
        await ws.close(code=1013, reason="the 3D viewer is disabled")
        return
    import websockets
    from websockets.asyncio.client import connect

    port = scene.port or await run_in_threadpool(scene.start)
    offered = list(ws.scope.get("subprotocols") or [])
    proto = next((p for p in offered if p.startswith("viser-v")), None)
    try:
        upstream = await connect(
            f"ws://127.0.0.1:{port}", subprotocols=[proto] if proto else None,
            additional_headers=upstream_headers(),  # viser's port lets in only this proxy
            compression=None, max_size=None, proxy=None, open_timeout=10,
            ping_interval=None, max_queue=None, write_limit=2 ** 20)
    except (TimeoutError, OSError, websockets.exceptions.WebSocketException) as e:
        log.warning("viewer websocket: upstream refused: %s", e)
        await ws.close(code=1011, reason="the 3D viewer did not answer")
        return
    await ws.accept(subprotocol=upstream.subprotocol or proto)

    async def downstream() -> None:  # viser -> browser
        try:
            async for message in upstream:
                if isinstance(message, bytes):
                    await ws.send_bytes(message)
                else:
                    await ws.send_text(message)
        except websockets.exceptions.ConnectionClosed:
            pass

    async def upstream_pump() -> None:  # browser -> viser
        while True:
            msg = await ws.receive()
            if msg["type"] == "websocket.disconnect":
                return
            data = msg.get("bytes")
            if data is None:
                data = msg.get("text")
            if data is not None:
                await upstream.send(data)

    tasks = [asyncio.create_task(downstream()), asyncio.create_task(upstream_pump())]
    try:
        await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
    finally:
        for t in tasks:
            t.cancel()
        for t in tasks:
            with contextlib.suppress(asyncio.CancelledError, WebSocketDisconnect, RuntimeError,
                                     websockets.exceptions.ConnectionClosed, OSError):
                await t
        code = upstream.close_code
        reason = upstream.close_reason or ""
        with contextlib.suppress(Exception):
            await upstream.close()
        if ws.client_state == WebSocketState.CONNECTED:
            with contextlib.suppress(Exception):
                await ws.close(code=code if code and code not in (1005, 1006) else 1000,
                               reason=reason[:120])
