"""Sessions: a playback of a plan (or of a patient's exercise) is recorded as a session,
opened when it starts and closed when the player finishes or is stopped; a session as the
REST answers give it (:func:`session_payload`, its trace's columns in REST units, its
printable report)."""

from __future__ import annotations

from datetime import UTC, datetime

import numpy as np

from robot.tracking import Trace

from ..audit import audit_event
from ..state import app_state

__all__ = ["record_session_start", "install_session_recording", "TRACE_COLUMNS",
           "session_payload", "session_trace", "trace_columns", "report_html"]



def record_session_start(app, plan_id: int, audit=None, played: dict | None = None) -> None:
    """Open a session record now; the player's finish listener closes it.  ``played``:
    the leg, device, trajectory and speed that play (kept with the session)."""
    shared = app_state(app)
    session = shared.store.start_session(plan_id, started_at=datetime.now(UTC), audit=audit,
                                         **(played or {}))
    shared.open_session = session.id


def _played(req) -> dict:
    """What a playback request plays, as the session keeps it (REST dicts)."""
    out = {}
    for name in ("leg", "trajectory"):
        v = getattr(req, name, None)
        if v is not None:
            out[name] = v.model_dump(mode="json", exclude_none=True)
    if getattr(req, "device", None) is not None:
        out["device"] = str(req.device)
    if getattr(req, "speed", None) is not None:
        out["speed"] = float(req.speed)
    return out


def install_session_recording(app) -> None:
    """Close the open session when the player finishes or is stopped."""
    shared = app_state(app)
    player = shared.player

    def finished(cycles_completed: int, stopped_early: bool) -> None:
        sid = shared.open_session
        if sid is None:
            return
        shared.open_session = None
        try:
            shared.store.finish_session(sid, cycles_completed=cycles_completed,
                                        stopped_early=stopped_early, ended_at=datetime.now(UTC))
        except Exception:  # pragma: no cover - never break the player thread
            import logging

            logging.getLogger("rehab_console.store").exception("could not close session %s", sid)

    player.add_finish_listener(finished)

    def on_started(req, state, request=None) -> None:
        """POST /api/playback with a plan_id records a session too (audited as
        ``plan.play``, like POST .../plans/{plan_id}/play); with a patient_id and no plan,
        a session of the patient named by what plays (audited the same way)."""
        what = (state or {}).get("what") or {}
        audit = None if request is None else audit_event(request)
        try:
            if getattr(req, "plan_id", None):
                record_session_start(app, req.plan_id, audit=audit, played=_played(req))
            elif what.get("patient"):
                session = shared.store.start_session(
                    None, patient_id=what["patient"]["id"], name=what.get("description") or what.get("kind"),
                    started_at=datetime.now(UTC), audit=audit, **_played(req))
                shared.open_session = session.id
        except Exception:
            shared.open_session = None

    shared.on_playback_started = on_started


# -- a session as the REST answers give it -------------------------------------------------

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


# -- the session's report ------------------------------------------------------------------

def report_html(store, session_id: int) -> str:
    """The printable report of session ``session_id`` (what report.html answers and
    report.pdf renders): how it ended, the patient, the plan, the workspace, the planned
    and measured paths, who started it."""
    from datetime import UTC, datetime

    from robot.workspace import Workspace

    from .. import __version__
    from ..convert import from_request
    from ..deps import to_leg
    from ..report import session_report_html
    from ..schemas import LegIn
    from ..store import NotFoundError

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
                                     .sample(50.0).p_m * 1e3, float)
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
