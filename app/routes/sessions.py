"""One session: ``GET /api/sessions/{id}`` (how it ended, the tracking summary, the
fault), its trace ``/trace`` (JSON, REST units) and ``/trace.csv``.

The trace is stored in pieces (robot.tracking's encoding, appended during the run), so
a session a killed server left ``interrupted`` has its trace up to the last flush."""

from __future__ import annotations

import csv
import io
import math
from typing import Annotated

import numpy as np
from fastapi import APIRouter, Path, Request
from fastapi.responses import Response

from robot.tracking import Trace

from ..deps import get_store
from ..responses import FastJSON
from ..store_schemas import MAX_ID, NotFoundOut, SessionDetailOut, SessionTraceOut

__all__ = ["router", "session_payload", "session_trace", "TRACE_COLUMNS"]

router = APIRouter(tags=["sessions"])

SessionId = Annotated[int, Path(ge=1, le=MAX_ID, description="session id")]
_NOT_FOUND = {404: {"model": NotFoundOut, "description": "no such session"}}

#: the REST trace's columns, in CSV order (the DESIGN contract names)
TRACE_COLUMNS = ("t_s", "motion_t_s",
                 "hip_planned_deg", "hip_measured_deg", "knee_planned_deg", "knee_measured_deg",
                 "ankle_planned_deg", "ankle_measured_deg",
                 "hip_planned_dps", "hip_measured_dps", "knee_planned_dps", "knee_measured_dps",
                 "ankle_planned_dps", "ankle_measured_dps",
                 "hip_effort_nm", "knee_effort_nm", "ankle_effort_nm",
                 "planned_x_mm", "planned_y_mm", "measured_x_mm", "measured_y_mm")


def session_payload(rec) -> dict:
    d = rec.to_dict()
    tracking = d.get("tracking") or {}
    d["tracking"] = tracking.get("tracking") if "tracking" in tracking else None
    d["summary"] = rec.tracking
    d["endpoint_error_mm"] = tracking.get("endpoint_error_mm")
    d["trace"] = f"/api/sessions/{rec.id}/trace" if rec.kind == "run" else None
    return d


def session_trace(store, session_id: int) -> Trace:
    return Trace.concat([Trace.decode(b) for b in store.session_trace(session_id)])


def trace_columns(tr: Trace) -> dict[str, np.ndarray]:
    deg = np.degrees
    out = {"t_s": tr.t_s, "motion_t_s": tr.motion_t_s}
    for j, name in enumerate(("hip", "knee", "ankle")):
        out[f"{name}_planned_deg"] = deg(tr.planned_q_rad[:, j])
        out[f"{name}_measured_deg"] = deg(tr.measured_q_rad[:, j])
        out[f"{name}_planned_dps"] = deg(tr.planned_qd_rad_s[:, j])
        out[f"{name}_measured_dps"] = deg(tr.measured_qd_rad_s[:, j])
        out[f"{name}_effort_nm"] = tr.effort_nm[:, j]
    out["planned_x_mm"], out["planned_y_mm"] = tr.planned_p_m[:, 0] * 1e3, tr.planned_p_m[:, 1] * 1e3
    out["measured_x_mm"], out["measured_y_mm"] = tr.measured_p_m[:, 0] * 1e3, tr.measured_p_m[:, 1] * 1e3
    return {k: out[k] for k in TRACE_COLUMNS}


@router.get("/api/sessions/{session_id}", response_model=SessionDetailOut, operation_id="read_session",
            responses=_NOT_FOUND)
def read_session(session_id: SessionId, request: Request):
    """A session: ``kind`` (``playback`` or ``run``), ``ended`` (``completed``,
    ``stopped``, ``guard``, ``interrupted``; ``running`` while it runs), ``tracking``
    (per joint ``max_abs_deg``, ``rms_deg``), ``endpoint_error_mm``, ``fault``, the
    ``summary`` and where its ``trace`` is."""
    return FastJSON(session_payload(get_store(request).get_session(session_id)))


@router.get("/api/sessions/{session_id}/trace", response_model=SessionTraceOut,
            operation_id="read_session_trace",
            responses=_NOT_FOUND)
def read_session_trace(session_id: SessionId, request: Request):
    """The run's trace, one list per column (``columns`` names them; degrees, deg/s,
    N m, mm, s from the run's first sample): what was stored, up to the last flush."""
    store = get_store(request)
    rec = store.get_session(session_id)
    tr = session_trace(store, session_id)
    cols = trace_columns(tr)
    return FastJSON({"session_id": rec.id, "ended": rec.ended, "samples": len(tr),
                     "columns": list(TRACE_COLUMNS), **cols})


@router.get("/api/sessions/{session_id}/trace.csv", operation_id="session_trace_csv",
            response_class=Response, responses=_NOT_FOUND | {
                200: {"content": {"text/csv": {}}, "description": "one row per sample"}})
def session_trace_csv(session_id: SessionId, request: Request):
    """The run's trace as CSV (a header row; the columns of ``/trace``)."""
    store = get_store(request)
    store.get_session(session_id)
    cols = trace_columns(session_trace(store, session_id))
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\r\n")
    w.writerow(TRACE_COLUMNS)
    arr = np.column_stack([cols[k] for k in TRACE_COLUMNS]) if len(cols["t_s"]) else []
    for row in arr:
        w.writerow(["" if not math.isfinite(x) else f"{x:.9g}" for x in row])
    return Response(out.getvalue(), media_type="text/csv; charset=utf-8",
                    headers={"content-disposition": f'attachment; filename="session-{session_id}-trace.csv"'})


# -- the session's report ------------------------------------------------------------------

def _report_html(session_id: int, request: Request) -> str:
    from datetime import UTC, datetime

    from robot.workspace import Workspace

    from .. import __version__
    from ..convert import from_request
    from ..deps import to_leg
    from ..report import session_report_html
    from ..schemas import LegIn
    from ..store import NotFoundError

    store = get_store(request)
    rec = store.get_session(session_id)
    s = session_payload(rec) | {"duration_s": rec.duration_s}
    s = {k: (v.isoformat() if hasattr(v, "isoformat") else v) for k, v in s.items()}
    patient = plan = None
    if rec.patient_id is not None:
        try:
            patient = store.get_patient(rec.patient_id).to_dict()
        except NotFoundError:
            patient = None
    if rec.plan_id is not None:
        try:
            plan = store.get_plan(rec.plan_id).to_dict()
        except NotFoundError:
            plan = None
    profile = (plan or {}).get("profile") or {}
    leg = rec.leg or profile.get("leg") or (patient or {}).get("leg")
    device = rec.device or profile.get("device") or (patient or {}).get("device")
    outline = None
    if leg:
        try:
            outline = Workspace(to_leg(LegIn.model_validate(leg), device)).outline() * 1e3
        except Exception:  # noqa: BLE001 - a device file gone since: the report says less
            outline = None
    cols = trace_columns(session_trace(store, session_id)) if rec.kind == "run" else None
    planned = None
    if cols is not None and len(cols["t_s"]):
        planned = np.column_stack([cols["planned_x_mm"], cols["planned_y_mm"]])
    else:
        traj = rec.trajectory or (plan or {}).get("trajectory")
        if traj:
            try:
                planned = np.asarray(from_request({k: v for k, v in traj.items() if k != "ankle"})
                                     .sample(50.0).points_mm, float)
            except Exception:  # noqa: BLE001
                planned = None
    starts = [a for a in store.list_audit(patient_id=rec.patient_id)
              if a["target"] == f"session/{session_id}" and a["action"] in ("run.start", "plan.play")]
    started = starts[0] if starts else None
    return session_report_html(session=s, patient=patient, plan=plan, trace_cols=cols,
                               outline_mm=outline, planned_path_mm=planned,
                               therapist=None if started is None else started["user"],
                               started_by=started,
                               generated_at=datetime.now(UTC).strftime("%Y-%m-%d %H:%M:%S"),
                               version=__version__)


@router.get("/api/sessions/{session_id}/report.html", operation_id="session_report_html",
            response_class=Response, responses=_NOT_FOUND | {
                200: {"content": {"text/html": {}}, "description": "the report, printable"}})
def session_report_page(session_id: SessionId, request: Request):
    """The session's report as a printable page (what report.pdf renders)."""
    return Response(_report_html(session_id, request), media_type="text/html; charset=utf-8")


@router.get("/api/sessions/{session_id}/report.pdf", operation_id="session_report_pdf",
            response_class=Response, responses=_NOT_FOUND | {
                200: {"content": {"application/pdf": {}}, "description": "the report (PDF)"}})
def session_report_pdf(session_id: SessionId, request: Request):
    """The session's report for the record (PDF, A4): patient code, device, leg, limits,
    the exercise in the workspace, the verdict, for a run the planned-vs-measured curves
    and errors, notes, the therapist."""
    from ..deps import heavy_work
    from ..report import html_to_pdf

    doc = _report_html(session_id, request)
    with heavy_work():
        pdf = html_to_pdf(doc)
    return Response(pdf, media_type="application/pdf",
                    headers={"content-disposition":
                             f'attachment; filename="session-{session_id}-report.pdf"'})
