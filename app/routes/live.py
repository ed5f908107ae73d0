"""``/api/live``: the push channel of what moves (:mod:`app.live`).

* websocket ``/api/live``: ``hello``, then ``state`` messages (both players: ``leg`` and
  ``ankle``, as ``GET /api/playback`` and ``GET /api/ankle/playback`` answer them) at most
  15 per second while something moves and on every change, and ``event`` messages at once
  (a transition, a refused control).  Browsers cannot put a header on a websocket: in
  remote mode the page's viewer cookie (``POST /api/viewer-access``) or an
  ``Authorization`` header lets it in, as for the 3D views.
* ``GET /api/live``: the same state once, for clients that poll.
"""

from __future__ import annotations

from typing import Any, Literal

from fastapi import APIRouter, Request, WebSocket
from pydantic import BaseModel, Field

from ..live import live_hub
from ..playback_controls import PlaybackStateOut
from ..responses import FastJSON
from ..services.playback import redact

__all__ = ["router"]

router = APIRouter(tags=["live"])


class SourceFailedOut(BaseModel):
    """A source whose state could not be read (logged on the server)."""

    state: Literal["unknown"]


class LiveStateOut(BaseModel):
    leg: PlaybackStateOut | SourceFailedOut = Field(description="the leg's player, as GET "
                                                    "/api/playback answers it")
    ankle: PlaybackStateOut | SourceFailedOut = Field(description="the ankle trainer's "
                                                      "player, as GET /api/ankle/playback "
                                                      "answers it")
    #: open for now: the run's state differs by state (idle, running, interrupted ...) and
    #: GET /api/runs/current, which answers the same, has no model yet
    run: dict[str, Any] = Field(description="the run on the orthosis, as GET "
                                "/api/runs/current answers it")


class LiveOut(BaseModel):
    state: LiveStateOut = Field(description="every source's state: `leg` and `ankle` (the "
                                "players) and `run`")
    channel: str = Field(description="where the push channel is (a websocket)")
    state_hz: float = Field(description="most state messages per second while something moves")
    clients: int = Field(description="subscribers connected now")


@router.get("/api/live", response_model=LiveOut)
def read_live(request: Request):
    """What moves now (both players), once; the websocket at the same path pushes it."""
    hub = live_hub(request.app)
    snap = {name: redact(st, request) for name, st in hub.snapshot().items()}
    return FastJSON({"state": snap, "channel": "websocket /api/live", "state_hz": hub.state_hz,
                     "clients": hub.clients})


@router.websocket("/api/live")
async def live_socket(ws: WebSocket):
    await live_hub(ws.app).serve(ws)
