"""The controls of a player as routes (``GET {prefix}`` and ``POST
{prefix}/pause|resume|seek|speed|loop|stop``), registered by :func:`add_playback_controls`
on the leg's router (``/api/playback``) and the ankle trainer's (``/api/ankle/playback``).
They only drive the player (:mod:`app.viewer.player`: every change of rate is a ramp checked as
played; pause and stop decelerate; a seek moves along the path, only from rest); a control
the state does not allow or the motion cannot take is a 409 naming the field and why, told
on the live channel too."""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable
from typing import Any, Literal, NoReturn

from fastapi import APIRouter, Request
from pydantic import BaseModel, ConfigDict, Field

from robot.bounds import MAX_SPEED, MIN_SPEED
from robot.errors import InputError

from .api_errors import ApiError, Conflict
from .deps import state_of
from .errors import STATE_CONFLICT, FieldErrorsOut, PlaybackRefusedOut
from .responses import FastJSON
from .services.playback import format_state, redact
from .viewer.player import PlaybackRefused, PlaybackStateError, Player

__all__ = ["PlaybackStateOut", "SeekIn", "LoopIn", "SpeedIn", "SPEED_REFUSED", "PlaybackControls",
           "add_playback_controls"]


# -- schemas -----------------------------------------------------------------------------

class TransitionOut(BaseModel):
    kind: str = Field(description="start, speed, pause, stop, resume, seek or 'end of the pass'")
    ends_in_s: float | None = Field(description="time left in the ramp, s; null when open-ended")


class LegPoseOut(BaseModel):
    """The leg's pose shown now."""

    hip_deg: float
    knee_deg: float = Field(description="deg, flexion negative")
    ankle_deg: float
    point_mm: list[float] | None = Field(None, description="the end point [x, y], mm")


class AnklePoseOut(BaseModel):
    """The ankle trainer's plate pose shown now."""

    theta_deg: float = Field(description="plantar/dorsiflexion, deg")
    psi_deg: float = Field(description="inversion/eversion, deg")


class PlayingOut(BaseModel):
    """What plays.  Open beyond the fields below: the leg's also gives ``device``, ``leg``,
    ``trajectory`` (shortened when large) and ``limits`` in REST units, and ``patient`` and
    ``plan`` (``{id, code}``, ``{id, name}``) for a caller with the token; the ankle's its
    exercise as made."""

    model_config = ConfigDict(extra="allow")

    kind: str = Field(description="the trajectory's or exercise's kind")
    description: str = Field(description="what plays, in words (English)")
    description_code: str | None = Field(None, description="the same as a catalogue code")
    description_params: dict[str, Any] | None = Field(None, description="the code's numbers "
                                                      "(open: they differ per code)")
    duration_s: float = Field(description="one pass, s")
    started_from: Literal["page", "api"] = Field(description="a page of this console or a "
                                                 "program")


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
    transition: TransitionOut | None = Field(None, description="a ramp in progress: kind "
                                             "(start, speed, pause, stop, resume, seek) and "
                                             "ends_in_s")
    seek_target_s: float | None = None
    run_id: int = 0
    what: PlayingOut | None = Field(None, description="what plays: kind, description, "
                                    "patient and plan when played from a plan, ...")
    pose: LegPoseOut | AnklePoseOut | None = Field(None, description="the pose shown now "
                                                   "(degrees, mm)")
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


# -- the routes ------------------------------------------------------------------------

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
