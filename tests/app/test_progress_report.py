"""The progress report over a date range: a PDF rendered by WeasyPrint, read back with
pypdfium2, whose numbers are the REST progress numbers for the same range; turned into PNG
pages (artifacts/progress-report-<n>.png); a bad range is a 422."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from app.settings import Settings
from tests.records_data import seed

pdfium = pytest.importorskip("pypdfium2")


@pytest.fixture(scope="module")
def rec(tmp_path_factory):
    app = create_app(Settings(data_dir=tmp_path_factory.mktemp("progress-report"), enable_viewer=False))
    with TestClient(app, base_url="http://127.0.0.1:8000") as c:
        ids = seed(app.state.store)
        yield c, ids
    app.state.store.close()


def _pdf_text(content: bytes, artifacts=None, name="progress-report") -> str:
    doc = pdfium.PdfDocument(content)
    try:
        text = "\n".join(doc[i].get_textpage().get_text_range() for i in range(len(doc)))
        if artifacts is not None:
            for i in range(len(doc)):
                doc[i].render(scale=1.4).to_pil().save(artifacts / f"{name}-{i + 1}.png")
    finally:
        doc.close()
    return " ".join(text.split())   # table cells wrap onto lines: compare word by word


def _expect_numbers(text: str, pr: dict) -> None:
    f1 = lambda v: "–" if v is None else f"{v:.1f}"  # noqa: E731
    for r in pr["rom"]:
        rd = r["readings"]
        cells = " ".join(f1(rd.get(k)) for k in ("hip_flexion_deg", "hip_extension_deg", "knee_flexion_deg",
                                                  "knee_extension_deg"))
        assert f"{r['date']} {r['source']} {cells}" in text, (r, text)
        li = r["limits"]
        assert (f"{li['hip_min_deg']:.1f}..{li['hip_max_deg']:.1f} / {li['knee_min_deg']:.1f}.."
                f"{li['knee_max_deg']:.1f} {r['workspace_area_mm2']:.0f}") in text
    for s in pr["scores"]:
        assert f"{s['date']} {s['name']} {s['score']:g} {s['max']:g}" in text, s
    for s in pr["sessions"]:
        assert f"{s['date']} {s['count']} {s['runs']} {s['playbacks']} {s['duration_s']:.1f}" in text, s
    for x in pr["exercises"]:
        assert f"{x['date']} #{x['session_id']} {x['kind']} {x['measure']} {x['size_mm']:.1f}" in text, x
    for t in pr["tracking"]:
        assert (f"{t['date']} #{t['session_id']} {t['hip_max_abs_deg']:.4f} {t['hip_rms_deg']:.4f} "
                f"{t['knee_max_abs_deg']:.4f} {t['knee_rms_deg']:.4f}") in text, t


def test_the_progress_report_pdf_holds_the_rest_progress_numbers(rec, artifacts):
    c, ids = rec
    pid = ids["patient"]
    r = c.get(f"/api/patients/{pid}/report.pdf")
    assert r.status_code == 200 and r.headers["content-type"] == "application/pdf"
    assert r.content.startswith(b"%PDF-")
    text = _pdf_text(r.content, artifacts)
    pr = c.get(f"/api/patients/{pid}/progress").json()
    assert "PROG-1" in text and "orthosis-2014" in text and "all dates" in text
    assert len(pr["rom"]) == 2 and len(pr["tracking"]) == 3 and len(pr["scores"]) == 3
    _expect_numbers(text, pr)
    assert f"{sum(s['count'] for s in pr['sessions'])} sessions on {len(pr['sessions'])} days" in text


def test_a_date_range_report_holds_only_that_range_s_numbers(rec, artifacts):
    c, ids = rec
    pid = ids["patient"]
    q = "from=2025-03-10&to=2025-04-01"
    text = _pdf_text(c.get(f"/api/patients/{pid}/report.pdf?{q}").content, artifacts, "progress-report-range")
    pr = c.get(f"/api/patients/{pid}/progress?{q}").json()
    assert "2025-03-10 to 2025-04-01" in text
    _expect_numbers(text, pr)
    assert [s["date"] for s in pr["sessions"]] == ["2025-03-17"]
    assert "2025-03-03" not in text and "2025-04-02" not in text   # days outside the range
    html = c.get(f"/api/patients/{pid}/report.html?{q}")
    assert html.status_code == 200 and "<script" not in html.text and "<svg" in html.text


@pytest.mark.parametrize("query, field", [("from=2025-05-01&to=2025-04-01", "query.from"),
                                          ("to=2025-04-31", "query.to")])
def test_a_bad_range_gives_a_422_not_a_report(rec, query, field):
    c, ids = rec
    for ext in ("pdf", "html"):
        r = c.get(f"/api/patients/{ids['patient']}/report.{ext}?{query}")
        assert r.status_code == 422, r.text
        assert r.json()["detail"][0]["field"] == field
    assert c.get("/api/patients/999999/report.pdf").status_code == 404
