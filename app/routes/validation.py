"""``POST /api/validate``: a trajectory checked against every patient and device limit
(the work is :mod:`app.services.validation`)."""

from __future__ import annotations

from fastapi import APIRouter

from ..responses import FastJSON
from ..schemas import ValidateRequest, ValidationOut
from ..services.validation import report_payload, run_validation

router = APIRouter(prefix="/api", tags=["validation"])


@router.post("/validate", response_model=ValidationOut)
def create_validation(req: ValidateRequest):
    """Validate a trajectory against every patient and device limit: a checklist
    (`workspace`, `joint_speed`, `joint_acceleration`, `actuator_stroke`,
    `actuator_speed`, `joint_torque`, `singularity` (warning), `continuity`; with
    `trajectory.ankle` also `ankle_range`, `ankle_speed`, `ankle_acceleration`), the
    violating stretches with plain messages, and the sampled joint-space signals.
    Every limit is checked over continuous time (``checked`` says how densely and with
    which bound); ``sample_hz`` only sets how densely the returned samples are given
    (at most 100 001, decimated beyond)."""
    _, traj, rep = run_validation(req)
    return FastJSON(report_payload(rep, traj.total_duration_s, include_samples=req.include_samples))
