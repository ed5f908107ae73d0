from __future__ import annotations

import math

from fastapi import APIRouter, Request

from ..api_errors import Refused
from ..deps import get_store, state_of, store_of
from ..errors import PLAYBACK_REFUSED
from ..playback import PlaybackRefused, PlaybackStateError
from ..responses import FastJSON
from ..schemas import PlaybackRequest
from ..store_schemas import NotFoundOut
from .validation import ankle_of, limits_of, refusal, run_validation, speed_refusal, stored_trajectory
from .viewer import redact, refusal_409, start_playback

router = APIRouter(prefix="/api", tags=["playback"])


@router.post("/playback", responses=PLAYBACK_REFUSED | {
    404: {"model": NotFoundOut, "description": "plan_id names no plan of patient_id"}})
def create_playback(req: PlaybackRequest, request: Request):
    """Validate at the playback speed, then play in the 3D view.  An invalid trajectory
    never plays: the answer is 409 with the failed checks and the violations (422 for
    malformed input).  ``speed`` > 1 plays faster than planned, so it is validated as
    played (joint speeds x speed, accelerations x speed^2); so is a later
    ``POST /api/playback/speed``."""
    leg, traj, rep = run_validation(req, speed=req.speed)
    if req.plan_id is not None:
        mismatch = _not_the_plan(req, leg, traj, request)
        if mismatch is not None:
            raise mismatch
    if not rep.valid:
        raise refusal(rep, traj.total_duration_s, req.speed)
    from robot.motion import TrajectoryMotion

    info = play_info(request, traj, req.leg.model_dump(exclude_none=True), leg.device.id,
                     limits=req.limits, patient_id=req.patient_id, plan_id=req.plan_id)
    try:
        state = start_playback(state_of(request), TrajectoryMotion(leg, traj, ankle_of(req.trajectory)),
                               speed=req.speed,
                               loop=req.loop, leg=leg, device=leg.device, points_m=rep.p_m,
                               check_speed=lambda s: _refused_at(req, s),
                               limits=limits_of(leg, req.limits), info=info)
    except (PlaybackStateError, PlaybackRefused) as e:
        raise refusal_409(e) from None
    hook = state_of(request).on_playback_started
    if hook is not None:
        hook(req, state, request)
    from .viewer import format_state

    return FastJSON(redact(format_state(state, "leg", state_of(request).scene is not None), request))


def describe(traj) -> str:
    """One line saying what a trajectory is (mm, s)."""
    d = traj.to_request()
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
    d = traj.to_request()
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
            "leg": dict(leg), "trajectory": _small(traj.to_request()),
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


def _not_the_plan(req: PlaybackRequest, leg, traj, request: Request) -> FastJSON | None:
    """With ``plan_id`` the playback is recorded as a session of that plan: it must be
    that plan (its trajectory and limits, on its patient's current profile), current and
    valid.  A 409 saying what differs, else None (404 for an unknown plan or patient)."""
    from .patients import profile_leg

    store = get_store(request)
    plan = store.get_plan(req.plan_id, patient_id=req.patient_id)
    why, reason = None, "conflict"
    if plan.stale:
        why, reason = "the patient's profile changed since this plan was validated: revalidate it", "stale"
    elif not plan.valid:
        why, reason = "this plan did not pass validation", "failed_checks"
    elif ankle_of(plan.trajectory) != ankle_of(req.trajectory):
        why = "the ankle profile is not the plan's"
    elif not _same(stored_trajectory(plan.trajectory)[0].to_request(), traj.to_request()):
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


def _refused_at(req: PlaybackRequest, speed: float):
    _, traj, rep = run_validation(req, speed=speed)
    return None if rep.valid else speed_refusal(rep, traj.total_duration_s, speed)
