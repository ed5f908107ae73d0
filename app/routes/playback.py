from __future__ import annotations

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


def _refused_at(req: PlaybackRequest, speed: float):
    _, traj, rep = run_validation(req, speed=speed)
    return None if rep.valid else refusal(rep, traj.total_duration_s, speed)
