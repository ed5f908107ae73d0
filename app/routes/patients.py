"""Patients, their export and import, and the session history (``/api/patients``, ``/api/sessions``).

The store lives on ``AppState.store`` (:func:`app.services.storage.install_store`, called by ``create_app``);
routes reach it through :data:`app.deps.StoreDep` / :func:`app.deps.get_store`.  Store
errors become 404 (``{"detail": "patient not found"}``) and 409 (``detail`` naming the
field, like a 422).  A patient's leg is checked against its device once, here
(:func:`app.deps.to_leg`), so a bad leg is a 422 naming ``leg.<field>``.

Plans: the store keeps them (:meth:`Store.add_plan`, ...); what ``POST/GET
/api/patients/{patient_id}/plans`` need around the validator is :mod:`app.services.plans`.
"""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, Query, Request, Response

from robot import Leg
from robot.errors import InputError, UnknownDeviceError

from ..audit import audit_event
from ..deps import StoreDep, to_leg
from ..params import PATIENT_NOT_FOUND, PatientId
from ..responses import FastJSON
from ..schemas import LegIn
from ..services.plans import patient_payload
from ..store_schemas import (
    CODE_PATTERN,
    MAX_ID,
    ConflictOut,
    PatientExportIn,
    PatientImportOut,
    PatientIn,
    PatientOut,
    PatientUpdateIn,
    SessionOut,
)

__all__ = ["router"]

router = APIRouter(tags=["patients"])

PatientFilter = Annotated[int | None, Query(ge=1, le=MAX_ID, description="only this patient's")]
Limit = Annotated[int, Query(ge=1, le=10_000)]
Offset = Annotated[int, Query(ge=0, le=MAX_ID)]

_NOT_FOUND = PATIENT_NOT_FOUND
_CONFLICT = {409: {"model": ConflictOut, "description": "the code is taken, or the version is old"}}
# OpenAPI links: from a created patient to what can be done with it (clients, schemathesis)
_PATIENT_LINKS = {"links": {
    op: {"operationId": op, "parameters": {"patient_id": "$response.body#/id"}}
    for op in ("read_patient", "update_patient", "delete_patient", "export_patient")
} | {"list_sessions": {"operationId": "list_sessions",
                       "parameters": {"patient": "$response.body#/id"}}}}


# -- payloads ----------------------------------------------------------------------------

def _checked_leg(leg: LegIn, device: str | None, *, prefix: str = "") -> Leg:
    """The robot leg (422 naming ``[prefix.]leg.<field>`` or ``[prefix.]device``)."""
    try:
        return to_leg(leg, device, prefix=f"{prefix}leg")
    except UnknownDeviceError as e:
        if not prefix:
            raise
        raise e.prefixed(prefix.rstrip(".")) from None


# -- patients ----------------------------------------------------------------------------

@router.post("/api/patients", status_code=201, response_model=PatientOut, operation_id="create_patient",
             responses=_CONFLICT | {201: _PATIENT_LINKS})
def create_patient(req: PatientIn, store: StoreDep, request: Request):
    """A new patient: a pseudonymous ``code`` (409 if taken), the leg on its device (checked
    against the device's ranges), free ``notes`` and their own ``limits`` (optional)."""
    leg = _checked_leg(req.leg, req.device)
    p = store.create_patient(req.code, req.leg.model_dump(exclude_none=True), leg.device_id,
                             req.notes, limits=_limits(req.limits), audit=audit_event(request))
    return FastJSON(patient_payload(p), status_code=201,
                    headers={"Location": f"/api/patients/{p.id}"})


def _limits(limits) -> dict[str, float] | None:
    """The limits given (None when none is)."""
    return (limits.model_dump(exclude_none=True) or None) if limits is not None else None


@router.get("/api/patients", response_model=list[PatientOut], operation_id="list_patients")
def list_patients(store: StoreDep,
                  code: Annotated[str | None, Query(min_length=1, max_length=64,
                                                    pattern=CODE_PATTERN)] = None,
                  limit: Limit = 1000, offset: Offset = 0):
    """Patients in the order they were created; ``code`` finds one by its code."""
    return FastJSON([patient_payload(p) for p in
                     store.list_patients(code=code, limit=limit, offset=offset)])


@router.get("/api/patients/{patient_id}", response_model=PatientOut, operation_id="read_patient",
            responses=_NOT_FOUND)
def read_patient(patient_id: PatientId, store: StoreDep):
    return FastJSON(patient_payload(store.get_patient(patient_id)))


@router.put("/api/patients/{patient_id}", response_model=PatientOut, operation_id="update_patient",
            responses=_NOT_FOUND | _CONFLICT)
def update_patient(patient_id: PatientId, req: PatientUpdateIn, store: StoreDep, request: Request):
    """Replace the patient's code, leg, device, notes and (when given) limits.  With
    ``version`` (from GET) the update happens only if no one changed the patient since
    (else 409).  Plans validated on the old leg or device become stale (limits change none)."""
    leg = _checked_leg(req.leg, req.device)
    p = store.update_patient(patient_id, code=req.code, leg=req.leg.model_dump(exclude_none=True),
                             device=leg.device_id, notes=req.notes,
                             expected_version=req.version,
                             limits=_limits(req.limits) if "limits" in req.model_fields_set else ...,
                             audit=audit_event(request, reason=req.reason))
    return FastJSON(patient_payload(p))


@router.delete("/api/patients/{patient_id}", status_code=204, response_class=Response,
               operation_id="delete_patient", responses=_NOT_FOUND)
def delete_patient(patient_id: PatientId, store: StoreDep, request: Request):
    """Delete the patient with their plans and session history (the audit trail stays)."""
    store.delete_patient(patient_id, audit=audit_event(request))
    return Response(status_code=204)


# -- export and import -------------------------------------------------------------------

@router.get("/api/patients/{patient_id}/export", response_model=PatientExportIn,
            operation_id="export_patient", responses=_NOT_FOUND)
def export_patient(patient_id: PatientId, store: StoreDep):
    """The patient with their plans as one JSON file (``POST /api/patients/import`` reads it)."""
    doc = store.export_patient(patient_id)
    return FastJSON(doc, headers={"Content-Disposition":
                                  f'attachment; filename="patient-{doc["patient"]["code"]}.json"'})


@router.post("/api/patients/import", status_code=201, response_model=PatientImportOut,
             operation_id="import_patient", responses=_CONFLICT | {201: _PATIENT_LINKS})
def import_patient(doc: PatientExportIn, store: StoreDep, request: Request,
                   on_conflict: Literal["error", "suffix"] = "error"):
    """Import an exported patient and their plans as new records (new ids; ``plan_ids``
    maps the file's plan ids to the new ones).  A taken code is a 409, or with
    ``on_conflict=suffix`` gets ``-2``, ``-3``, ...  Imported plans are stale: revalidate
    them before they play."""
    _checked_leg(doc.patient.leg, doc.patient.device, prefix="patient.")
    new_id, plan_ids = store.import_patient_with_plans(doc, on_conflict=on_conflict,
                                                       audit=audit_event(request))
    p = store.get_patient(new_id)
    return FastJSON(patient_payload(p) | {"plan_ids": plan_ids}, status_code=201,
                    headers={"Location": f"/api/patients/{p.id}"})


# -- sessions ----------------------------------------------------------------------------

@router.get("/api/sessions", response_model=list[SessionOut], operation_id="list_sessions",
            responses=_NOT_FOUND)
def list_sessions(store: StoreDep, patient: PatientFilter = None, patient_id: PatientFilter = None,
                  limit: Limit = 1000, offset: Offset = 0):
    """Each playback of a plan: plan, start, end, cycles completed, stopped early or not.
    ``patient`` (or ``patient_id``, the name the bodies use) keeps one patient's."""
    who = _one_patient(patient, patient_id)
    return FastJSON([s.to_dict() for s in store.list_sessions(who, limit=limit, offset=offset)])


def _one_patient(patient: int | None, patient_id: int | None) -> int | None:
    if patient is not None and patient_id is not None and patient != patient_id:
        raise InputError("patient_id", patient_id, f"the same as patient = {patient}, or left out",
                         "patient and patient_id name two patients")
    return patient if patient is not None else patient_id


@router.get("/api/sessions.csv", response_class=Response, operation_id="sessions_csv",
            responses=_NOT_FOUND | {
    200: {"content": {"text/csv": {"schema": {"type": "string"}}},
          "description": "one row per session, with a header row"}})
def sessions_csv(store: StoreDep, patient: PatientFilter = None, patient_id: PatientFilter = None):
    """The session history as CSV (UTC times, ISO 8601); ``patient`` or ``patient_id``
    keeps one patient's."""
    patient = _one_patient(patient, patient_id)
    name = "sessions.csv" if patient is None else f"sessions-patient-{patient}.csv"
    return Response(store.sessions_csv(patient), media_type="text/csv; charset=utf-8",
                    headers={"Content-Disposition": f'attachment; filename="{name}"'})
