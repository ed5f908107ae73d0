"""Assessments of a patient (``/api/patients/{patient_id}/assessments``): dated ROM
measurements, the lower-extremity Fugl-Meyer motor score and free scored tests.

A ROM assessment *proposes* new limits (:func:`app.assessments.propose_limits`: clipped
to the device's range, with the workspace area before and after); the patient changes
only with ``POST .../assessments/{assessment_id}/accept`` and a reason, audited.  Every
change writes one audit record (``assessment.create``, ``assessment.delete``,
``assessment.accept``).
"""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, Path, Query, Request, Response

from robot.errors import InputError

from ..assessment_schemas import AcceptIn, AcceptOut, AssessmentIn, AssessmentOut, ProgressOut
from ..assessments import propose_limits, proposed_leg
from ..audit import audit_event
from ..deps import StoreDep, to_leg
from ..params import DateFrom, DateTo, PatientId
from ..progress import patient_progress
from ..responses import FastJSON
from ..schemas import LegIn
from ..services.plans import patient_payload
from ..store import ConflictError
from ..store_schemas import MAX_ID, ConflictOut, NotFoundOut

router = APIRouter(tags=["assessments"])

AssessmentId = Annotated[int, Path(ge=1, le=MAX_ID, description="assessment id")]
_NOT_FOUND = {404: {"model": NotFoundOut, "description": "no such patient or assessment"}}
_CONFLICT = {409: {"model": ConflictOut, "description": "no proposal, accepted already, or the "
                                                          "patient changed since the proposal"}}
Kind = Literal["rom", "fugl-meyer-le", "scored-test"]


@router.get("/api/patients/{patient_id}/assessments", response_model=list[AssessmentOut],
            operation_id="list_assessments", responses=_NOT_FOUND)
def list_assessments(patient_id: PatientId, store: StoreDep,
                     kind: Annotated[Kind | None, Query(description="only this kind")] = None):
    """The patient's assessments by date."""
    return FastJSON([a.to_dict() for a in store.list_assessments(patient_id, kind=kind)])


@router.post("/api/patients/{patient_id}/assessments", status_code=201,
             response_model=AssessmentOut, operation_id="create_assessment", responses=_NOT_FOUND)
def create_assessment(patient_id: PatientId, req: AssessmentIn, store: StoreDep, request: Request):
    """Store an assessment ``{date, kind, values, notes?}``.  A ``rom`` one also gets a
    ``proposal``: the limits the measurement supports on the patient's device (clipped to
    its range, saying what and why) and the workspace area before and after.  The
    patient's limits do not change until ``POST .../{assessment_id}/accept``."""
    ev = audit_event(request)
    proposal = version = None
    if req.kind == "rom":
        p = store.get_patient(patient_id)
        proposal = propose_limits(p.leg, p.device, req.values.model_dump(exclude_none=True))
        version = p.version
    a = store.add_assessment(patient_id, date=req.date, kind=req.kind,
                             values=req.values.model_dump(exclude_none=True), notes=req.notes,
                             created_by=ev.user, proposal=proposal, patient_version=version,
                             audit=ev)
    return FastJSON(a.to_dict(), status_code=201,
                    headers={"Location": f"/api/patients/{patient_id}/assessments/{a.id}"})


@router.get("/api/patients/{patient_id}/assessments/{assessment_id}", response_model=AssessmentOut,
            operation_id="read_assessment", responses=_NOT_FOUND)
def read_assessment(patient_id: PatientId, assessment_id: AssessmentId, store: StoreDep):
    return FastJSON(store.get_assessment(patient_id, assessment_id).to_dict())


@router.delete("/api/patients/{patient_id}/assessments/{assessment_id}", status_code=204,
               response_class=Response, operation_id="delete_assessment", responses=_NOT_FOUND)
def delete_assessment(patient_id: PatientId, assessment_id: AssessmentId, store: StoreDep,
                      request: Request):
    """Delete an assessment (audited, with the ``X-Audit-Reason`` header's reason if given).
    Limits it set when accepted stay as they are."""
    store.delete_assessment(patient_id, assessment_id, audit=audit_event(request))
    return Response(status_code=204)


@router.post("/api/patients/{patient_id}/assessments/{assessment_id}/accept",
             response_model=AcceptOut, operation_id="accept_assessment",
             responses=_NOT_FOUND | _CONFLICT)
def accept_assessment(patient_id: PatientId, assessment_id: AssessmentId, req: AcceptIn,
                      store: StoreDep, request: Request):
    """Apply a ROM assessment's proposed limits to the patient, with a ``reason`` (kept in
    the audit trail).  409 when it has no proposal, was accepted already, its proposal
    left no range, or the patient changed since it was made.  Plans validated on the old
    limits become stale."""
    ev = audit_event(request, reason=req.reason)
    p = store.get_patient(patient_id)
    a = store.get_assessment(patient_id, assessment_id)
    if a.proposal is not None and not a.proposal.get("acceptable", False):
        raise ConflictError("assessment_id", assessment_id, "an assessment whose proposal is acceptable",
                            "this proposal cannot be applied: " + "; ".join(a.proposal["problems"]))
    leg = p.leg if a.proposal is None else proposed_leg(p.leg, a.proposal)
    if a.proposal is not None:
        try:
            to_leg(LegIn.model_validate(leg), p.device)
        except InputError as e:   # the device file changed since the proposal
            raise ConflictError("assessment_id", assessment_id, "a proposal that fits the device now",
                                f"the proposal no longer fits device {p.device!r}: {e}") from None
    patient, a = store.accept_assessment(patient_id, assessment_id, leg=leg,
                                         expected_version=p.version, accepted_by=ev.user, audit=ev)
    return FastJSON({"patient": patient_payload(patient), "assessment": a.to_dict()})


# -- progress over time --------------------------------------------------------------------

@router.get("/api/patients/{patient_id}/progress", operation_id="patient_progress",
            response_model=ProgressOut, responses=_NOT_FOUND)
def progress(patient_id: PatientId, store: StoreDep, date_from: DateFrom = None,
             date_to: DateTo = None):
    """The patient's series over time, per date (a session's date is its UTC start):
    ``rom`` (readings, the limits and workspace area proposed, accepted or not),
    ``scores`` (Fugl-Meyer LE and scored tests), ``sessions`` (per day: count, runs,
    playbacks, total duration in s), ``exercises`` (per session: circle radius, line
    length or drawn path length, mm), ``tracking`` (per run session: max and RMS
    tracking error per joint, deg).  ``from``/``to`` (inclusive) narrow it; 422 when
    ``from`` is after ``to``."""
    return FastJSON(patient_progress(store, patient_id, date_from, date_to))
