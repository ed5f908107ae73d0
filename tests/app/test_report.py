"""A session's report: a run on the simulated orthosis, its report.pdf rendered by
WeasyPrint, read back (text) and turned into PNG pages; its numbers are the session's."""

from __future__ import annotations

import time

import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from app.settings import Settings

pdfium = pytest.importorskip("pypdfium2")


@pytest.fixture(scope="module")
def ran(tmp_path_factory):
    app = create_app(Settings(data_dir=tmp_path_factory.mktemp("report"), enable_viewer=False))
    with TestClient(app, base_url="http://127.0.0.1:8000") as c:
        demo = next(x for x in c.get("/api/demos").json() if x["id"] == "seed001-subject-1")
        p = c.post("/api/patients", json={"code": "REP-7", "leg": demo["leg"], "device": demo["device"],
                                          "notes": "tolerated well, no pain"}).json()
        r = c.post("/api/runs", json={"demo": demo["id"], "patient_id": p["id"], "speed": 4})
        assert r.status_code == 201, r.text
        deadline = time.monotonic() + 120
        while c.get("/api/runs/current").json()["state"] not in ("completed", "stopped", "faulted"):
            assert time.monotonic() < deadline
            time.sleep(0.2)
        yield c, p, r.json()["session_id"]
    app.state.store.close()


def test_a_run_s_report_is_a_pdf_whose_numbers_are_the_session_s(ran, artifacts):
    c, patient, sid = ran
    session = c.get(f"/api/sessions/{sid}").json()
    assert session["ended"] == "completed"
    r = c.get(f"/api/sessions/{sid}/report.pdf")
    assert r.status_code == 200 and r.headers["content-type"] == "application/pdf"
    assert r.content.startswith(b"%PDF-")
    doc = pdfium.PdfDocument(r.content)
    try:
        text = "\n".join(doc[i].get_textpage().get_text_range() for i in range(len(doc)))
        for i in range(len(doc)):
            doc[i].render(scale=1.4).to_pil().save(artifacts / f"session-report-{i + 1}.png")
    finally:
        doc.close()
    text = text.replace("\r", "")
    assert "REP-7" in text and "llr-ro-2018" in text and "completed" in text
    assert "tolerated well, no pain" in text and "Therapist local" in text
    assert f"#{sid} (run)" in text
    for joint in ("hip", "knee", "ankle"):
        t = session["tracking"][joint]
        assert f"{joint} {t['max_abs_deg']:.4f} {t['rms_deg']:.4f}" in text, joint
    ep = session["endpoint_error_mm"]
    assert f"x max {ep['x_max_abs']:.3f} mm, y max {ep['y_max_abs']:.3f} mm" in text
    leg = session["leg"]
    assert f"hip {leg['hip_min_deg']:.1f} {leg['hip_max_deg']:.1f}" in text
    assert f"{session['trace_samples']} samples stored" in text


def test_the_report_page_draws_the_trace_and_keeps_its_peaks(ran):
    import re

    import numpy as np

    c, _, sid = ran
    page = c.get(f"/api/sessions/{sid}/report.html")
    assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
    assert "<script" not in page.text
    polylines = re.findall(r'<polyline points="([^"]+)"', page.text)
    assert len(polylines) >= 2 + 2 * 2 + 2  # paths in the workspace, hip and knee, two errors
    from app.report import _reduce

    tr = c.get(f"/api/sessions/{sid}/trace").json()
    e = np.asarray(tr["knee_measured_deg"]) - np.asarray(tr["knee_planned_deg"])
    t = np.asarray(tr["t_s"])
    rt, re_ = _reduce(t, e, 100)
    assert len(rt) <= 100 and re_.max() == e.max() and re_.min() == e.min()
    assert np.all(np.diff(rt) > 0)
    assert c.get("/api/sessions/999999/report.pdf").status_code == 404
