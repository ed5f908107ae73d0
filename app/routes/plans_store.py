"""A patient's stored plans: validated on save against the stored profile, marked stale
when the profile changes, revalidated on demand; playing a plan records a session."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query, Request, Response
from pydantic import Field

from robot.bounds import MAX_SPEED, MIN_SPEED
from robot.errors import InputError

from ..api_errors import Refused
from ..audit import audit_event
from ..deps import StoreDep
from ..errors import PLAYBACK_REFUSED
from ..params import PATIENT_NOT_FOUND as _NOT_FOUND
from ..params import PatientId
from ..playback_controls import PlaybackStateOut
from ..responses import FastJSON
from ..schemas import In
from ..services.plans import plan_check, plan_limits, plan_payload, profile_leg, save_plan
from ..services.playback import play_info, play_trajectory, state_answer
from ..services.sessions import record_session_start
from ..services.validation import ankle_of, limits_of, stored_trajectory, trajectory_of, validate_trajectory
from ..store_schemas import PlanIn, PlanOut

__all__ = ["router", "PlanPlayIn"]

router = APIRouter(tags=["patients"])


@router.post("/api/patients/{patient_id}/plans", status_code=201, response_model=PlanOut,
             operation_id="create_plan", responses=_NOT_FOUND)
def create_plan(patient_id: PatientId, req: PlanIn, store: StoreDep, request: Request):
    """Validate the plan against the patient's stored profile and keep it with its result."""
    traj, ankle = trajectory_of(req.trajectory), ankle_of(req.trajectory)
    return FastJSON(save_plan(store, patient_id, name=req.name,
                              trajectory=req.trajectory.model_dump(exclude_none=True),
                              limits=req.limits.model_dump(exclude_none=True) if req.limits else None,
                              validate=plan_check(traj, req.limits, ankle), audit=audit_event(request)),
                    status_code=201)


@router.get("/api/patients/{patient_id}/plans", response_model=list[PlanOut],
            operation_id="list_plans", responses=_NOT_FOUND)
def list_plans(patient_id: PatientId, store: StoreDep):
    return FastJSON([plan_payload(p) for p in store.list_plans(patient_id)])


@router.get("/api/patients/{patient_id}/plans/{plan_id}", response_model=PlanOut,
            operation_id="read_plan", responses=_NOT_FOUND)
def read_plan(patient_id: PatientId, plan_id: PatientId, store: StoreDep):
    """One plan with its validation result (``stale`` computed now)."""
    return FastJSON(plan_payload(store.get_plan(plan_id, patient_id=patient_id)))


@router.delete("/api/patients/{patient_id}/plans/{plan_id}", status_code=204, response_class=Response,
               operation_id="delete_plan", responses=_NOT_FOUND)
def delete_plan(patient_id: PatientId, plan_id: PatientId, store: StoreDep, request: Request):
    """Delete a plan; the sessions played from it stay in the history."""
    store.delete_plan(plan_id, patient_id=patient_id, audit=audit_event(request))
    return Response(status_code=204)


@router.post("/api/patients/{patient_id}/plans/{plan_id}/revalidate", response_model=PlanOut,
             operation_id="revalidate_plan", responses=_NOT_FOUND)
def revalidate_plan(patient_id: PatientId, plan_id: PatientId, store: StoreDep, request: Request):
    """Validate a stored plan again against the patient's current profile (clears stale)."""
    plan = store.get_plan(plan_id, patient_id=patient_id)
    profile = store.patient_profile(patient_id)
    traj, ankle = stored_trajectory(plan.trajectory)
    report = plan_check(traj, plan_limits(plan.limits), ankle)(profile_leg(profile))
    return FastJSON(plan_payload(store.revalidate_plan(
        plan_id, valid=bool(report["valid"]), validation=report, profile=profile,
        patient_id=patient_id, audit=audit_event(request))))


_IN_BODY = "deprecated: send it in the body"


class PlanPlayIn(In):
    speed: float = Field(1.0, ge=MIN_SPEED, le=MAX_SPEED, allow_inf_nan=False,
                         description="playback speed factor, validated as played")
    loop: bool = Field(False, description="repeat until stopped")


def _play_options(body: PlanPlayIn | None, speed: float | None, loop: bool | None) -> tuple[float, bool]:
    """Speed and loop from the body, else the (deprecated) query; both must agree."""
    if body is None:
        return (1.0 if speed is None else speed), bool(loop)
    fields = body.model_fields_set
    for name, q in (("speed", speed), ("loop", loop)):
        if q is not None and name in fields and getattr(body, name) != q:
            raise InputError(name, q, f"the body's {name} ({getattr(body, name)}), or left out of the query",
                             f"the query's {name} and the body's disagree")
    return (body.speed if "speed" in fields or speed is None else speed,
            body.loop if "loop" in fields or loop is None else loop)


@router.post("/api/patients/{patient_id}/plans/{plan_id}/play", operation_id="play_plan",
             response_model=PlaybackStateOut, responses=_NOT_FOUND | PLAYBACK_REFUSED)
def play_plan(patient_id: PatientId, plan_id: PatientId, store: StoreDep, request: Request,
              body: PlanPlayIn | None = None,
              speed: Annotated[float | None, Query(gt=0, le=10, description=_IN_BODY)] = None,
              loop: Annotated[bool | None, Query(description=_IN_BODY)] = None):
    """Play a stored plan: refused (409) while it is stale or invalid, or when it fails at
    the speed factor; records a session.  Body ``{speed?, loop?}`` (the query parameters of
    the same names still work, and must agree with the body when both are given)."""
    speed, loop = _play_options(body, speed, loop)
    plan = store.get_plan(plan_id, patient_id=patient_id)
    if plan.stale:
        msg = "the patient's profile changed since this plan was validated: revalidate it " \
              "before it plays"
        raise Refused(msg, field="plan_id", value=plan_id, reason="stale",
                      refusal={"message": msg, "stale": True})
    if not plan.valid:
        msg = "this plan did not pass validation"
        raise Refused(msg, field="plan_id", value=plan_id, reason="failed_checks",
                      refusal={"message": msg, "stale": False})
    profile = store.patient_profile(patient_id)
    leg = profile_leg(profile)
    traj, ankle = stored_trajectory(plan.trajectory)
    lim = limits_of(leg, plan_limits(plan.limits))
    info = play_info(request, traj, profile["leg"], profile["device"], limits=plan.limits,
                     patient_id=patient_id, plan=plan)
    # device files and the speed factor can change what passes: validated as it plays
    state = play_trajectory(request, leg, traj, lim, ankle=ankle, speed=speed, loop=loop, info=info,
                            validate_at=lambda f: validate_trajectory(leg, traj, lim, speed=f, ankle=ankle),
                            what="the plan")
    record_session_start(request.app, plan_id, audit=audit_event(request))
    return state_answer(request, state)
