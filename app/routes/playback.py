"""``POST /api/playback``: validate a trajectory at the playback speed, then play it in the
3D view (the work is :func:`app.services.playback.play_trajectory`, the same that plays a
stored plan); the controls of the playing motion are in :mod:`app.routes.viewer`."""

from __future__ import annotations

from fastapi import APIRouter, Request

from ..deps import get_store, state_of
from ..errors import PLAYBACK_REFUSED
from ..playback_controls import PlaybackStateOut
from ..schemas import PlaybackRequest
from ..services.playback import (
    not_the_plan,
    play_info,
    play_trajectory,
    state_answer,
)
from ..services.validation import ankle_of, limits_of, run_validation, validate_trajectory
from ..store_schemas import NotFoundOut

router = APIRouter(prefix="/api", tags=["playback"])


@router.post("/playback", response_model=PlaybackStateOut, responses=PLAYBACK_REFUSED | {
    404: {"model": NotFoundOut, "description": "plan_id names no plan of patient_id"}})
def create_playback(req: PlaybackRequest, request: Request):
    """Validate at the playback speed, then play in the 3D view.  An invalid trajectory
    never plays: the answer is 409 with the failed checks and the violations (422 for
    malformed input).  ``speed`` > 1 plays faster than planned, so it is validated as
    played (joint speeds x speed, accelerations x speed^2); so is a later
    ``POST /api/playback/speed``."""
    leg, traj, rep = run_validation(req, speed=req.speed)
    if req.plan_id is not None:
        mismatch = not_the_plan(get_store(request), req, leg, traj)
        if mismatch is not None:
            raise mismatch
    ankle, lim = ankle_of(req.trajectory), limits_of(leg, req.limits)
    info = play_info(request, traj, req.leg.model_dump(exclude_none=True), leg.device.id,
                     limits=req.limits, patient_id=req.patient_id, plan_id=req.plan_id)
    state = play_trajectory(
        request, leg, traj, lim, ankle=ankle, speed=req.speed, loop=req.loop, info=info, rep=rep,
        validate_at=lambda f: validate_trajectory(leg, traj, lim, speed=f, sample_hz=req.sample_hz,
                                                  ankle=ankle))
    hook = state_of(request).on_playback_started
    if hook is not None:
        hook(req, state, request)
    return state_answer(request, state)
