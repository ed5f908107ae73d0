"""The ankle trainer in 3D: its own viser scene, proxied, and its player installed.

* ``GET /ankle-viewer/`` and ``/ankle-viewer/{path}``: viser's page of the ankle scene
  (:class:`app.viewer.ankle.AnkleScene`, its own loopback server, started on first use);
  websocket ``/ankle-viewer`` relays to it (as ``/viewer`` does for the orthosis).
* :func:`install_ankle_viewer` puts the ankle's view and player on the app's state; the
  player's routes (``/api/ankle/playback`` and its controls) are in :mod:`app.routes.ankle`
  with every other ``/api/ankle/*`` route (its ``playback_router``).

The two players are independent: a therapist can watch the leg orthosis and the ankle
trainer at once, in two tabs.
"""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, FastAPI

from ..deps import state_of
from ..services.playback import install_scene_player
from ..state import app_state
from ..viewer.ankle import AnkleScene
from ..viewer.proxy import add_viewer_proxy

__all__ = ["router", "install_ankle_viewer"]

router = APIRouter()


def install_ankle_viewer(app: FastAPI, settings: Any = None) -> None:
    """Put the ankle trainer's view on the app's state (``ankle_view``: its scene None with
    ``settings.enable_viewer`` false, its player) and include the viewer's routes.  Call once
    per app, before including :data:`app.routes.ankle.playback_router`."""
    state = app_state(app)
    if state.ankle_view is not None:
        raise RuntimeError("the ankle trainer's view and player are already installed on this app")
    state.ankle_view = install_scene_player(app, settings, AnkleScene, router, source="ankle")


add_viewer_proxy(router, "/ankle-viewer", lambda r: state_of(r).ankle_scene, "ankle_scene")

