"""The 3D viewer through the FastAPI origin, and the playback controls.

* ``GET /viewer/`` and ``GET /viewer/{path}``: proxied to viser's own HTTP server
  (loopback, free port); ``GET /viewer`` redirects to ``/viewer/``.
* websocket ``/viewer``: viser's client opens its websocket at the page URL with the
  trailing slash stripped, so the page at ``/viewer/`` connects to ``ws://host/viewer``;
  the route relays it both ways to viser's websocket (:mod:`app.viewer.proxy`).
* ``GET /api/playback`` (state), ``POST /api/playback/pause``, ``/resume``,
  ``/seek`` ``{t_s}`` (422 outside 0..duration_s), ``/speed`` ``{speed}``, ``/loop``
  ``{loop}``, ``/stop``.  These only drive the player (:mod:`app.viewer.player`: every change
  of rate is a ramp checked as played; pause and stop decelerate; a seek moves along the
  path, only from rest).  ``POST /api/playback``, which validates a trajectory and starts
  it, belongs to :mod:`app.routes.playback` (:mod:`app.services.playback` does the work).
  A control the state does not allow (pause while idle, seek while moving, ...) or the
  motion cannot take (loop on an open path) is a 409 whose ``detail`` names the field and why;
  the live channel (``/api/live``) tells every page.

:func:`install_viewer` puts the leg's :class:`app.state.View` on the app's state
(``leg_view``: its scene an :class:`app.viewer.leg.OrthosisScene`, or ``None`` with
``settings.enable_viewer`` false; its :class:`app.viewer.player.Player`, always: playback
state works without a 3D view; read as ``state.scene`` / ``state.player``) and includes
this router.  viser starts on first use (the viewer page, its
websocket, or a playback), so apps and tests that never show it open no port.
"""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, FastAPI, Request
from pydantic import Field

from ..deps import leg_view, state_of, to_leg
from ..playback_controls import add_playback_controls
from ..responses import FastJSON
from ..schemas import DEVICE_FIELD, In, LegIn, Out
from ..services.playback import install_scene_player
from ..state import app_state
from ..viewer.leg import OrthosisScene
from ..viewer.proxy import add_viewer_proxy

__all__ = ["router", "install_viewer", "PreviewIn", "PreviewOut"]

router = APIRouter(tags=["viewer"])


# -- wiring --------------------------------------------------------------------------------

def install_viewer(app: FastAPI, settings: Any = None) -> None:
    """Create the scene and the player on the app's state and include the viewer routes.

    ``settings.enable_viewer`` (default True when the field is absent) false: no scene
    (``/viewer`` answers 503), the player still runs.  ``settings.viewer_rate_hz``
    (optional) sets the playback rate (default 60).  Call once per app.
    """
    state = app_state(app)
    if state.leg_view is not None:
        raise RuntimeError("the leg's view and player are already installed on this app")
    state.leg_view = install_scene_player(app, settings, OrthosisScene, router, source="leg")


# -- preview and playback controls --------------------------------------------------------

class PreviewIn(In):
    leg: LegIn
    device: str | None = DEVICE_FIELD


class PreviewOut(Out):
    shown: bool = Field(description="whether the 3D view now shows this leg")
    reason: str


@router.post("/api/viewer/preview", response_model=PreviewOut, tags=["viewer"])
def preview_viewer(body: PreviewIn, request: Request):
    """Show this leg at rest in the 3D view, with no trajectory: what the console's form
    holds while nothing plays.  A playing or paused exercise keeps the view (``shown``
    false, with the reason)."""
    leg = to_leg(body.leg, body.device)
    view = leg_view(request)
    scene = view.scene
    if scene is None:
        return FastJSON({"shown": False, "reason": "the 3D viewer is disabled on this server"})
    st = view.player.state()["state"]
    if st not in ("idle", "finished"):
        return FastJSON({"shown": False, "reason": f"an exercise is {st}: the view keeps showing it"})
    changed = scene.preview(leg, leg.device)
    return FastJSON({"shown": True, "reason": "shown" if changed else "already shown"})


add_viewer_proxy(router, "/viewer", lambda r: state_of(r).scene, "scene")
add_playback_controls(router, "/api/playback", leg_view, "playback", "leg playback", "leg")
