"""A patient's stored plans: validated on save against the stored profile, marked stale
when the profile changes, revalidated on demand; playing a plan records a session."""

from __future__ import annotations

from datetime import UTC, datetime

from fastapi import APIRouter, Request, Response

from robot.plans.trajectory import from_request
from robot.validation import validate

from ..errors import PLAYBACK_REFUSED
from ..responses import FastJSON
from ..store_schemas import PlanIn, PlanOut
from .patients import _NOT_FOUND, PatientId, StoreDep, plan_payload, profile_leg, save_plan
from .validation import limits_of, refusal, report_payload, trajectory_of
from .viewer import start_playback

router = APIRouter(tags=["patients"])


def _check(traj, limits):
    def run(leg):
        rep = validate(leg, traj.sample(100.0), limits_of(leg, limits))
        return report_payload(rep, traj.total_duration_s, include_samples=False)
    return run


@router.post("/api/patients/{patient_id}/plans", status_code=201, response_model=PlanOut,
             operation_id="create_plan", responses=_NOT_FOUND)
def create_plan(patient_id: PatientId, req: PlanIn, store: StoreDep):
    """Validate the plan against the patient's stored profile and keep it with its result."""
    traj = trajectory_of(req.trajectory)
    return FastJSON(save_plan(store, patient_id, name=req.name,
                              trajectory=req.trajectory.model_dump(exclude_none=True),
                              limits=req.limits.model_dump(exclude_none=True) if req.limits else None,
                              validate=_check(traj, req.limits)), status_code=201)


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
def delete_plan(patient_id: PatientId, plan_id: PatientId, store: StoreDep):
    """Delete a plan; the sessions played from it stay in the history."""
    store.delete_plan(plan_id, patient_id=patient_id)
    return Response(status_code=204)


@router.post("/api/patients/{patient_id}/plans/{plan_id}/revalidate", response_model=PlanOut,
             operation_id="revalidate_plan", responses=_NOT_FOUND)
def revalidate_plan(patient_id: PatientId, plan_id: PatientId, store: StoreDep):
    """Validate a stored plan again against the patient's current profile (clears stale)."""
    plan = store.get_plan(plan_id, patient_id=patient_id)
    profile = store.patient_profile(patient_id)
    traj = from_request(plan.trajectory)
    from ..schemas import LimitsIn

    limits = LimitsIn.model_validate(plan.limits) if plan.limits else None
    report = _check(traj, limits)(profile_leg(profile))
    return FastJSON(plan_payload(store.revalidate_plan(
        plan_id, valid=bool(report["valid"]), validation=report, profile=profile,
        patient_id=patient_id)))


@router.post("/api/patients/{patient_id}/plans/{plan_id}/play", operation_id="play_plan",
             responses=_NOT_FOUND | PLAYBACK_REFUSED)
def play_plan(patient_id: PatientId, plan_id: PatientId, store: StoreDep, request: Request,
              speed: float = 1.0, loop: bool = False):
    """Play a stored plan: refused (409) while it is stale or invalid; records a session."""
    plan = store.get_plan(plan_id, patient_id=patient_id)
    if plan.stale:
        return FastJSON({"detail": {"message": "the patient's profile changed since this plan was "
                                    "validated: revalidate it before it plays", "stale": True}},
                        status_code=409)
    if not plan.valid:
        return FastJSON({"detail": {"message": "this plan did not pass validation", "stale": False}},
                        status_code=409)
    if not 0 < speed <= 10:
        from robot import InputError

        raise InputError("speed", speed, "0 < speed <= 10")
    leg = profile_leg(store.patient_profile(patient_id))
    traj = from_request(plan.trajectory)
    from ..schemas import LimitsIn

    limits = LimitsIn.model_validate(plan.limits) if plan.limits else None
    lim = limits_of(leg, limits)

    def at_speed(factor: float):
        """None if the plan passes played at ``factor``, else the 409 (device files and
        the speed factor can change what passes)."""
        rep = validate(leg, traj.sample(100.0).time_scaled(factor), lim)
        return rep, (None if rep.valid else refusal(rep, traj.total_duration_s, factor, "the plan"))

    rep, refused = at_speed(speed)
    if refused is not None:
        return refused
    state = start_playback(request.app.state, {"t_s": rep.t_s * speed, "hip_rad": rep.hip_rad,
                                               "knee_rad": rep.knee_rad, "points_m": rep.p_m},
                           speed=speed, loop=loop, leg=leg, device=leg.device,
                           check_speed=lambda factor: at_speed(factor)[1])
    record_session_start(request.app, plan_id)
    return FastJSON(state)


def record_session_start(app, plan_id: int) -> None:
    """Open a session record now; the player's finish listener closes it."""
    store = app.state.store
    session = store.start_session(plan_id, started_at=datetime.now(UTC))
    app.state.open_session = session.id


def install_session_recording(app) -> None:
    """Close the open session when the player finishes or is stopped."""
    player = app.state.player

    def finished(cycles_completed: int, stopped_early: bool) -> None:
        sid = getattr(app.state, "open_session", None)
        if sid is None:
            return
        app.state.open_session = None
        try:
            app.state.store.finish_session(sid, cycles_completed=cycles_completed,
                                           stopped_early=stopped_early, ended_at=datetime.now(UTC))
        except Exception:  # pragma: no cover - never break the player thread
            import logging

            logging.getLogger("rehab_console.store").exception("could not close session %s", sid)

    player.add_finish_listener(finished)

    def on_started(req, state) -> None:
        """POST /api/playback with a plan_id records a session too."""
        if getattr(req, "plan_id", None):
            try:
                record_session_start(app, req.plan_id)
            except Exception:
                app.state.open_session = None

    app.state.on_playback_started = on_started
