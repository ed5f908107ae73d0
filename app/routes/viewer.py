"""The 3D viewer through the FastAPI origin, and the playback controls.

* ``GET /viewer/`` and ``GET /viewer/{path}``: proxied to viser's own HTTP server
  (loopback, free port); ``GET /viewer`` redirects to ``/viewer/``.
* websocket ``/viewer``: viser's client opens its websocket at the page URL with the
  trailing slash stripped, so the page at ``/viewer/`` connects to ``ws://host/viewer``;
  the route relays it both ways to viser's websocket, passing the ``viser-v<version>``
  subprotocol through (viser refuses a client without it).
* ``GET /api/playback`` (state), ``POST /api/playback/pause``, ``/resume``,
  ``/seek`` ``{t_s}`` (422 outside 0..duration_s), ``/speed`` ``{speed}``, ``/loop``
  ``{loop}``, ``/stop``.  These only drive the player (:mod:`app.playback`: every change
  of rate is a ramp checked as played; pause and stop decelerate; a seek moves along the
  path, only from rest).  ``POST /api/playback``, which validates a trajectory and starts
  it, belongs to the caller of :func:`start_playback`.  A control the state does not
  allow (pause while idle, seek while moving, ...) or the motion cannot take (loop on an
  open path) is a 409 whose ``detail`` names the field and why; the live channel
  (``/api/live``) tells every page.

:func:`install_viewer` puts the leg's :class:`app.state.View` on the app's state
(``leg_view``: its scene an :class:`app.scene.OrthosisScene`, or ``None`` with
``settings.enable_viewer`` false; its :class:`app.playback.Player`, always: playback
state works without a 3D view; read as ``state.scene`` / ``state.player``) and includes
this router.  viser starts on first use (the viewer page, its
websocket, or a playback), so apps and tests that never show it open no port.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
from collections.abc import Callable
from typing import Any, NoReturn

import httpx
import numpy as np
from fastapi import APIRouter, FastAPI, Request, WebSocket
from fastapi.responses import RedirectResponse, Response
from pydantic import BaseModel, ConfigDict, Field
from starlette.concurrency import run_in_threadpool
from starlette.websockets import WebSocketDisconnect, WebSocketState

from robot.bounds import MAX_SPEED, MIN_SPEED
from robot.errors import InputError

from ..api_errors import ApiError, BadGateway, Conflict, Refused, Unavailable
from ..deps import leg_view, state_of, to_leg
from ..errors import STATE_CONFLICT, FieldErrorsOut, PlaybackRefusedOut
from ..i18n import LANGUAGES
from ..live import live_hub
from ..playback import PlaybackRefused, PlaybackStateError, Player
from ..responses import FastJSON
from ..scene import OrthosisScene
from ..schemas import DEVICE_FIELD, In, LegIn, Out
from ..state import AppState, View, app_state
from ..viser_scene import upstream_headers

__all__ = ["router", "install_viewer", "start_playback", "proxy_get", "relay_socket",
           "add_viewer_proxy", "add_playback_controls", "install_scene_player", "PlaybackStateOut",
           "SeekIn", "SpeedIn", "LoopIn", "format_state", "leg_check", "leg_accel_limits",
           "refusal_409", "redact", "authorized", "run_gate"]

log = logging.getLogger("rehab_console.viewer")

router = APIRouter(tags=["viewer"])

_HOP_HEADERS = {"content-type", "content-encoding", "cache-control", "etag", "last-modified"}
_PAGE_CACHE_MAX = 32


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


def install_scene_player(app: FastAPI, settings: Any, make_scene: Any, routes: APIRouter, *,
                         source: str) -> View:
    """One 3D view and its player (the scene None with ``settings.enable_viewer`` false;
    the player always), its routes, their start/stop with the app, and the player as the
    source ``source`` of the live channel (:mod:`app.live`); the :class:`app.state.View`
    to keep on the app's state.  Once per app and view."""
    enabled = bool(getattr(settings, "enable_viewer", True)) if settings is not None else True
    rate = float(getattr(settings, "viewer_rate_hz", 60.0) or 60.0)
    scene = make_scene() if enabled else None
    player = Player(rate_hz=rate)
    if scene is not None:
        player.on_frame = scene.show_frame
    app.include_router(routes)
    install_lifecycle(app, player, scene)
    hub = live_hub(app)
    viewer = scene is not None
    hub.add_source(source, lambda: format_state(player.snapshot(), source, viewer))
    player.add_state_listener(
        lambda event, st: hub.event(source, event, state=format_state(st, source, viewer)))
    return View(scene=scene, player=player)


def format_state(st: dict, source: str, viewer: bool) -> dict:
    """A player's state (:meth:`app.playback.Player.state`) in REST units: the pose in
    degrees (and the leg's end point in mm) instead of radians."""
    out = {k: v for k, v in st.items() if k not in ("q_rad", "point_m")}
    q = st.get("q_rad")
    pose = None
    if q is not None:
        if source == "ankle":
            pose = {"theta_deg": math.degrees(q[0]), "psi_deg": math.degrees(q[1])}
        else:
            pose = {"hip_deg": math.degrees(q[0]), "knee_deg": math.degrees(q[1]),
                    "ankle_deg": math.degrees(q[2])}
            p = st.get("point_m")
            if p is not None:
                pose["point_mm"] = [p[0] * 1e3, p[1] * 1e3]
    out["pose"] = pose
    out["viewer"] = viewer
    return out


def install_lifecycle(app: FastAPI, player: Player, scene: Any) -> None:
    """Stop the player and the scene's viser server when the app shuts down, and reopen the
    player when it starts (again: a test client or an embedding app may restart it)."""

    def _startup() -> None:
        player.reopen()

    def _shutdown() -> None:
        player.close()
        if scene is not None:
            scene.stop()

    app.router.on_startup.append(_startup)
    app.router.on_shutdown.append(_shutdown)


def leg_accel_limits(limits: Any) -> np.ndarray:
    """The joints' acceleration limits (hip, knee, ankle) of :class:`robot.validation.Limits`."""
    return np.array([limits.max_accel_rad_s2[j] for j in ("hip", "knee", "ankle")], dtype=float)


def leg_check(leg: Any, limits: Any):
    """The check of a played stretch of a leg motion (:func:`robot.played.check_played_motion`):
    None when it passes, else what fails (its first violations)."""
    from robot.played import check_played_flexion, check_played_motion

    def check(played, t0: float, t1: float) -> str | None:
        rep = check_played_motion(leg, played, limits, t0, t1, first_failure=True)
        if rep is None or rep.valid:
            # a flexion profile's ankle, which the leg's check does not see
            return check_played_flexion(played, limits, t0, t1)
        words = [v.message for v in rep.violations if v.check != "singularity"][:2]
        return f"{', '.join(rep.failed)}: " + "; ".join(words)

    return check


def start_playback(state: AppState, motion: Any, speed: float = 1.0, loop: bool = False, *,
                   leg: Any = None, device: Any = None, points_m: Any = None,
                   check_speed: Any = None, limits: Any = None, info: dict | None = None) -> dict:
    """Show and play an already-validated leg motion; returns the player state.

    Args:
        state: the app's :class:`app.state.AppState` (``app.state``, :func:`app.deps.state_of`).
        motion: a :class:`robot.motion.TrajectoryMotion` (or any JointMotion of hip, knee
            and ankle) that passed validation at ``speed``.
        speed: ``0 < speed <= 10``; loop: repeat until stopped (refused unless the motion
            returns to its start at rest).
        leg, device: the scene shows this leg on this device first (``leg`` default:
            ``motion.leg``).
        points_m: the trajectory ``(N, 2)`` to draw (default: sampled from the motion).
        check_speed: ``speed -> None`` if the trajectory passes validation played at that
            speed factor, else the 409 to raise (reason ``speed_refused``, field ``speed``);
            ``POST /api/playback/speed`` asks it before changing the speed (None: any speed
            in range is accepted).
        limits: the :class:`robot.validation.Limits` it was validated against: the ramps
            (start, speed, pause, stop, seek) are bounded by its accelerations and checked
            against all of it (default: the device's).
        info: what plays (``what`` in the state).

    Raises:
        PlaybackStateError: something is moving (stop it first).
        PlaybackRefused: the loop or a ramp of the start does not pass.
    """
    from robot.validation import make_limits

    view = state.leg_view
    player: Player = view.player
    leg = leg if leg is not None else getattr(motion, "leg", None)
    lim = limits if limits is not None else (make_limits(leg.device) if leg is not None else None)
    scene: OrthosisScene | None = view.scene

    def show() -> None:  # once the run is accepted, before its first frame
        view.speed_check = check_speed
        if scene is None:
            return
        if leg is not None:
            scene.set_leg(leg, device or leg.device)
        path = points_m
        if path is None:
            d = float(motion.duration_s)
            js = motion.joint_state(np.linspace(0.0, d, int(min(max(d * 50, 200), 20_000))))
            path = js.p_m
        scene.set_trajectory(path)
        scene.start()

    with run_gate(state):
        return player.play(motion, speed=speed, loop=loop,
                           accel_limits=leg_accel_limits(lim) if lim is not None else None,
                           check=leg_check(leg, lim) if leg is not None and lim is not None else None,
                           info=info, on_start=show)


@contextlib.contextmanager
def run_gate(state: AppState):
    """Held while a playback starts: refused (PlaybackStateError) while a run is on the
    device (:mod:`app.runs`: the player and a run never move at once)."""
    runs = state.runs
    if runs is None:
        yield
        return
    with runs.gate:
        if runs.active():
            st = runs.snapshot()["state"]
            raise PlaybackStateError("play", f"run {st}", "no run on the device",
                                     "a run is on the device: stop it first")
        yield


def refusal_409(e: Exception) -> Refused:
    """A play that the player does not start (raise it): ``{"detail": {"message", ...}}``
    (the validation refusal's shape)."""
    if isinstance(e, PlaybackStateError):
        msg = f"not played: {e}"
        return Refused(msg, field="state", value=e.state, reason="state",
                       params={"state": e.state}, refusal={"message": msg, "state": e.state})
    assert isinstance(e, PlaybackRefused)
    msg = f"not played: {e.reason}"
    return Refused(msg, field=e.control, reason="not_taken", params={"control": e.control},
                   refusal={"message": msg, "control": e.control, "reason": e.reason})


def _disabled() -> FastJSON:
    return Unavailable("the 3D viewer is disabled on this server", field="viewer", value=False,
                       allowed="enable_viewer=true", shape="items").response()


# -- viser's page ------------------------------------------------------------------------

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


add_viewer_proxy(router, "/viewer", lambda r: state_of(r).scene, "scene")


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


# -- viser's websocket -------------------------------------------------------------------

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


# -- playback controls ---------------------------------------------------------------------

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


def add_playback_controls(target: APIRouter, prefix: str, view_of: Callable[[Any], View],
                          tag: str, what: str, source: str) -> None:
    """Register ``GET {prefix}`` (state) and ``POST {prefix}/pause|resume|seek|speed|loop|stop``
    on ``target`` for the player of the view ``view_of(request)``; ``viewer`` in the answers
    says whether its 3D scene exists.  ``what`` names the playback
    in the summaries, ``source`` in the live channel (a refused control is told there)."""

    def player_of(request: Request) -> Player:
        return view_of(request).player

    def state(request: Request, st: dict) -> FastJSON:
        viewer = view_of(request).scene is not None
        return FastJSON(redact(format_state(st, source, viewer), request))

    def refused(request: Request, control: str, err: ApiError, message: str) -> NoReturn:
        """Tell the live channel, then raise the refusal."""
        hub = state_of(request).live
        if hub is not None:
            viewer = view_of(request).scene is not None
            hub.event(source, "refused", control=control, message=message, error=err.items[0],
                      state=format_state(player_of(request).state(), source, viewer))
        raise err

    def conflict(request: Request, control: str, e: PlaybackStateError) -> NoReturn:
        refused(request, control, _conflict(e), str(e))

    def not_taken(request: Request, control: str, e: PlaybackRefused, field: str, value: Any) -> NoReturn:
        msg = f"{control} refused: {e.reason}"
        refused(request, control, Conflict(msg, field=field, value=value, reason="not_taken",
                                           allowed="what the motion can take within the limits",
                                           params={"control": control}), msg)

    def read(request: Request):
        return state(request, player_of(request).state())

    read.__doc__ = (f"The state of the {what}: ``state`` (idle | playing | pausing | paused | "
                    "stopping | seeking | finished), ``t_s``, ``duration_s``, ``speed``, ``rate``, "
                    "``loop``, ``cycles_completed``, ``transition``, ``what`` plays and its ``pose``.")

    def pause(request: Request):
        """Decelerate to rest within the limits, then pause (never a frozen moving pose)."""
        try:
            return state(request, player_of(request).pause())
        except PlaybackStateError as e:
            return conflict(request, "pause", e)

    def resume(request: Request):
        """Ramp up from rest to the speed in force (checked as played)."""
        try:
            return state(request, player_of(request).resume())
        except PlaybackStateError as e:
            return conflict(request, "resume", e)
        except PlaybackRefused as e:
            return not_taken(request, "resume", e, "state", player_of(request).state()["state"])

    def seek(body: SeekIn, request: Request):
        """Move along the path to ``t_s`` (rest to rest, checked as played), then pause
        there.  Refused while moving: pause first (a seek must not jump the pose)."""
        player = player_of(request)
        st = player.state()
        if st["state"] == "idle":
            return conflict(request, "seek", PlaybackStateError("seek", "idle", "paused or finished"))
        d = st["duration_s"]
        if not (math.isfinite(body.t_s) and 0.0 <= body.t_s <= d):
            raise InputError("t_s", body.t_s, f"0..{d:g} s (the playing trajectory's duration)",
                             f"t_s = {body.t_s:g} s is outside the trajectory, 0..{d:g} s")
        try:
            return state(request, player.seek(body.t_s))
        except PlaybackStateError as e:
            return conflict(request, "seek", e)
        except PlaybackRefused as e:
            return not_taken(request, "seek", e, "t_s", body.t_s)
        except ValueError:  # the run changed between the check and the seek
            raise InputError("t_s", body.t_s, f"0..{player.state()['duration_s']:g} s") from None

    def speed(body: SpeedIn, request: Request):
        """Change the speed factor.  When the playing trajectory was validated, it is
        validated again as played at the new speed: 409 with the failed checks if it does
        not pass (the speed stays as it was).  While playing the change is a ramp, checked
        as played (409 if none passes)."""
        player = player_of(request)
        check = view_of(request).speed_check
        now = player.state()
        if check is not None and now["state"] != "idle" and body.speed != now["speed"]:
            no = check(body.speed)
            if no is not None:  # the speed_refused 409 the check made
                refused(request, "speed", no, no.msg)
        try:
            return state(request, player.set_speed(body.speed))
        except PlaybackRefused as e:
            return not_taken(request, "speed", e, "speed", body.speed)

    def loop(body: LoopIn, request: Request):
        """Loop on (only a motion that returns to its start at rest: 409 with why not) or
        off (the run ends at the end of the pass in progress)."""
        player = player_of(request)
        try:
            return state(request, player.set_loop(body.loop))
        except PlaybackStateError as e:
            return conflict(request, "loop", e)
        except PlaybackRefused as e:
            return not_taken(request, "loop", e, "loop", body.loop)

    def stop(request: Request):
        """Decelerate to rest within the limits, then idle (at once when at rest)."""
        return state(request, player_of(request).stop())

    tags = [tag]
    suffix = prefix.removeprefix("/api/").replace("/", "_")  # read_playback, pause_ankle_playback
    target.add_api_route(prefix, read, methods=["GET"], response_model=PlaybackStateOut, tags=tags,
                         name=f"read_{suffix}", summary=f"Read the {what}")
    for name, fn, extra in (("pause", pause, STATE_CONFLICT), ("resume", resume, STATE_CONFLICT),
                            ("seek", seek, STATE_CONFLICT), ("speed", speed, SPEED_REFUSED),
                            ("loop", loop, STATE_CONFLICT), ("stop", stop, None)):
        target.add_api_route(f"{prefix}/{name}", fn, methods=["POST"], response_model=PlaybackStateOut,
                             tags=tags, responses=extra, name=f"{name}_{suffix}",
                             summary=f"{name.capitalize()} the {what}")


def _conflict(e: PlaybackStateError) -> Conflict:
    return Conflict(str(e), field="state", value=e.state, allowed=e.allowed, reason="state",
                    params={"state": e.state})


def authorized(request: Any) -> bool:
    """Whether the request may read patient data: no token is set (loopback), or it sends
    ``Authorization: Bearer <token>`` (websockets that got past the middleware are)."""
    import hmac

    token = state_of(request).token
    if not token:
        return True
    if request.scope.get("type") == "websocket":
        return True  # the token middleware let it in: header or viewer cookie
    got = request.headers.get("authorization", "")
    return got[:7].lower() == "bearer " and hmac.compare_digest(got[7:].strip().encode(),
                                                                token.encode())


def redact(st: dict, request: Any) -> dict:
    """Without the token (remote mode) the state says what plays but not for whom."""
    w = st.get("what")
    if not w or authorized(request):
        return st
    return {**st, "what": {k: v for k, v in w.items() if k not in ("patient", "plan", "leg")}}


add_playback_controls(router, "/api/playback", leg_view, "playback", "leg playback", "leg")
