"""Playing a motion on the leg's player (the service behind ``POST /api/playback`` and
``POST /api/patients/{id}/plans/{plan_id}/play``; the routes only parse and answer).

* :func:`install_scene_player`: one 3D view (:class:`app.state.View`) and its player, its
  routes, their start/stop with the app, the player as a source of the live channel.
* :func:`start_playback`: show and play an already-validated leg motion, with the checks
  every ramp is held to (:func:`leg_check`, :func:`leg_accel_limits`) and the run gate
  (:func:`run_gate`: the player and a run never move at once); :func:`refusal_409` is the
  409 of a start the player refuses.
* :func:`play_trajectory`: THE way a trajectory plays (a request's or a stored plan's):
  validated at the speed asked (409 with the failed checks), played, every later speed
  change validated again.
* :func:`format_state` / :func:`redact` / :func:`state_answer`: a player's state in REST
  units, without the patient for a caller without the token.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable
from typing import Any

import numpy as np
from fastapi import APIRouter, FastAPI, Request

from ..api_errors import Refused
from ..convert import to_request
from ..deps import state_of, store_of
from ..live import live_hub
from ..responses import FastJSON
from ..state import AppState, View
from ..viewer.leg import OrthosisScene
from ..viewer.player import PlaybackRefused, PlaybackStateError, Player
from .plans import profile_leg
from .validation import ankle_of, refusal, speed_refusal, stored_trajectory

__all__ = ["install_scene_player", "install_lifecycle", "format_state", "leg_accel_limits",
           "leg_check", "start_playback", "run_gate", "refusal_409", "authorized", "redact",
           "state_answer", "describe", "describe_code", "play_info", "not_the_plan",
           "play_trajectory"]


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
    """A player's state (:meth:`app.viewer.player.Player.state`) in REST units: the pose in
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


def describe(traj) -> str:
    """One line saying what a trajectory is (mm, s)."""
    d = to_request(traj)
    k = d["kind"]
    n = d.get("cycles", 1)
    times = f" × {n} cycles" if n != 1 else ""
    if k == "circle":
        c = d["center_mm"]
        return (f"circle r {d['radius_mm']:.1f} mm about ({c[0]:.0f}, {c[1]:.0f}) mm, period "
                f"{d['period_s']:g} s{times}")
    if k == "line":
        a, b = d["start_mm"], d["end_mm"]
        return (f"line ({a[0]:.0f}, {a[1]:.0f}) → ({b[0]:.0f}, {b[1]:.0f}) mm, "
                f"{traj.length_m * 1e3:.1f} mm, {d['duration_s']:g} s out and back{times}")
    if k == "freeform":
        return (f"drawn {'closed ' if d['closed'] else ''}curve, {len(d['waypoints_mm'])} waypoints, "
                f"{d['duration_s']:g} s{times}")
    return f"given samples, {len(d['t_s'])} points over {traj.total_duration_s:g} s"


def describe_code(traj) -> tuple[str, dict]:
    """What :func:`describe` says, as a catalogue code (``what.<code>``) and its
    parameters (mm, s, counts; the numbers :func:`describe` rounds), for a page to say
    it in its own language."""
    d = to_request(traj)
    k = d["kind"]
    n = int(d.get("cycles", 1))
    if k == "circle":
        c = d["center_mm"]
        return "circle", {"r_mm": round(float(d["radius_mm"]), 1), "cx_mm": round(float(c[0])),
                          "cy_mm": round(float(c[1])), "period_s": float(d["period_s"]), "cycles": n}
    if k == "line":
        a, b = d["start_mm"], d["end_mm"]
        return "line", {"ax_mm": round(float(a[0])), "ay_mm": round(float(a[1])), "bx_mm": round(float(b[0])),
                        "by_mm": round(float(b[1])), "length_mm": round(traj.length_m * 1e3, 1),
                        "duration_s": float(d["duration_s"]), "cycles": n}
    if k == "freeform":
        return ("freeform_closed" if d["closed"] else "freeform"), {
            "n": len(d["waypoints_mm"]), "duration_s": float(d["duration_s"]), "cycles": n}
    return "samples", {"n": len(d["t_s"]), "duration_s": float(traj.total_duration_s), "cycles": 1}


def play_info(request: Request, traj, leg: dict, device: str, *, limits=None, patient_id=None,
              plan_id=None, plan=None) -> dict:
    """``what`` plays: kind, description, the leg, device, trajectory and limits (REST
    units), who started it (a page of this console or a program), and the patient and plan
    when it plays one."""
    site = request.headers.get("sec-fetch-site")
    code, params = describe_code(traj)
    info = {"kind": traj.kind, "description": describe(traj), "description_code": code,
            "description_params": params, "device": device,
            "leg": dict(leg), "trajectory": _small(to_request(traj)),
            "limits": limits.model_dump(exclude_none=True) if hasattr(limits, "model_dump") else limits,
            "duration_s": traj.total_duration_s,
            "started_from": "page" if site in ("same-origin", "none") else "api",
            "patient": None, "plan": None}
    store = store_of(request)
    try:
        if plan is None and plan_id is not None and store is not None:
            plan = store.get_plan(plan_id, patient_id=patient_id)
        if plan is not None:
            info["plan"] = {"id": plan.id, "name": plan.name}
            patient_id = plan.patient_id
        if patient_id is not None and store is not None:
            p = store.get_patient(patient_id)
            info["patient"] = {"id": p.id, "code": p.code}
    except Exception:  # an unknown id: the playback still says what plays
        pass
    return info


def _small(d: dict) -> dict:
    """A trajectory for the live channel: given samples are summarised, not repeated."""
    if d.get("kind") == "samples":
        return {"kind": "samples", "n": len(d["t_s"])}
    return d


def not_the_plan(store: Any, req: Any, leg: Any, traj: Any) -> Refused | None:
    """With ``plan_id`` the playback is recorded as a session of that plan: it must be
    that plan (its trajectory and limits, on its patient's current profile), current and
    valid.  A 409 saying what differs, else None (404 for an unknown plan or patient)."""
    plan = store.get_plan(req.plan_id, patient_id=req.patient_id)
    why, reason = None, "conflict"
    if plan.stale:
        why, reason = "the patient's profile changed since this plan was validated: revalidate it", "stale"
    elif not plan.valid:
        why, reason = "this plan did not pass validation", "failed_checks"
    elif ankle_of(plan.trajectory) != ankle_of(req.trajectory):
        why = "the ankle profile is not the plan's"
    elif not _same(to_request(stored_trajectory(plan.trajectory)[0]), to_request(traj)):
        why = ("the trajectory is not the plan's (to play a stored plan: "
               "POST /api/patients/{id}/plans/{plan_id}/play)")
    elif profile_leg(store.patient_profile(plan.patient_id)) != leg:
        why = "the leg or device is not the patient's stored profile"
    elif (plan.limits or None) != (req.limits.model_dump(exclude_none=True) if req.limits else None):
        why = "the limits are not the plan's"
    if why is None:
        return None
    msg = f"not played as plan {req.plan_id}: {why}"
    return Refused(msg, field="plan_id", value=req.plan_id, reason=reason,
                   refusal={"message": msg, "stale": bool(plan.stale)})


def _same(a, b) -> bool:
    """Equal, numbers within round-off (a stored plan went through JSON and unit changes)."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)
    return a == b


def play_trajectory(request: Any, leg: Any, traj: Any, lim: Any, *, ankle: Any = None,
                    speed: float = 1.0, loop: bool = False, info: dict | None = None,
                    validate_at: Callable[[float], Any], rep: Any = None,
                    what: str = "the trajectory") -> dict:
    """Play ``traj`` on ``leg`` (with its ``ankle`` profile) in the leg's view; returns the
    player state.  ``validate_at(speed)`` is its validation played at that speed factor
    (:func:`app.services.validation.validate_trajectory`); ``rep``, when given, is that
    validation at ``speed`` already run.  Nothing plays that does not pass: the 409 with
    the failed checks (``what`` names it in the message); a later speed change is
    validated again (its 409 has reason ``speed_refused``).  A start the player refuses
    (something moving, a run on the device, a ramp or loop not taken) is a 409 too."""
    from robot.motion import TrajectoryMotion

    rep = rep if rep is not None else validate_at(speed)
    duration = traj.total_duration_s
    if not rep.valid:
        raise refusal(rep, duration, speed, what)

    def check_speed(factor: float) -> Refused | None:
        """None if the playing motion passes at ``factor``, else its 409."""
        at = validate_at(factor)
        return None if at.valid else speed_refusal(at, duration, factor, what)

    try:
        return start_playback(state_of(request), TrajectoryMotion(leg, traj, ankle), speed=speed,
                              loop=loop, leg=leg, device=leg.device, points_m=rep.p_m,
                              check_speed=check_speed, limits=lim, info=info)
    except (PlaybackStateError, PlaybackRefused) as e:
        raise refusal_409(e) from None


def state_answer(request: Request, state: dict, source: str = "leg") -> FastJSON:
    """The answer of a started playback: its state in REST units, redacted for a caller
    without the token, as every control's answer is (:func:`redact`)."""
    view = state_of(request).leg_view if source == "leg" else state_of(request).ankle_view
    st = format_state(state, source, view.scene is not None)
    return FastJSON(redact(st, request))
