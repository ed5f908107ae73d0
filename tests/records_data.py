"""A patient's record with known numbers, written straight into the store: plans (a
circle, a line), playbacks and runs on three days (runs with tracking errors), ROM
assessments, Fugl-Meyer scores and a scored test.  The progress, report and FHIR tests
and the progress page's browser test read it back."""

from __future__ import annotations

from datetime import UTC, date, datetime, timedelta

from app.assessments import propose_limits
from app.store import Store
from tests.conftest import ORTHOSIS_LEG

CIRCLE = {"kind": "circle", "center_mm": [400.0, -420.0], "radius_mm": 55.0, "period_s": 30.0}
LINE = {"kind": "line", "start_mm": [380.0, -450.0], "end_mm": [440.0, -370.0], "duration_s": 12.0}
LINE_LENGTH_MM = 100.0   # (60, 80) -> 100 mm
LEG = {**ORTHOSIS_LEG, "knee_min_deg": -120.0}



def _t(*a):
    return datetime(*a, tzinfo=UTC)


#: (UTC start, plan, kind, seconds, tracking per joint (max_abs_deg, rms_deg) or None)
SESSIONS = [
    (_t(2025, 3, 3, 9, 0), "circle", "playback", 90.0, None),
    (_t(2025, 3, 3, 9, 30), "circle", "run", 60.0, {"hip": (1.25, 0.5), "knee": (2.5, 1.0)}),
    (_t(2025, 3, 17, 10, 0), "line", "run", 120.0, {"hip": (0.75, 0.25), "knee": (1.5, 0.625)}),
    (_t(2025, 4, 2, 8, 0), "line", "playback", 45.0, None),
    (_t(2025, 4, 2, 8, 15), "circle", "run", 30.0, {"hip": (0.5, 0.125), "knee": (1.0, 0.375)}),
]
#: (date, kind, values)
ASSESSMENTS = [
    (date(2025, 3, 1), "rom", {"source": "goniometer", "hip_flexion_deg": 60.0, "knee_flexion_deg": 100.0,
                               "knee_extension_deg": -20.0}),
    (date(2025, 3, 1), "fugl-meyer-le", {"score": 14}),
    (date(2025, 3, 17), "scored-test", {"name": "Berg balance", "score": 30.0, "max": 56.0}),
    (date(2025, 4, 1), "rom", {"source": "device", "hip_flexion_deg": 68.0, "knee_flexion_deg": 115.0,
                               "knee_extension_deg": -12.0}),
    (date(2025, 4, 1), "fugl-meyer-le", {"score": 21}),
]


def seed(store: Store, code: str = "PROG-1") -> dict:
    """Write the record; its ids."""
    p = store.create_patient(code, LEG, "orthosis-2014", "known record")
    plans = {"circle": store.add_plan(p.id, "circle 55", CIRCLE, None, True, {"valid": True}),
             "line": store.add_plan(p.id, "line 100", LINE, None, True, {"valid": True})}
    sessions = []
    for start, plan, kind, secs, tr in SESSIONS:
        pl = plans[plan]
        if kind == "playback":
            s = store.record_session(pl.id, started_at=start, ended_at=start + timedelta(seconds=secs),
                                     cycles_completed=2, stopped_early=False)
        else:
            s = store.start_run(patient_id=p.id, plan_id=pl.id, name=pl.name, leg=LEG,
                                device="orthosis-2014", link={"kind": "sim"}, trajectory=pl.trajectory,
                                speed=1.0, repetitions=1, started_at=start)
            tracking = {"tracking": {j: {"max_abs_deg": a, "rms_deg": b} for j, (a, b) in tr.items()},
                        "endpoint_error_mm": {"x_max_abs": 1.0, "y_max_abs": 2.0}}
            s = store.finish_run(s.id, ended="completed", tracking=tracking, fault=None,
                                 cycles_completed=1, ended_at=start + timedelta(seconds=secs))
        sessions.append(s.id)
    assessments = []
    for day, kind, values in ASSESSMENTS:
        prop = propose_limits(LEG, "orthosis-2014", values) if kind == "rom" else None
        a = store.add_assessment(p.id, date=day, kind=kind, values=values, created_by="theo",
                                 proposal=prop, patient_version=1 if prop else None)
        assessments.append(a.id)
    return {"patient": p.id, "plans": {k: v.id for k, v in plans.items()}, "sessions": sessions,
            "assessments": assessments}
