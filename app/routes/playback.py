from __future__ import annotations

import math

from fastapi import APIRouter, Request

from ..errors import PLAYBACK_REFUSED
from ..responses import FastJSON
from ..schemas import PlaybackRequest
from .validation import refusal, run_validation
from .viewer import start_playback

router = APIRouter(prefix="/api", tags=["playback"])


@router.post("/playback", responses=PLAYBACK_REFUSED)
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
            return mismatch
    if not rep.valid:
        return refusal(rep, traj.total_duration_s, req.speed)
    state = start_playback(request.app.state, {"t_s": rep.t_s * req.speed, "hip_rad": rep.hip_rad,
                                               "knee_rad": rep.knee_rad, "points_m": rep.p_m},
                           speed=req.speed, loop=req.loop, leg=leg, device=leg.device,
                           check_speed=lambda s: _refused_at(req, s))
    hook = getattr(request.app.state, "on_playback_started", None)
    if hook is not None:
        hook(req, state)
    return FastJSON(state)


def _not_the_plan(req: PlaybackRequest, leg, traj, request: Request) -> FastJSON | None:
    """With ``plan_id`` the playback is recorded as a session of that plan: it must be
    that plan (its trajectory and limits, on its patient's current profile), current and
    valid.  A 409 saying what differs, else None (404 for an unknown plan or patient)."""
    from robot.plans.trajectory import from_request

    from .patients import profile_leg

    store = request.app.state.store
    plan = store.get_plan(req.plan_id, patient_id=req.patient_id)
    why = None
    if plan.stale:
        why = "the patient's profile changed since this plan was validated: revalidate it"
    elif not plan.valid:
        why = "this plan did not pass validation"
    elif not _same(from_request(plan.trajectory).to_request(), traj.to_request()):
        why = ("the trajectory is not the plan's (to play a stored plan: "
               "POST /api/patients/{id}/plans/{plan_id}/play)")
    elif profile_leg(store.patient_profile(plan.patient_id)) != leg:
        why = "the leg or device is not the patient's stored profile"
    elif (plan.limits or None) != (req.limits.model_dump(exclude_none=True) if req.limits else None):
        why = "the limits are not the plan's"
    if why is None:
        return None
    return FastJSON({"detail": {"message": f"not played as plan {req.plan_id}: {why}",
                                "stale": bool(plan.stale)}}, status_code=409)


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
    return None if rep.valid else refusal(rep, traj.total_duration_s, speed)
