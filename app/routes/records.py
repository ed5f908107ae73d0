"""A patient's record leaving the console: the progress report over a date range
(``GET /api/patients/{id}/report.pdf`` and ``.html``) and the FHIR R4 export
(``GET /api/patients/{id}/fhir``)."""

from __future__ import annotations

from datetime import UTC, datetime

from fastapi import APIRouter, Request, Response

from ..deps import StoreDep
from ..params import DateFrom, DateTo, PatientId

router = APIRouter(tags=["records"])
_NOT_FOUND = {404: {"description": "no such patient"}}


def _progress_html(store, patient_id: int, date_from, date_to) -> str:
    from .. import __version__
    from ..progress import patient_progress
    from ..progress_report import progress_report_html

    pr = patient_progress(store, patient_id, date_from, date_to)
    notes = store.get_patient(patient_id).notes
    return progress_report_html(pr, generated_at=datetime.now(UTC).strftime("%Y-%m-%d %H:%M:%S"),
                                version=__version__, notes=notes)


@router.get("/api/patients/{patient_id}/report.html", operation_id="patient_report_html",
            response_class=Response, responses=_NOT_FOUND | {
                200: {"content": {"text/html": {}}, "description": "the progress report, printable"}})
def patient_report_page(patient_id: PatientId, store: StoreDep, date_from: DateFrom = None,
                        date_to: DateTo = None):
    """The patient's progress report as a printable page (what report.pdf renders)."""
    return Response(_progress_html(store, patient_id, date_from, date_to),
                    media_type="text/html; charset=utf-8")


@router.get("/api/patients/{patient_id}/report.pdf", operation_id="patient_report_pdf",
            response_class=Response, responses=_NOT_FOUND | {
                200: {"content": {"application/pdf": {}}, "description": "the progress report (PDF)"}})
def patient_report_pdf(patient_id: PatientId, store: StoreDep, request: Request,
                       date_from: DateFrom = None, date_to: DateTo = None):
    """The patient's progress over ``from``..``to`` (inclusive; 422 when ``from`` is after
    ``to``) for the record (PDF, A4): ROM and the workspace it gives, scores, sessions,
    exercise sizes, run tracking errors: the numbers of ``GET .../progress``."""
    from ..deps import heavy_work
    from ..report import html_to_pdf

    doc = _progress_html(store, patient_id, date_from, date_to)
    with heavy_work():
        pdf = html_to_pdf(doc)
    name = f"patient-{patient_id}-progress.pdf"
    return Response(pdf, media_type="application/pdf",
                    headers={"content-disposition": f'attachment; filename="{name}"'})


@router.get("/api/patients/{patient_id}/fhir", operation_id="patient_fhir", responses=_NOT_FOUND | {
    200: {"content": {"application/fhir+json": {}}, "description": "a FHIR R4 Bundle (collection)"}})
def patient_fhir(patient_id: PatientId, store: StoreDep):
    """The patient's record as a FHIR R4 Bundle (type ``collection``): the Patient (the
    pseudonymous code only), the Device, a CarePlan per plan, a Procedure per session and
    an Observation per assessment (ROM, Fugl-Meyer LE, scored tests; see :mod:`app.fhir`
    for the codes), validated by ``fhir.resources``."""
    import orjson

    from ..fhir import patient_bundle

    body = orjson.dumps(patient_bundle(store, patient_id))
    return Response(body, media_type="application/fhir+json", headers={
        "content-disposition": f'attachment; filename="patient-{patient_id}-fhir.json"'})
