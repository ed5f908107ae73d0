"""The ankle trainer in 3D: its own viser scene, proxied, and its own player.

* ``GET /ankle-viewer/`` and ``/ankle-viewer/{path}``: viser's page of the ankle scene
  (:class:`app.ankle_scene.AnkleScene`, its own loopback server, started on first use);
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

import math
from typing import Any

import numpy as np
from fastapi import APIRouter, FastAPI, Request
from pydantic import Field

from robot import InputError
from robot.ankle import trainer as at
from robot.ankle.motion import AnkleMotion
from robot.bounds import MAX_SPEED, MIN_SPEED
from robot.played import check_played_ankle

from ..ankle_scene import AnkleScene
from ..api_errors import Refused
from ..deps import ankle_view, heavy_work, state_of
from ..errors import PLAYBACK_REFUSED
from ..playback import PlaybackRefused, PlaybackStateError
from ..responses import FastJSON
from ..state import app_state
from .ankle import AnkleValidateRequest, build_path, validate_request
from .viewer import (
    PlaybackStateOut,
    add_playback_controls,
    add_viewer_proxy,
    format_state,
    install_scene_player,
    refusal_409,
)

__all__ = ["router", "install_ankle_viewer", "AnklePlaybackRequest"]

router = APIRouter()


class AnklePlaybackRequest(AnkleValidateRequest):
    speed: float = Field(1.0, ge=MIN_SPEED, le=MAX_SPEED, allow_inf_nan=False,
                         description="playback speed factor (1 = real time)")
    loop: bool = Field(False, description="repeat until stopped")


def install_ankle_viewer(app: FastAPI, settings: Any = None) -> None:
    """Put the ankle trainer's view on the app's state (``ankle_view``: its scene None with
    ``settings.enable_viewer`` false, its player) and include the routes.  Call once per app."""
    state = app_state(app)
    if state.ankle_view is not None:
        raise RuntimeError("the ankle trainer's view and player are already installed on this app")
    state.ankle_view = install_scene_player(app, settings, AnkleScene, router, source="ankle")


def _scene(request) -> AnkleScene | None:
    return ankle_view(request).scene


add_viewer_proxy(router, "/ankle-viewer", lambda r: state_of(r).ankle_scene, "ankle_scene")


@router.post("/api/ankle/playback", response_model=PlaybackStateOut, tags=["ankle"],
             responses=PLAYBACK_REFUSED)
def create_ankle_playback(req: AnklePlaybackRequest, request: Request):
    """Validate an ankle exercise, then play it in the 3D view of the ankle trainer
    (``/ankle-viewer/``).  A path that fails a check never plays: 409 with the failed
    checks and the violations (422 for malformed input)."""
    if req.lift is not None and req.lift.kind != "constant":
        raise InputError(
            "lift.kind", req.lift.kind, "'constant' (or no lift) to play in 3D",
            "the 3D view plays exercises at a constant lift only (for now); an exercise that "
            "moves the lift is validated by POST /api/ankle/validate and stepped through on "
            "the ankle page")
    with heavy_work():
        design, path, rep = validate_request(req, speed=req.speed)
    if not rep.valid:
        raise _refused(rep, req.speed)
    if req.speed != 1.0:
        path = build_path(req)  # the path's own time (the check ran it time-scaled)
    motion = AnkleMotion.from_path(path)
    rom = at.AnkleROM(**req.rom.model_dump()) if req.rom else at.DEFAULT_ROM
    checks = {"r": req.r if req.lift is None else req.lift.r, "k_min": req.k_min, "rom": rom,
              "max_speed_dps": req.max_speed_dps, "max_accel_dps2": req.max_accel_dps2}

    def check(played, t0: float, t1: float) -> str | None:
        out = check_played_ankle(design, played, t0, t1, **checks)
        if out is None or out.valid:
            return None
        failed = [c.name for c in out.checks if not c.ok]
        return f"{', '.join(failed)}: " + "; ".join(v.message for v in out.violations[:2])

    scene: AnkleScene | None = _scene(request)
    view = ankle_view(request)
    player = view.player

    def show() -> None:  # once the run is accepted, before its first frame
        view.speed_check = lambda speed: _failed_at(req, speed)
        if scene is not None:
            scene.set_design(design, rep.r)
            scene.set_path(np.asarray(path.psi_rad), np.asarray(path.theta_rad))
            scene.start()

    amax = math.radians(req.max_accel_dps2)
    code, params = describe_exercise_code(path.spec, motion.duration_s)
    info = {"kind": path.kind, "description": describe_exercise(path.spec, motion.duration_s),
            "description_code": code, "description_params": params,
            "trajectory": path.spec if path.kind != "samples" else {"kind": "samples", "n": len(path)},
            "duration_s": motion.duration_s, "patient": None, "plan": None,
            "started_from": "page" if request.headers.get("sec-fetch-site") in ("same-origin", "none")
            else "api"}
    try:
        st = player.play(motion, speed=req.speed, loop=req.loop, accel_limits=[amax, amax, math.inf],
                         check=check, info=info, on_start=show)
    except (PlaybackStateError, PlaybackRefused) as e:
        raise refusal_409(e) from None
    return FastJSON(format_state(st, "ankle", scene is not None))


def describe_exercise(spec: dict, duration_s: float) -> str:
    """One line saying what an ankle exercise is (degrees, s)."""
    k = spec.get("kind")
    n = spec.get("cycles", 1)
    times = f" × {n} cycles" if n != 1 else ""
    if k == "ellipse":
        c, r = spec["center_deg"], spec["radii_deg"]
        return (f"ellipse θ {c[0]:g}±{r[0]:g}°, ψ {c[1]:g}±{r[1]:g}°, period {spec['period_s']:g} s"
                f"{times}")
    if k == "line":
        a, b = spec["start_deg"], spec["end_deg"]
        return (f"line (θ {a[0]:g}°, ψ {a[1]:g}°) → (θ {b[0]:g}°, ψ {b[1]:g}°), "
                f"{spec['duration_s']:g} s out and back{times}")
    if k == "freeform":
        return (f"drawn {'closed ' if spec.get('closed') else ''}curve, "
                f"{len(spec['waypoints_deg'])} waypoints, {spec['duration_s']:g} s{times}")
    return f"given samples over {duration_s:g} s"


def describe_exercise_code(spec: dict, duration_s: float) -> tuple[str, dict]:
    """What :func:`describe_exercise` says, as a catalogue code (``what.<code>``, the
    ankle's prefixed ``ankle_``) and its parameters (degrees, s, counts)."""
    k = spec.get("kind")
    n = int(spec.get("cycles", 1))
    if k == "ellipse":
        c, r = spec["center_deg"], spec["radii_deg"]
        return "ankle_ellipse", {"theta_deg": float(c[0]), "theta_r_deg": float(r[0]), "psi_deg": float(c[1]),
                                 "psi_r_deg": float(r[1]), "period_s": float(spec["period_s"]), "cycles": n}
    if k == "line":
        a, b = spec["start_deg"], spec["end_deg"]
        return "ankle_line", {"theta0_deg": float(a[0]), "psi0_deg": float(a[1]), "theta1_deg": float(b[0]),
                              "psi1_deg": float(b[1]), "duration_s": float(spec["duration_s"]), "cycles": n}
    if k == "freeform":
        return ("ankle_freeform_closed" if spec.get("closed") else "ankle_freeform"), {
            "n": len(spec["waypoints_deg"]), "duration_s": float(spec["duration_s"]), "cycles": n}
    return "ankle_samples", {"duration_s": float(duration_s), "cycles": 1}


def _refusal_of(rep: at.AnkleReport) -> dict:
    """The refusal object's failed checks, checks and violations."""
    return {"failed": [c.name for c in rep.checks if not c.ok],
            "checks": [c.to_dict() for c in rep.checks],
            "violations": [v.to_dict() for v in rep.violations[:20]]}


def _refused(rep: at.AnkleReport, speed: float) -> Refused:
    body = _refusal_of(rep)
    at_speed = f" at speed x{speed:g}" if speed != 1.0 else ""
    msg = f"not played: the exercise fails {', '.join(body['failed'])}{at_speed}"
    return Refused(msg, field="trajectory", reason="failed_checks",
                   params={"failed": body["failed"], "speed": speed},
                   refusal={"message": msg, **body})


def _failed_at(req: AnklePlaybackRequest, speed: float) -> Refused | None:
    """The 409 of the playing exercise at another speed factor (reason ``speed_refused``,
    the failed checks as params), or None if it passes."""
    _, _, rep = validate_request(req, speed=speed)
    if rep.valid:
        return None
    body = _refusal_of(rep)
    msg = f"speed x{speed:g} refused: the exercise fails {', '.join(body['failed'])}"
    return Refused(msg, field="speed", value=speed, reason="speed_refused",
                   allowed="a speed the exercise passes every check at",
                   params={"speed": speed, "failed": body["failed"]},
                   refusal={"message": msg, **body})


add_playback_controls(router, "/api/ankle/playback", ankle_view, "ankle trainer",
                      "ankle playback", "ankle")
