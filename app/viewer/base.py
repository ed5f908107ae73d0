"""What every 3D view of the console shares: one ``viser.ViserServer`` on loopback, started
lazily (the first page, websocket or playback that needs it), stopped with the app.

Subclasses draw: :meth:`ViserScene._on_start` runs with the lock held right after the
server exists (camera, GUI, the scene), :meth:`ViserScene._on_stop` when it goes (forget
the handles).  The app proxies the server (:mod:`app.viewer.proxy`), so it never binds
anything but loopback.

The GUI panel is the same for every view (:meth:`ViserScene._build_gui`): its title, a
"view" folder with the camera button (a subclass adds its own controls after it), and the
legend in words; all its words come from the pages' catalogue (``static/i18n/<lang>.json``)
under the view's :attr:`ViserScene.prefix`.  The title and the view folder are the
server's (one for every viewer); the legend folder is each viewer's own (viser's
client-scoped GUI, :meth:`ViserScene._fit_panel_to`): folded on a phone's canvas, open on a
wider one, whoever connects later.  The camera is placed from the subclass's
:meth:`ViserScene._camera_preset`.

viser's own port is no side door: every HTTP request and websocket handshake it gets must
carry :data:`UPSTREAM_HEADER` with this process's secret (:func:`upstream_headers`,
random per process, never sent to a browser), which only the console's proxy adds, after
the console's own checks (token, viewer cookie, Origin, Host).  A local process or a page
in a local browser that connects to viser's port directly gets 403 before any scene
message.  viser 1.1.1 has no option for this: :func:`_guard_viser` wraps the
``process_request`` hook that viser hands to ``websockets.asyncio.server.serve``, and
:meth:`ViserScene.start` refuses to run a server that was not built through it.
"""

from __future__ import annotations

import base64
import contextlib
import contextvars
import functools
import hashlib
import hmac
import inspect
import io
import logging
import math
import re
import secrets
import threading
import types
from dataclasses import dataclass
from http import HTTPStatus
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["Rig", "SceneNode", "ViserScene", "UPSTREAM_HEADER", "upstream_headers", "client_script_hashes",
           "COMPACT_MAX_PX", "AXIS_Y", "wxyz_from_matrix", "legend_items"]

log = logging.getLogger("rehab_console.scene")

#: The header the console's proxy sends to viser's port with :func:`upstream_headers`.
UPSTREAM_HEADER = "X-Rehab-Console-Upstream"
_SECRET = secrets.token_urlsafe(32)
_guard_lock = threading.Lock()
_build_lock = threading.Lock()
_guarded_servers = 0  # how many viser servers were built through the guard

#: A viewer whose 3D canvas is narrower than this (CSS pixels, as its browser reports it in
#: its first camera message) is a phone: the GUI panel's legend starts folded there.
COMPACT_MAX_PX = 640


@dataclass
class _Legend:
    """One viewer's legend folder: client-scoped, so viser shows it to that viewer only."""

    client: Any           # viser's ClientHandle
    compact: bool         # a phone's canvas: the folder starts folded
    folder: Any = None
    markdown: Any = None


#: A viser cylinder (its axis is its z) turned to lie along world y: a rotation about x by
#: -90 deg (wxyz).
AXIS_Y = (math.sqrt(0.5), -math.sqrt(0.5), 0.0, 0.0)


def wxyz_from_matrix(r: np.ndarray) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method)."""
    m = np.asarray(r, dtype=float)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        w, x = 0.25 * s, (m[2, 1] - m[1, 2]) / s
        y, z = (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
        w, x = (m[2, 1] - m[1, 2]) / s, 0.25 * s
        y, z = (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s
    elif m[1, 1] > m[2, 2]:
        s = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
        w, x = (m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s
        y, z = 0.25 * s, (m[1, 2] + m[2, 1]) / s
    else:
        s = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
        w, x = (m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s
        y, z = (m[1, 2] + m[2, 1]) / s, 0.25 * s
    if w < 0:
        w, x, y, z = -w, -x, -y, -z
    return (float(w), float(x), float(y), float(z))


def legend_items(lang: str, prefix: str, keys, **params: Any) -> str:
    """A GUI legend in markdown: one item a line, ``{prefix}.legend.<key>`` of the pages'
    catalogue in ``lang`` (``params`` filled in)."""
    from ..i18n import text

    return "\n" + "".join(f"- {text(lang, f'{prefix}.legend.{k}', **params)}\n" for k in keys)


def upstream_headers() -> dict[str, str]:
    """The headers that let the console's proxy into its own viser servers (and only
    it: the secret is made when the process starts and never leaves it)."""
    return {UPSTREAM_HEADER: _SECRET}


@functools.cache
def client_script_hashes() -> tuple[str, ...]:
    """The Content-Security-Policy hash sources (``sha256-...``) of the inline scripts of
    the page viser serves (its built client, one HTML file): what the 3D views' policy
    allows to run (:func:`app.security.viewer_csp`)."""
    import viser

    page = (Path(viser.__file__).resolve().parent / "client" / "build" / "index.html").read_bytes()
    hashes = []
    for m in re.finditer(rb"<script\b([^>]*)>(.*?)</script>", page, re.S | re.I):
        if re.search(rb"(^|\s)src\s*=", m.group(1)) is None:
            hashes.append("sha256-" + base64.b64encode(hashlib.sha256(m.group(2)).digest()).decode())
    return tuple(hashes)


def _admitted(request) -> bool:
    got = request.headers.get(UPSTREAM_HEADER)
    return got is not None and hmac.compare_digest(got.encode("latin-1", "replace"), _SECRET.encode())


class _Module(types.ModuleType):
    """A stand-in for a module: ``overrides`` first, then the real module's attributes."""

    def __init__(self, real: types.ModuleType, **overrides: Any):
        super().__init__(real.__name__, real.__doc__)
        self.__dict__.update(overrides)
        self._real = real

    def __getattr__(self, name: str) -> Any:
        return getattr(self._real, name)


def _guard_viser() -> None:
    """Make viser's websocket server (``viser.infra._infra``, which calls
    ``websockets.asyncio.server.serve(..., process_request=...)``) refuse every request
    without the upstream secret.  Only viser's module sees the wrapped ``serve``; the
    ``websockets`` package itself is untouched.  Idempotent."""
    import websockets
    import websockets.asyncio.server
    from viser.infra import _infra

    with _guard_lock:
        if isinstance(_infra.websockets, _Module):
            return
        real_serve = websockets.asyncio.server.serve

        def serve(handler, *args, process_request=None, **kwargs):
            inner = process_request

            async def guarded(connection, request):
                if not _admitted(request):
                    return connection.respond(
                        HTTPStatus.FORBIDDEN, "this port serves the Rehab Console's own proxy "
                        "only: open the 3D view through the console's page\n")
                if inner is None:
                    return None
                answer = inner(connection, request)
                return await answer if inspect.isawaitable(answer) else answer

            global _guarded_servers
            _guarded_servers += 1
            return real_serve(handler, *args, process_request=guarded, **kwargs)

        server_module = _Module(websockets.asyncio.server, serve=serve)
        _infra.websockets = _Module(websockets, asyncio=_Module(websockets.asyncio, server=server_module))


@dataclass
class SceneNode:
    """A viser handle and what it is (``cyl`` nodes also take a ``height``)."""

    handle: Any
    kind: str


class Rig:
    """The nodes one drawn machine owns under its root frame ``root`` (a scene-tree path):
    subclasses add them with :meth:`_add` and move them with :meth:`apply_pose`."""

    root: str
    nodes: dict[str, SceneNode]

    def apply_pose(self, pose: dict[str, dict]) -> None:
        """Move nodes by name: ``{"position": ..., "wxyz": ..., "height": ...}`` each (all
        optional); unknown names are ignored."""
        for name, tf in pose.items():
            node = self.nodes.get(name)
            if node is None:
                continue
            h = node.handle
            if "position" in tf:
                h.position = tf["position"]
            if "wxyz" in tf:
                h.wxyz = tf["wxyz"]
            if "height" in tf and node.kind == "cyl":
                h.height = float(tf["height"])

    def remove(self) -> None:
        """Remove the rig: removing its root frame removes every node below it."""
        root = self.nodes.get("root")
        self.nodes.clear()
        if root is not None:
            try:
                root.handle.remove()
            except Exception:
                log.debug("rig %s already removed", self.root)

    def _add(self, key: str, kind: str, handle) -> None:
        self.nodes[key] = SceneNode(handle, kind)


class ViserScene:
    """A lazily started viser server (see the module docstring).

    Args:
        host: bind address of viser's own server (keep loopback: the app proxies it).
        port: 0 picks a free port.
        label: the title viser shows in its panel, fixed; by default (None) the catalogue's
            ``{prefix}.title`` (static/i18n/<lang>.json) in the panel's language.
    """

    #: the catalogue's keys of the panel's words: ``{prefix}.title``, ``.view``, ``.legend``
    #: and the camera button ``{prefix}.{camera_key}`` (its hint ``{...}.hint``)
    prefix = "scene3d"
    camera_key = "side"

    def __init__(self, *, host: str = "127.0.0.1", port: int = 0, label: str | None = None):
        self.host = host
        self._requested_port = int(port)
        self._label = label
        self.title_key = f"{self.prefix}.title"
        self._lock = threading.RLock()
        self._server = None
        self._context: contextvars.Context | None = None
        #: the panel's language ("en" or "zh", :meth:`set_language`)
        self.lang = "en"
        #: pose updates sent to the browsers (one per ``set_pose`` while drawn)
        self.poses_sent = 0
        self._gui_folders: list = []   # the server's folders of the panel: view
        self._gui_camera = None        # the camera button
        #: each connected viewer's legend, by viser's client id (:meth:`_fit_panel_to`)
        self._legends: dict[int, _Legend] = {}

    @property
    def label(self) -> str:
        """The panel's title, in the panel's language (viser's first one, before the
        subclass's ``_build_gui`` sets it again, and the one the logs name)."""
        if self._label is not None:
            return self._label
        from ..i18n import text

        return text(self.lang, self.title_key)

    @property
    def started(self) -> bool:
        return self._server is not None

    @property
    def port(self) -> int | None:
        s = self._server
        return None if s is None else int(s.get_port())

    @property
    def server(self):
        return self._server

    def set_language(self, lang: str) -> bool:
        """Draw the GUI panel in ``lang`` ("en" or "zh"; anything else: English) from now
        on, rebuilding it if it is shown.  The panel is one for every viewer (viser's GUI
        is the server's), so the last page to open the view sets it.  True if it changed."""
        from ..i18n import language

        lang = language(lang)
        with self._lock:
            if lang == self.lang:
                return False
            self.lang = lang
            self._rebuild_gui()
        return True

    def legend_folded(self) -> dict[int, bool]:
        """Whether each connected viewer's legend starts folded, by viser's client id."""
        with self._lock:
            return {cid: e.compact for cid, e in self._legends.items()}

    def _rebuild_gui(self) -> None:
        """Draw the GUI panel again from the state (lock held)."""
        if self._server is not None:
            for folder in self._gui_folders:
                folder.remove()
            self._gui_folders = []
            self._build_gui()

    def _fit_panel_to(self, client) -> None:
        """A viewer has connected (viser calls this once its first camera message, which
        carries the canvas size, has arrived): give it its own legend folder, folded for a
        canvas narrower than :data:`COMPACT_MAX_PX`, open for a wider one (or an unknown
        size).  viser's narrow layout ignores the panel placement commands
        (``main_panel.minimize()`` changes nothing below ~600 px), so folding the legend is
        what shrinks the panel there; the folder is client-scoped, so a phone's fold does
        not fold a desktop's legend, nor the other way round."""
        width = int(client.camera.image_width)
        with self._lock:
            if self._server is None:
                return
            old = self._legends.pop(client.client_id, None)
            if old is not None:
                self._remove_legend(old)
            entry = self._legends[client.client_id] = _Legend(client, 0 < width < COMPACT_MAX_PX)
            self._draw_legend(entry)
        if width > 0:
            self._fit_camera_to(client)

    def _forget_client(self, client) -> None:
        """A viewer has gone: viser drops its client-scoped GUI; forget the handles."""
        with self._lock:
            self._legends.pop(client.client_id, None)

    def _draw_legend(self, entry: _Legend) -> None:
        """(Re)draw one viewer's legend folder in the panel's language (lock held)."""
        from ..i18n import text

        self._remove_legend(entry)
        gui = entry.client.gui
        with gui.add_folder(text(self.lang, f"{self.prefix}.legend"),
                            expand_by_default=not entry.compact) as folder:
            entry.markdown = gui.add_markdown(self.legend_md)
        entry.folder = folder

    @staticmethod
    def _remove_legend(entry: _Legend) -> None:
        folder, entry.folder, entry.markdown = entry.folder, None, None
        if folder is not None:
            with contextlib.suppress(Exception):  # the viewer may be gone meanwhile
                folder.remove()

    def _update_legends(self) -> None:
        """Every viewer's legend says :attr:`legend_md` (after a change of device; lock held)."""
        md = self.legend_md
        for entry in self._legends.values():
            if entry.markdown is not None:
                entry.markdown.content = md

    def _fit_camera_to(self, client) -> None:
        """A connected viewer's camera for its canvas (the subclass's framing; none here)."""

    # -- the panel and the camera ------------------------------------------------------------
    @property
    def legend_md(self) -> str:  # pragma: no cover - subclasses say their legend
        """The GUI legend (markdown, :func:`legend_items`), in the panel's language."""
        return ""

    def _build_view_controls(self, gui) -> None:  # pragma: no cover - subclasses add theirs
        """Add the subclass's controls to the view folder, after the camera button."""

    def _build_gui(self) -> None:
        """Draw the panel (lock held, server running): its title and the view folder (the
        camera button, then :meth:`_build_view_controls`), the server's; then each
        connected viewer's legend folder again, after them."""
        from ..i18n import text

        gui, lang, p = self._server.gui, self.lang, self.prefix
        gui.set_panel_label(self.label)  # (the catalogue's {prefix}.title)
        with gui.add_folder(text(lang, f"{p}.view")) as view:
            camera = gui.add_button(text(lang, f"{p}.{self.camera_key}"),
                                    hint=text(lang, f"{p}.{self.camera_key}.hint"))
            self._build_view_controls(gui)
        self._gui_folders = [view]
        self._gui_camera = camera
        for entry in self._legends.values():
            self._draw_legend(entry)

        @camera.on_click
        def _(event) -> None:
            if event.client is not None:
                with self._lock:
                    if self._server is not None:
                        self._apply_camera_preset(event.client)

    def _camera_preset(self, client=None) -> dict:  # pragma: no cover - subclasses frame
        """``{position, look_at, up, fov_deg}`` (metres, degrees) of the camera: the
        initial one (``client`` None) or ``client``'s for its canvas."""
        raise NotImplementedError

    def _apply_camera_preset(self, client=None) -> None:
        """Place the initial camera (``client`` None: every viewer that connects later) or
        a connected viewer's at :meth:`_camera_preset` (lock held, server running)."""
        preset = self._camera_preset(client)
        cam = self._server.initial_camera if client is None else client.camera
        cam.position = preset["position"]
        cam.look_at = preset["look_at"]
        if client is None:
            cam.up = preset["up"]
        else:
            cam.up_direction = preset["up"]
        cam.fov = math.radians(preset["fov_deg"])

    def start(self) -> int:
        """Start viser (idempotent) and draw the current state; returns its port."""
        with self._lock:
            if self._server is None:
                import viser

                _guard_viser()
                # viser prints a banner with its internal address; users open the
                # console's proxied page instead, so keep it out of the console output
                with _build_lock, contextlib.redirect_stdout(io.StringIO()):
                    before = _guarded_servers  # (one build at a time: the count is this one's)
                    server = viser.ViserServer(host=self.host, port=self._requested_port,
                                               label=self.label, verbose=False)
                    guarded = _guarded_servers > before
                if not guarded:  # viser changed how it serves: fail closed
                    server.stop()
                    raise RuntimeError("viser's server was not built through the upstream guard "
                                       "(app.viewer.base._guard_viser): refusing to serve the 3D view")
                log.info("%s: viser listening on %s:%d (proxied by the console)", self.label,
                         self.host, server.get_port())
                server.gui.configure_theme(show_share_button=False, show_logo=False,
                                           brand_color=(30, 100, 220))
                server.scene.set_up_direction("+z")
                self._server = server
                server.on_client_connect(self._fit_panel_to)
                server.on_client_disconnect(self._forget_client)
                # the request that starts the view (its app's device folder, ...): GUI
                # callbacks run in viser's threads and need it to resolve device ids
                self._context = contextvars.copy_context()
                self._on_start()
            return int(self._server.get_port())

    def stop(self) -> None:
        """Stop viser; the state stays and is drawn again by the next :meth:`start`."""
        with self._lock:
            server, self._server = self._server, None
            self._gui_folders, self._gui_camera = [], None
            self._legends.clear()  # the viewers go with the server
            self._on_stop()
        if server is not None:
            try:
                server.stop()
            except Exception:
                log.exception("%s: viser stop failed", self.label)

    def run_in_context(self, fn, *args):
        """Call ``fn(*args)`` in the context of the request that started the view (from a
        GUI callback, which runs in one of viser's threads)."""
        ctx = self._context.copy() if self._context is not None else contextvars.copy_context()
        return ctx.run(fn, *args)

    def _on_start(self) -> None:  # pragma: no cover - subclasses draw
        pass

    def _on_stop(self) -> None:  # pragma: no cover - subclasses forget their handles
        pass
