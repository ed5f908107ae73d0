"""What every 3D view of the console shares: one ``viser.ViserServer`` on loopback, started
lazily (the first page, websocket or playback that needs it), stopped with the app.

Subclasses draw: :meth:`ViserScene._on_start` runs with the lock held right after the
server exists (camera, GUI, the scene), :meth:`ViserScene._on_stop` when it goes (forget
the handles).  The app proxies the server (``app/routes/viewer.py``), so it never binds
anything but loopback.
"""

from __future__ import annotations

import contextlib
import contextvars
import io
import logging
import threading
from dataclasses import dataclass
from typing import Any

__all__ = ["Rig", "SceneNode", "ViserScene"]

log = logging.getLogger("rehab_console.scene")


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
        label: the title viser shows in its panel.
    """

    def __init__(self, *, host: str = "127.0.0.1", port: int = 0, label: str = "Rehab Console 3D"):
        self.host = host
        self._requested_port = int(port)
        self.label = label
        self._lock = threading.RLock()
        self._server = None
        self._context: contextvars.Context | None = None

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

    def start(self) -> int:
        """Start viser (idempotent) and draw the current state; returns its port."""
        with self._lock:
            if self._server is None:
                import viser

                # viser prints a banner with its internal address; users open the
                # console's proxied page instead, so keep it out of the console output
                with contextlib.redirect_stdout(io.StringIO()):
                    server = viser.ViserServer(host=self.host, port=self._requested_port,
                                               label=self.label, verbose=False)
                log.info("%s: viser listening on %s:%d (proxied by the console)", self.label,
                         self.host, server.get_port())
                server.gui.configure_theme(show_share_button=False, show_logo=False,
                                           brand_color=(30, 100, 220))
                server.scene.set_up_direction("+z")
                self._server = server
                # the request that starts the view (its app's device folder, ...): GUI
                # callbacks run in viser's threads and need it to resolve device ids
                self._context = contextvars.copy_context()
                self._on_start()
            return int(self._server.get_port())

    def stop(self) -> None:
        """Stop viser; the state stays and is drawn again by the next :meth:`start`."""
        with self._lock:
            server, self._server = self._server, None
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
