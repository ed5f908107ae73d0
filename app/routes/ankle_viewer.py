"""The ankle trainer in 3D: its own viser scene, proxied, and its own player.

* ``GET /ankle-viewer/`` and ``/ankle-viewer/{path}``: viser's page of the ankle scene
  (:class:`app.viewer.ankle.AnkleScene`, its own loopback server, started on first use);
  websocket ``/ankle-viewer`` relays to it (as ``/viewer`` does for the orthosis).
* ``POST /api/ankle/playback``: the body of ``POST /api/ankle/validate`` plus ``speed``
  and ``loop``; validates (ROM, inverse kinematics, k >= k_min) and plays the exercise's
  continuous motion (:class:`robot.ankle.motion.AnkleMotion`) in the 3D view, every
  transition checked as played (:func:`robot.played.check_played_ankle`).  A path that
  fails a check never plays: 409 with the failed checks and the violations.
* ``GET /api/ankle/playback`` and ``POST /api/ankle/playback/pause|resume|seek|speed|loop|stop``:
  the same controls as the leg's player, on the ankle's player.

The two players are independent: a therapist can watch the leg orthosis and the ankle
trainer at once, in two tabs.
"""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, FastAPI, Request

from ..deps import ankle_view, state_of
from ..errors import PLAYBACK_REFUSED
from ..playback_controls import PlaybackStateOut, add_playback_controls
from ..schemas_ankle import AnklePlaybackRequest
from ..services.ankle import describe_exercise, describe_exercise_code, play_ankle  # noqa: F401
from ..services.playback import install_scene_player, state_answer
from ..state import app_state
from ..viewer.ankle import AnkleScene
from ..viewer.proxy import add_viewer_proxy

__all__ = ["router", "install_ankle_viewer", "AnklePlaybackRequest"]

router = APIRouter()


def install_ankle_viewer(app: FastAPI, settings: Any = None) -> None:
    """Put the ankle trainer's view on the app's state (``ankle_view``: its scene None with
    ``settings.enable_viewer`` false, its player) and include the routes.  Call once per app."""
    state = app_state(app)
    if state.ankle_view is not None:
        raise RuntimeError("the ankle trainer's view and player are already installed on this app")
    state.ankle_view = install_scene_player(app, settings, AnkleScene, router, source="ankle")


add_viewer_proxy(router, "/ankle-viewer", lambda r: state_of(r).ankle_scene, "ankle_scene")


@router.post("/api/ankle/playback", response_model=PlaybackStateOut, tags=["ankle"],
             responses=PLAYBACK_REFUSED)
def create_ankle_playback(req: AnklePlaybackRequest, request: Request):
    """Validate an ankle exercise, then play it in the 3D view of the ankle trainer
    (``/ankle-viewer/``).  A path that fails a check never plays: 409 with the failed
    checks and the violations (422 for malformed input)."""
    return state_answer(request, play_ankle(request, req), "ankle")


add_playback_controls(router, "/api/ankle/playback", ankle_view, "ankle trainer",
                      "ankle playback", "ankle")
