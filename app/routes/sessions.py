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

from ..deps import get_store
from ..responses import FastJSON
from ..services.sessions import TRACE_COLUMNS, report_html, session_payload, session_trace, trace_columns
from ..store_schemas import MAX_ID, NotFoundOut, SessionDetailOut, SessionTraceOut

__all__ = ["router"]

router = APIRouter(tags=["sessions"])

SessionId = Annotated[int, Path(ge=1, le=MAX_ID, description="session id")]
_NOT_FOUND = {404: {"model": NotFoundOut, "description": "no such session"}}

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


@router.get("/api/sessions/{session_id}/report.html", operation_id="session_report_html",
            response_class=Response, responses=_NOT_FOUND | {
                200: {"content": {"text/html": {}}, "description": "the report, printable"}})
def session_report_page(session_id: SessionId, request: Request):
    """The session's report as a printable page (what report.pdf renders)."""
    return Response(report_html(get_store(request), session_id), media_type="text/html; charset=utf-8")


@router.get("/api/sessions/{session_id}/report.pdf", operation_id="session_report_pdf",
            response_class=Response, responses=_NOT_FOUND | {
                200: {"content": {"application/pdf": {}}, "description": "the report (PDF)"}})
def session_report_pdf(session_id: SessionId, request: Request):
    """The session's report for the record (PDF, A4): patient code, device, leg, limits,
    the exercise in the workspace, the verdict, for a run the planned-vs-measured curves
    and errors, notes, the therapist."""
    from ..deps import heavy_work
    from ..report import html_to_pdf

    doc = report_html(get_store(request), session_id)
    with heavy_work():
        pdf = html_to_pdf(doc)
    return Response(pdf, media_type="application/pdf",
                    headers={"content-disposition":
                             f'attachment; filename="session-{session_id}-report.pdf"'})
