"""The patient export carries the patient's assessments and audit trail; import keeps
them: the assessments as they were (an imported proposal is not accepted here), the trail
as it was written, each record marked imported (``imported_at``, ``original_id``), still
append-only, followed by the one record of the import itself.  A format-1 file (without
them) still imports."""

from __future__ import annotations

import sqlite3

import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from app.settings import Settings
from app.store import DB_FILENAME
from tests.conftest import ORTHOSIS_LEG

KEEP = ("date", "kind", "values", "notes", "created_at", "created_by", "proposal", "accepted_at",
        "accepted_by", "accept_reason")
AUDIT_KEEP = ("at", "user", "role", "client", "action", "target", "reason", "detail")


@pytest.fixture(scope="module")
def c(tmp_path_factory):
    d = tmp_path_factory.mktemp("export-audit")
    app = create_app(Settings(data_dir=d, enable_viewer=False))
    with TestClient(app, base_url="http://127.0.0.1:8000") as client:
        client.data_dir = d
        yield client
    app.state.store.close()


def _record(c, code):
    p = c.post("/api/patients", json={"code": code, "leg": ORTHOSIS_LEG}).json()
    url = f"/api/patients/{p['id']}/assessments"
    rom = c.post(url, json={"date": "2025-02-01", "kind": "rom", "notes": "left leg",
                            "values": {"source": "goniometer", "knee_flexion_deg": 110}}).json()
    c.post(f"{url}/{rom['id']}/accept", json={"reason": "measured by the goniometer"})
    c.post(url, json={"date": "2025-02-03", "kind": "rom",
                      "values": {"source": "device", "hip_flexion_deg": 50}})
    c.post(url, json={"date": "2025-02-02", "kind": "fugl-meyer-le", "values": {"score": 17}})
    c.put(f"/api/patients/{p['id']}", json={"code": code, "leg": {**ORTHOSIS_LEG, "knee_min_deg": -110.0},
                                            "notes": "n", "reason": "typo"})
    return p["id"]


def test_export_carries_the_assessments_and_the_trail_and_import_keeps_them_marked_imported(c):
    pid = _record(c, "EXP-1")
    doc = c.get(f"/api/patients/{pid}/export").json()
    assert doc["format_version"] == 2
    stored = c.get(f"/api/patients/{pid}/assessments").json()
    trail = c.get(f"/api/patients/{pid}/audit").json()
    assert doc["assessments"] == stored and doc["audit"] == trail
    assert [x["action"] for x in trail] == ["patient.create", "assessment.create", "assessment.accept",
                                            "assessment.create", "assessment.create", "patient.update"]
    r = c.post("/api/patients/import?on_conflict=suffix", json=doc)
    assert r.status_code == 201, r.text
    new = r.json()["id"]
    got = c.get(f"/api/patients/{new}/assessments").json()
    assert [{k: a[k] for k in KEEP} for a in got] == [{k: a[k] for k in KEEP} for a in stored]
    assert all(a["patient_id"] == new and a["patient_version"] is None for a in got)
    copied = c.get(f"/api/patients/{new}/audit").json()
    assert len(copied) == len(trail) + 1
    for x, y in zip(copied, trail, strict=False):
        assert {k: x[k] for k in AUDIT_KEEP} == {k: y[k] for k in AUDIT_KEEP}
        assert x["imported_at"] is not None and x["original_id"] == y["id"] and x["patient_id"] == new
    last = copied[-1]
    assert last["action"] == "patient.import" and last["imported_at"] is None
    assert last["detail"]["assessments"] == 3 and last["detail"]["audit_records"] == len(trail)
    # the original's trail is untouched
    assert c.get(f"/api/patients/{pid}/audit").json() == trail
    # an imported proposal is not accepted here: the patient it was made for is not this one
    pending = next(a for a in got if a["kind"] == "rom" and a["accepted_at"] is None)
    r = c.post(f"/api/patients/{new}/assessments/{pending['id']}/accept", json={"reason": "x"})
    assert r.status_code == 409 and "imported" in r.text
    # imported records are append-only like any other
    db = sqlite3.connect(c.data_dir / DB_FILENAME)
    try:
        for sql in (f"UPDATE audit SET reason = 'x' WHERE patient_id = {new}",
                    f"DELETE FROM audit WHERE patient_id = {new}"):
            with pytest.raises(sqlite3.DatabaseError, match="append-only"):
                db.execute(sql)
    finally:
        db.close()


def test_a_copy_of_a_copy_keeps_the_first_origin_of_each_record(c):
    pid = _record(c, "EXP-2")
    first = c.get(f"/api/patients/{pid}/audit").json()
    one = c.post("/api/patients/import?on_conflict=suffix", json=c.get(f"/api/patients/{pid}/export").json())
    two = c.post("/api/patients/import?on_conflict=suffix",
                 json=c.get(f"/api/patients/{one.json()['id']}/export").json())
    trail = c.get(f"/api/patients/{two.json()['id']}/audit").json()
    assert [x["original_id"] for x in trail[:len(first)]] == [x["id"] for x in first]
    assert [x["action"] for x in trail[len(first):]] == ["patient.import", "patient.import"]
    assert trail[len(first)]["imported_at"] is not None and trail[-1]["imported_at"] is None


def test_a_format_1_file_without_assessments_or_trail_still_imports(c):
    pid = _record(c, "EXP-3")
    doc = c.get(f"/api/patients/{pid}/export").json()
    old = {k: v for k, v in doc.items() if k not in ("assessments", "audit")} | {"format_version": 1}
    r = c.post("/api/patients/import?on_conflict=suffix", json=old)
    assert r.status_code == 201, r.text
    new = r.json()["id"]
    assert c.get(f"/api/patients/{new}/assessments").json() == []
    assert [x["action"] for x in c.get(f"/api/patients/{new}/audit").json()] == ["patient.import"]


@pytest.mark.parametrize("change, field, needle", [
    (lambda d: d["assessments"][0]["values"].update(knee_flexion_deg=500), "assessments[0]", "values.knee"),
    (lambda d: d["assessments"][1].update(kind="mood"), "assessments[1].kind", "rom"),
    (lambda d: d["audit"][0].update(user=""), "audit[0].user", "at least 1"),
    (lambda d: d["assessments"][0]["proposal"].update(clipped=[1]), "assessments[0].proposal.clipped[0]",
     "valid"),
    (lambda d: d["assessments"][0]["proposal"]["after"].update(knee_min_deg="far"),
     "assessments[0].proposal.after.knee_min_deg", "number"),
    (lambda d: d["audit"][0].update(at="yesterday"), "audit[0].at", "datetime"),
])
def test_a_bad_assessment_or_audit_record_in_a_file_is_a_422_naming_it_and_imports_nothing(c, change, field,
                                                                                         needle):
    pid = _record(c, "EXP-BAD")
    doc = c.get(f"/api/patients/{pid}/export").json()
    before = len(c.get("/api/patients").json())
    change(doc)
    r = c.post("/api/patients/import?on_conflict=suffix", json=doc)
    assert r.status_code == 422, r.text
    hit = [d for d in r.json()["detail"] if d["field"].startswith(field)]
    assert hit and needle in hit[0]["msg"] + str(hit[0]["allowed"]), r.json()
    assert len(c.get("/api/patients").json()) == before
    c.delete(f"/api/patients/{pid}")
