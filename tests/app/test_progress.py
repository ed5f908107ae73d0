"""Progress over time: GET /api/patients/{id}/progress gives, per date, what is stored
(ROM readings with the limits and workspace area proposed, scores, sessions per day,
exercise sizes, run tracking errors); a date range narrows it, a bad one is a 422."""

from __future__ import annotations

import math

import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from app.settings import Settings
from tests.records_data import ASSESSMENTS, LEG, LINE_LENGTH_MM, SESSIONS, seed


@pytest.fixture(scope="module")
def rec(tmp_path_factory):
    app = create_app(Settings(data_dir=tmp_path_factory.mktemp("progress"), enable_viewer=False))
    with TestClient(app, base_url="http://127.0.0.1:8000") as c:
        ids = seed(app.state.store)
        yield c, ids
    app.state.store.close()


def _area(c, limits):
    r = c.post("/api/workspace", json={"leg": {**LEG, **limits}, "device": "orthosis-2014"})
    return r.json()["area_mm2"]


def test_progress_gives_per_date_what_was_stored(rec):
    c, ids = rec
    r = c.get(f"/api/patients/{ids['patient']}/progress")
    assert r.status_code == 200, r.text
    pr = r.json()
    assert pr["code"] == "PROG-1" and pr["from"] is None and pr["to"] is None
    # sessions per day: counts and summed durations, by hand from the table
    by_day: dict = {}
    for start, _, kind, secs, _ in SESSIONS:
        d = by_day.setdefault(start.date().isoformat(), [0, 0.0, 0])
        d[0] += 1
        d[1] += secs
        d[2] += kind == "run"
    assert [(s["date"], s["count"], s["duration_s"], s["runs"]) for s in pr["sessions"]] == [
        (k, n, pytest.approx(t, abs=1e-6), runs) for k, (n, t, runs) in sorted(by_day.items())]
    # exercise size per session: circle radius 55, line length 100
    want = [("radius", 55.0) if plan == "circle" else ("length", LINE_LENGTH_MM)
            for _, plan, *_ in SESSIONS]
    assert [(e["measure"], e["size_mm"]) for e in pr["exercises"]] == [
        (m, pytest.approx(v, abs=1e-9)) for m, v in want]
    assert [e["session_id"] for e in pr["exercises"]] == ids["sessions"]
    # tracking of the runs only
    runs = [(start.date().isoformat(), tr) for start, _, kind, _, tr in SESSIONS if kind == "run"]
    assert [(t["date"], t["hip_max_abs_deg"], t["hip_rms_deg"], t["knee_max_abs_deg"], t["knee_rms_deg"])
            for t in pr["tracking"]] == [(d, *tr["hip"], *tr["knee"]) for d, tr in runs]
    # ROM: readings as entered, limits = the readings mapped (within the orthosis here),
    # workspace area = the workspace engine's for those limits
    roms = [(d, v) for d, k, v in ASSESSMENTS if k == "rom"]
    assert len(pr["rom"]) == len(roms)
    for got, (d, v) in zip(pr["rom"], roms, strict=True):
        assert got["date"] == d.isoformat() and got["source"] == v["source"] and not got["accepted"]
        assert got["readings"] == {k: x for k, x in v.items() if k != "source"}
        limits = {"hip_min_deg": LEG["hip_min_deg"], "hip_max_deg": v["hip_flexion_deg"],
                  "knee_min_deg": -v["knee_flexion_deg"], "knee_max_deg": v["knee_extension_deg"]}
        assert got["limits"] == limits
        assert got["workspace_area_mm2"] == pytest.approx(_area(c, limits), rel=1e-12)
    assert pr["rom"][1]["workspace_area_mm2"] > pr["rom"][0]["workspace_area_mm2"]  # ROM grew
    # scores: Fugl-Meyer (of 34) and the scored test
    assert [(s["date"], s["name"], s["score"], s["max"]) for s in pr["scores"]] == [
        ("2025-03-01", "Fugl-Meyer LE motor", 14, 34), ("2025-03-17", "Berg balance", 30.0, 56.0),
        ("2025-04-01", "Fugl-Meyer LE motor", 21, 34)]
    assert pr["dates"] == sorted({*by_day, *(d.isoformat() for d, _, _ in ASSESSMENTS)})


def test_a_date_range_keeps_the_days_inside_it_inclusive(rec):
    c, ids = rec
    pr = c.get(f"/api/patients/{ids['patient']}/progress?from=2025-03-17&to=2025-04-01").json()
    assert pr["from"] == "2025-03-17" and pr["to"] == "2025-04-01"
    assert [s["date"] for s in pr["sessions"]] == ["2025-03-17"]
    assert [t["session_id"] for t in pr["tracking"]] == [ids["sessions"][2]]
    assert [r["date"] for r in pr["rom"]] == ["2025-04-01"]
    assert [s["date"] for s in pr["scores"]] == ["2025-03-17", "2025-04-01"]
    empty = c.get(f"/api/patients/{ids['patient']}/progress?from=2030-01-01").json()
    assert empty["sessions"] == empty["rom"] == empty["scores"] == empty["dates"] == []


@pytest.mark.parametrize("query, field", [("from=2025-05-01&to=2025-04-01", "from"),
                                          ("from=2025-02-30", "from"), ("to=yesterday", "to"),
                                          ("from=1800-01-01", "from")])
def test_a_bad_range_is_a_422_naming_the_parameter(rec, query, field):
    c, ids = rec
    r = c.get(f"/api/patients/{ids['patient']}/progress?{query}")
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["field"] == f"query.{field}"


def test_progress_of_an_unknown_patient_is_a_404(rec):
    c, _ = rec
    assert c.get("/api/patients/999999/progress").status_code == 404


def test_the_exercise_size_of_a_drawn_closed_path_is_its_perimeter():
    from app.progress import exercise_size

    sq = {"kind": "freeform", "closed": True, "waypoints_mm": [[0, 0], [30, 0], [30, 40], [0, 40]]}
    assert exercise_size(sq)["size_mm"] == 140.0
    assert exercise_size({**sq, "closed": False})["size_mm"] == 100.0
    assert exercise_size({"kind": "samples", "t_s": [0, 1]}) is None
    assert math.isclose(exercise_size({"kind": "line", "start_mm": [0, 0], "end_mm": [3, 4]})["size_mm"], 5)
