"""The 3D viewer through the FastAPI origin, and the playback controls.

* ``GET /viewer/`` and ``GET /viewer/{path}``: proxied to viser's own HTTP server
  (loopback, free port); ``GET /viewer`` redirects to ``/viewer/``.
* websocket ``/viewer``: viser's client opens its websocket at the page URL with the
  trailing slash stripped, so the page at ``/viewer/`` connects to ``ws://host/viewer``;
  the route relays it both ways to viser's websocket (:mod:`app.viewer_proxy`).
* ``GET /api/playback`` (state), ``POST /api/playback/pause``, ``/resume``,
  ``/seek`` ``{t_s}`` (422 outside 0..duration_s), ``/speed`` ``{speed}``, ``/loop``
  ``{loop}``, ``/stop``.  These only drive the player (:mod:`app.playback`: every change
  of rate is a ramp checked as played; pause and stop decelerate; a seek moves along the
  path, only from rest).  ``POST /api/playback``, which validates a trajectory and starts
  it, belongs to :mod:`app.routes.playback` (:mod:`app.services.playback` does the work).
  A control the state does not allow (pause while idle, seek while moving, ...) or the
  motion cannot take (loop on an open path) is a 409 whose ``detail`` names the field and why;
  the live channel (``/api/live``) tells every page.

:func:`install_viewer` puts the leg's :class:`app.state.View` on the app's state
(``leg_view``: its scene an :class:`app.scene.OrthosisScene`, or ``None`` with
``settings.enable_viewer`` false; its :class:`app.playback.Player`, always: playback
state works without a 3D view; read as ``state.scene`` / ``state.player``) and includes
this router.  viser starts on first use (the viewer page, its
websocket, or a playback), so apps and tests that never show it open no port.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable
from typing import Any, NoReturn

from fastapi import APIRouter, FastAPI, Request
from pydantic import BaseModel, ConfigDict, Field

from robot.bounds import MAX_SPEED, MIN_SPEED
from robot.errors import InputError

from ..api_errors import ApiError, Conflict
from ..deps import leg_view, state_of, to_leg
from ..errors import STATE_CONFLICT, FieldErrorsOut, PlaybackRefusedOut
from ..playback import PlaybackRefused, PlaybackStateError, Player
from ..responses import FastJSON
from ..scene import OrthosisScene
from ..schemas import DEVICE_FIELD, In, LegIn, Out
from ..services.playback import (
    authorized,
    format_state,
    install_lifecycle,
    install_scene_player,
    leg_accel_limits,
    leg_check,
    redact,
    refusal_409,
    run_gate,
    start_playback,
)
from ..state import app_state
from ..viewer_proxy import add_viewer_proxy, proxy_get, relay_socket

__all__ = ["router", "install_viewer", "start_playback", "proxy_get", "relay_socket",
           "add_viewer_proxy", "add_playback_controls", "install_scene_player", "PlaybackStateOut",
           "SeekIn", "SpeedIn", "LoopIn", "format_state", "leg_check", "leg_accel_limits",
           "refusal_409", "redact", "authorized", "run_gate", "install_lifecycle"]

router = APIRouter(tags=["viewer"])


# -- schemas -----------------------------------------------------------------------------

class PlaybackStateOut(BaseModel):
    state: str = Field(description="idle | playing | pausing | paused | stopping | seeking | finished")
    t_s: float = Field(description="where in the pass the motion is (0..duration_s)")
    duration_s: float = Field(description="one pass of the motion (0 while idle)")
    speed: float = Field(description="the speed factor in force (the rate it plays at once "
                         "any ramp is over)")
    rate: float = Field(0.0, description="the rate now (0 at rest; ramps between)")
    loop: bool
    loopable: bool = Field(False, description="whether this motion may loop (it returns "
                           "to its start at rest)")
    loop_refused: str | None = Field(None, description="why it may not loop")
    cycles_completed: int
    moving: bool = Field(False, description="whether the pose is changing (playing, pausing, "
                         "stopping, seeking)")
    transition: dict[str, Any] | None = Field(None, description="a ramp in progress: kind "
                                              "(start, speed, pause, stop, resume, seek) and "
                                              "ends_in_s")
    seek_target_s: float | None = None
    run_id: int = 0
    what: dict[str, Any] | None = Field(None, description="what plays: kind, description, "
                                        "patient and plan when played from a plan, ...")
    pose: dict[str, Any] | None = Field(None, description="the pose shown now (degrees, mm)")
    rate_hz: float
    viewer: bool = Field(description="whether the 3D view is enabled")


class SeekIn(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)
    t_s: float = Field(..., ge=0, allow_inf_nan=False,
                       description="playback time to jump to, 0..duration_s")


class LoopIn(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)
    loop: bool = Field(..., description="repeat until stopped (only a motion that returns to "
                       "its start at rest)")


class SpeedIn(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)
    speed: float = Field(..., ge=MIN_SPEED, le=MAX_SPEED, allow_inf_nan=False,
                         description="playback speed factor (1 = real time)")


#: POST .../speed: the trajectory fails at that speed (an object; its item's reason is
#: ``speed_refused``), or no ramp to it passes (a list naming ``speed``, ``not_taken``).
SPEED_REFUSED = {409: {"model": PlaybackRefusedOut | FieldErrorsOut,
                       "description": "the trajectory fails at that speed (reason speed_refused, "
                                      "params speed and failed), or no ramp to it passes within "
                                      "the limits (not_taken)"}}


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


_READ_DOC = ("The state of the {what}: ``state`` (idle | playing | pausing | paused | "
             "stopping | seeking | finished), ``t_s``, ``duration_s``, ``speed``, ``rate``, "
             "``loop``, ``cycles_completed``, ``transition``, ``what`` plays and its ``pose``.")


class PlaybackControls:
    """The routes of one player (:func:`add_playback_controls`): each method is a route."""

    def __init__(self, view_of: Callable[[Any], Any], source: str) -> None:
        self.view_of, self.source = view_of, source

    # -- helpers ---------------------------------------------------------------------------

    def player_of(self, request: Request) -> Player:
        return self.view_of(request).player

    def answer(self, request: Request, st: dict) -> FastJSON:
        viewer = self.view_of(request).scene is not None
        return FastJSON(redact(format_state(st, self.source, viewer), request))

    def refused(self, request: Request, control: str, err: ApiError, message: str) -> NoReturn:
        """Tell the live channel, then raise the refusal."""
        hub = state_of(request).live
        if hub is not None:
            viewer = self.view_of(request).scene is not None
            hub.event(self.source, "refused", control=control, message=message, error=err.items[0],
                      state=format_state(self.player_of(request).state(), self.source, viewer))
        raise err

    def conflict(self, request: Request, control: str, e: PlaybackStateError) -> NoReturn:
        self.refused(request, control, _conflict(e), str(e))

    def not_taken(self, request: Request, control: str, e: PlaybackRefused, field: str,
                  value: Any) -> NoReturn:
        msg = f"{control} refused: {e.reason}"
        self.refused(request, control, Conflict(msg, field=field, value=value, reason="not_taken",
                                                allowed="what the motion can take within the limits",
                                                params={"control": control}), msg)

    # -- routes ----------------------------------------------------------------------------

    def read(self, request: Request):
        return self.answer(request, self.player_of(request).state())

    def pause(self, request: Request):
        """Decelerate to rest within the limits, then pause (never a frozen moving pose)."""
        try:
            return self.answer(request, self.player_of(request).pause())
        except PlaybackStateError as e:
            return self.conflict(request, "pause", e)

    def resume(self, request: Request):
        """Ramp up from rest to the speed in force (checked as played)."""
        try:
            return self.answer(request, self.player_of(request).resume())
        except PlaybackStateError as e:
            return self.conflict(request, "resume", e)
        except PlaybackRefused as e:
            return self.not_taken(request, "resume", e, "state", self.player_of(request).state()["state"])

    def seek(self, body: SeekIn, request: Request):
        """Move along the path to ``t_s`` (rest to rest, checked as played), then pause
        there.  Refused while moving: pause first (a seek must not jump the pose)."""
        player = self.player_of(request)
        st = player.state()
        if st["state"] == "idle":
            return self.conflict(request, "seek", PlaybackStateError("seek", "idle", "paused or finished"))
        d = st["duration_s"]
        if not (math.isfinite(body.t_s) and 0.0 <= body.t_s <= d):
            raise InputError("t_s", body.t_s, f"0..{d:g} s (the playing trajectory's duration)",
                             f"t_s = {body.t_s:g} s is outside the trajectory, 0..{d:g} s")
        try:
            return self.answer(request, player.seek(body.t_s))
        except PlaybackStateError as e:
            return self.conflict(request, "seek", e)
        except PlaybackRefused as e:
            return self.not_taken(request, "seek", e, "t_s", body.t_s)
        except ValueError:  # the run changed between the check and the seek
            raise InputError("t_s", body.t_s, f"0..{player.state()['duration_s']:g} s") from None

    def speed(self, body: SpeedIn, request: Request):
        """Change the speed factor.  When the playing trajectory was validated, it is
        validated again as played at the new speed: 409 with the failed checks if it does
        not pass (the speed stays as it was).  While playing the change is a ramp, checked
        as played (409 if none passes)."""
        player = self.player_of(request)
        check = self.view_of(request).speed_check
        now = player.state()
        if check is not None and now["state"] != "idle" and body.speed != now["speed"]:
            no = check(body.speed)
            if no is not None:  # the speed_refused 409 the check made
                self.refused(request, "speed", no, no.msg)
        try:
            return self.answer(request, player.set_speed(body.speed))
        except PlaybackRefused as e:
            return self.not_taken(request, "speed", e, "speed", body.speed)

    def loop(self, body: LoopIn, request: Request):
        """Loop on (only a motion that returns to its start at rest: 409 with why not) or
        off (the run ends at the end of the pass in progress)."""
        try:
            return self.answer(request, self.player_of(request).set_loop(body.loop))
        except PlaybackStateError as e:
            return self.conflict(request, "loop", e)
        except PlaybackRefused as e:
            return self.not_taken(request, "loop", e, "loop", body.loop)

    def stop(self, request: Request):
        """Decelerate to rest within the limits, then idle (at once when at rest)."""
        return self.answer(request, self.player_of(request).stop())


def add_playback_controls(target: APIRouter, prefix: str, view_of: Callable[[Any], Any],
                          tag: str, what: str, source: str) -> None:
    """Register ``GET {prefix}`` (state) and ``POST {prefix}/pause|resume|seek|speed|loop|stop``
    on ``target`` for the player of the view ``view_of(request)``; ``viewer`` in the answers
    says whether its 3D scene exists.  ``what`` names the playback
    in the summaries, ``source`` in the live channel (a refused control is told there)."""
    c = PlaybackControls(view_of, source)
    tags = [tag]
    suffix = prefix.removeprefix("/api/").replace("/", "_")  # read_playback, pause_ankle_playback
    target.add_api_route(prefix, c.read, methods=["GET"], response_model=PlaybackStateOut, tags=tags,
                         name=f"read_{suffix}", summary=f"Read the {what}",
                         description=_READ_DOC.format(what=what))
    for name, fn, extra in (("pause", c.pause, STATE_CONFLICT), ("resume", c.resume, STATE_CONFLICT),
                            ("seek", c.seek, STATE_CONFLICT), ("speed", c.speed, SPEED_REFUSED),
                            ("loop", c.loop, STATE_CONFLICT), ("stop", c.stop, None)):
        target.add_api_route(f"{prefix}/{name}", fn, methods=["POST"], response_model=PlaybackStateOut,
                             tags=tags, responses=extra, name=f"{name}_{suffix}",
                             summary=f"{name.capitalize()} the {what}",
                             description=inspect.cleandoc(fn.__doc__ or ""))


def _conflict(e: PlaybackStateError) -> Conflict:
    return Conflict(str(e), field="state", value=e.state, allowed=e.allowed, reason="state",
                    params={"state": e.state})


add_viewer_proxy(router, "/viewer", lambda r: state_of(r).scene, "scene")
add_playback_controls(router, "/api/playback", leg_view, "playback", "leg playback", "leg")
