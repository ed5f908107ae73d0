"""The ankle trainer's exercises: the request's path and lift in SI, its validation
(:func:`robot.ankle.validation.validate_path`), and playing it on the ankle's player
(:func:`play_ankle`: validated at the speed asked, every transition checked as played,
every later speed change validated again).

Also the REST names of the ankle's robot errors, in one place: :func:`build_rom` puts an
:class:`robot.ankle.exercises.AnkleROM` error under the request's ``rom.``, and
:func:`at_pose` turns an unreachable pose of the kinematics (``psi_rad``, ``theta_rad``,
radians) into the request's ``psi_deg``, ``theta_deg`` in degrees."""

from __future__ import annotations

import math

import numpy as np

from robot import InputError, ankle
from robot.ankle import exercises as ax
from robot.ankle import lift as al
from robot.ankle import validation as av
from robot.ankle.motion import AnkleMotion
from robot.played import check_played_ankle

from ..api_errors import Refused
from ..deps import ankle_view, heavy_work
from ..schemas_ankle import (
    AnkleEllipseIn,
    AnkleFreeformIn,
    AnkleLiftConstantIn,
    AnkleLiftSweepIn,
    AnkleLiftWaypointsIn,
    AnkleLineIn,
    AnklePlaybackRequest,
    AnkleValidateRequest,
)
from ..schemas_design import AnklePoseRequest
from ..viewer.ankle import AnkleScene
from ..viewer.player import PlaybackRefused, PlaybackStateError
from .playback import refusal_409

__all__ = ["build_path", "build_lift", "build_rom", "shows_mm", "validate_request", "play_ankle",
           "describe_exercise", "describe_exercise_code", "at_pose"]

#: the kinematics' SI names of the pose's angles -> the request's
_POSE_FIELDS = {"psi_rad": "psi_deg", "theta_rad": "theta_deg"}


def build_rom(req: AnkleValidateRequest) -> ax.AnkleROM:
    """The request's range of motion (default the task workspace), an error in it named as
    the request names it (``rom.psi_min_deg``)."""
    if not req.rom:
        return ax.DEFAULT_ROM
    try:
        return ax.AnkleROM(**req.rom.model_dump())
    except InputError as e:
        other = e.params.get("max_field")
        if other is None:  # a bound of one field (the schema refuses these first)
            raise e.prefixed("rom") from None
        field, top = f"rom.{e.field}", f"rom.{other}"
        hi = e.params["max"]
        raise InputError(field, e.value, f"< {top} = {hi:g} deg",
                         f"{field} = {e.value:g} deg must be below {top} = {hi:g} deg") from None


def _pose_error(e: InputError) -> InputError:
    """An unreachable pose of :func:`robot.ankle.inverse_kinematics` or
    :func:`robot.ankle.local_index` (radians) as the request names it (degrees)."""
    p = e.params
    if "psi_rad" not in p:
        return e
    where = f"psi_deg = {math.degrees(p['psi_rad']):g}, theta_deg = {math.degrees(p['theta_rad']):g}"
    cause = f"{ankle.limb_names(p['limbs'])} cannot assemble (eq. 8, eq. 5)"
    name, _, index = e.field.partition("[")
    if name == "r":
        return InputError(e.field, e.value,
                          f"{p['r_lo']:.6g} < r < {p['r_hi']:.6g} (units of a1) at {where}",
                          f"the pose r = {p['r']:g}, {where} is unreachable: {cause}")
    return InputError(_POSE_FIELDS[name] + (f"[{index}" if index else ""), math.degrees(e.value),
                      e.allowed, f"no translation reaches {where}: {cause}")


def at_pose(req: AnklePoseRequest, f):
    """``(r, f(design, r, psi_rad, theta_rad))`` at the request's pose (degrees; r default
    the middle of eq. 9's range), ``f`` :func:`robot.ankle.inverse_kinematics` or
    :func:`robot.ankle.local_index`; an unreachable pose is refused with the request's
    names (``psi_deg``, ``theta_deg``, the angles in degrees)."""
    design = ankle.make_design(req.lambdas)
    r = ankle.mid_r(design) if req.r is None else req.r
    try:
        return r, f(design, r, math.radians(req.psi_deg), math.radians(req.theta_deg))
    except InputError as e:
        raise _pose_error(e) from None


def build_path(req: AnkleValidateRequest) -> ax.AnklePath:
    tr = req.trajectory
    hz = req.sample_hz
    if isinstance(tr, AnkleEllipseIn):
        return ax.ellipse_path(tr.center_deg, tr.radii_deg, tr.period_s, cycles=tr.cycles,
                               start_angle_deg=tr.start_angle_deg,
                               direction=1 if tr.direction == "ccw" else -1, ramp_s=tr.ramp_s,
                               sample_hz=hz)
    if isinstance(tr, AnkleLineIn):
        return ax.line_path(tr.start_deg, tr.end_deg, tr.duration_s, cycles=tr.cycles,
                            sample_hz=hz)
    if isinstance(tr, AnkleFreeformIn):
        return ax.freeform_path(tr.waypoints_deg, tr.duration_s, closed=tr.closed,
                                cycles=tr.cycles, sample_hz=hz)
    return ax.samples_path(tr.theta_deg, tr.psi_deg, tr.t_s, sample_hz=hz)


def build_lift(req: AnkleValidateRequest, path: ax.AnklePath) -> al.Lift | None:
    """The request's lift profile on ``path`` (None: no ``lift``, the fixed ``r``)."""
    lf = req.lift
    if lf is None:
        return None
    if req.r is not None:
        raise InputError("r", req.r, "absent when lift is given (lift sets r along the exercise)",
                         "give the lift either as r or as lift, not both")
    if isinstance(lf, AnkleLiftConstantIn):
        return al.constant_lift(lf.r)
    if isinstance(lf, AnkleLiftSweepIn):
        t0 = float(path.t_s[0])
        sweep = al.sweep_lift(lf.r_from, lf.r_to, path.duration_s, back=lf.back, cycles=lf.cycles)
        if path.kind != "samples" or t0 == 0.0:
            return sweep
        # given samples keep their own times: the sweep through them, played as they are
        lift = al.samples_lift(path.t_s, sweep.evaluate(path.t_s - t0)[0])
        return al.Lift("sweep", sweep.spec, lift.offset, lift.scale, lift.traj)
    if isinstance(lf, AnkleLiftWaypointsIn):
        if path.kind != "freeform":
            raise InputError("lift.kind", "waypoints", "'waypoints' with a freeform trajectory",
                             "one r per waypoint needs a drawn (freeform) trajectory")
        return al.waypoints_lift(path.motion[0], lf.r)
    if path.kind != "samples":
        raise InputError("lift.kind", "samples", "'samples' with a samples trajectory",
                         "one r per sample needs a samples trajectory")
    return al.samples_lift(path.t_s, lf.r)


def shows_mm(req: AnkleValidateRequest) -> bool:
    """Whether the answer gives the absolute size (mm): when the request has ``lift`` or
    ``a1_mm`` (today's requests keep today's answers)."""
    return req.lift is not None or "a1_mm" in req.model_fields_set


def validate_request(req: AnkleValidateRequest, speed: float = 1.0):
    """``(design, path, report)`` of a request; ``speed`` checks the path played that many
    times faster (the playback speed factor)."""
    design = ankle.make_design(req.lambdas)
    rom = build_rom(req)
    path = build_path(req)
    lift = build_lift(req, path)
    if lift is not None:
        path = path.with_lift(lift)
    if speed != 1.0:
        path = path.time_scaled(speed)
    rep = av.validate_path(design, path, r=req.r, k_min=req.k_min, rom=rom,
                           max_speed_dps=req.max_speed_dps, max_accel_dps2=req.max_accel_dps2,
                           a1_mm=req.a1_mm, max_lift_speed_mm_s=req.max_lift_speed_mm_s,
                           max_lift_accel_mm_s2=req.max_lift_accel_mm_s2)
    return design, path, rep

def play_ankle(request, req: AnklePlaybackRequest) -> dict:
    """Validate an ankle exercise at ``req.speed``, then play it on the ankle's player
    (shown in its 3D view); the player state.  A path that fails a check never plays (the
    409 with the failed checks and the violations), nor a start the player refuses."""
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
    rom = build_rom(req)
    checks = {"r": req.r if req.lift is None else req.lift.r, "k_min": req.k_min, "rom": rom,
              "max_speed_dps": req.max_speed_dps, "max_accel_dps2": req.max_accel_dps2}

    def check(played, t0: float, t1: float) -> str | None:
        out = check_played_ankle(design, played, t0, t1, **checks)
        if out is None or out.valid:
            return None
        failed = [c.name for c in out.checks if not c.ok]
        return f"{', '.join(failed)}: " + "; ".join(v.message for v in out.violations[:2])

    view = ankle_view(request)
    scene: AnkleScene | None = view.scene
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
    return st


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


def _refusal_of(rep: av.AnkleReport) -> dict:
    """The refusal object's failed checks, checks and violations."""
    return {"failed": [c.name for c in rep.checks if not c.ok],
            "checks": [c.to_dict() for c in rep.checks],
            "violations": [v.to_dict() for v in rep.violations[:20]]}


def _refused(rep: av.AnkleReport, speed: float) -> Refused:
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
