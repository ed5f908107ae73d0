"""The patient store and its routes, on a real SQLite file and (when
``REHAB_CONSOLE_TEST_POSTGRES_URL`` is set, as ``.ci/run`` does) on a real PostgreSQL."""

from __future__ import annotations

import csv
import io
import json
import os
import re
import subprocess
import sys
import threading
import time
import uuid
from datetime import UTC, datetime, timedelta
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient
from sqlalchemy import create_engine
from sqlalchemy.engine import make_url

from app.store import (
    DB_FILENAME,
    MIGRATIONS_DIR,
    ConflictError,
    NotFoundError,
    Store,
    StoreError,
    make_profile,
    profile_hash,
    sqlite_url,
)
from tests.app.test_api_foundation import assert_422_names
from tests.conftest import ORTHOSIS_LEG, ROOT, SIM_LEG
from tests.store_app import with_store

PG_URL = os.environ.get("REHAB_CONSOLE_TEST_POSTGRES_URL")
BACKENDS = ["sqlite", pytest.param("postgresql", marks=pytest.mark.skipif(
    not PG_URL, reason="set REHAB_CONSOLE_TEST_POSTGRES_URL (.ci/run starts a PostgreSQL)"))]
CIRCLE = {"kind": "circle", "center_mm": [300.0, -350.0], "radius_mm": 60.0, "period_s": 8.0}


# -- fixtures ----------------------------------------------------------------------------

@pytest.fixture(params=BACKENDS)
def db_url(request, tmp_path):
    """A fresh, empty database: a SQLite file, or a schema of its own in PostgreSQL."""
    if request.param == "sqlite":
        yield sqlite_url(tmp_path / DB_FILENAME)
        return
    base = make_url(PG_URL)
    if base.drivername == "postgresql":
        base = base.set(drivername="postgresql+psycopg")
    schema = "test_" + uuid.uuid4().hex[:16]
    admin = create_engine(base, isolation_level="AUTOCOMMIT")
    with admin.connect() as c:
        c.exec_driver_sql(f"CREATE SCHEMA {schema}")
    try:
        yield base.update_query_dict({"options": f"-csearch_path={schema}"}).render_as_string(
            hide_password=False)
    finally:
        with admin.connect() as c:
            c.exec_driver_sql(f"DROP SCHEMA {schema} CASCADE")
        admin.dispose()


@pytest.fixture
def store(db_url):
    s = Store(db_url)
    yield s
    s.close()


@pytest.fixture
def api(db_url, tmp_path):
    """The console app (create_app) with the store on ``db_url``, in-process."""
    from app.main import create_app
    from app.settings import Settings

    settings = Settings(data_dir=tmp_path)
    app = create_app(settings)
    store = with_store(app, settings, db_url)
    with TestClient(app) as c:
        yield c
    store.close()


def new_patient(api, code="P-0001", leg=ORTHOSIS_LEG, **kw):
    r = api.post("/api/patients", json={"code": code, "leg": leg, **kw})
    assert r.status_code == 201, r.text
    return r.json()


def raw(api, method, url, body):
    return api.request(method, url, content=json.dumps(body, allow_nan=True).encode(),
                       headers={"content-type": "application/json"})


# -- patients over the API ---------------------------------------------------------------

def test_a_patient_is_created_read_listed_updated_and_deleted(api):
    p = new_patient(api, notes="left knee after ACL repair")
    assert set(p) >= {"id", "code", "leg", "device", "created_at", "updated_at", "version"}
    assert p["code"] == "P-0001" and p["leg"] == ORTHOSIS_LEG and p["device"] == "orthosis-2014"
    assert p["version"] == 1 and p["created_at"] == p["updated_at"]
    assert api.get(f"/api/patients/{p['id']}").json() == p
    other = new_patient(api, "P-0002", SIM_LEG, device="llr-ro-2018")
    assert [x["id"] for x in api.get("/api/patients").json()] == [p["id"], other["id"]]
    assert [x["code"] for x in api.get("/api/patients", params={"code": "P-0002"}).json()] == ["P-0002"]

    leg = dict(ORTHOSIS_LEG, thigh_mm=360.0, posture="lying", side="left")
    r = api.put(f"/api/patients/{p['id']}", json={"code": "P-0001b", "leg": leg, "notes": "",
                                                  "version": 1})
    assert r.status_code == 200, r.text
    u = r.json()
    assert u["leg"] == leg and u["code"] == "P-0001b" and u["version"] == 2
    assert u["created_at"] == p["created_at"] and u["updated_at"] > p["updated_at"]
    assert u["profile_hash"] != p["profile_hash"]
    assert api.get(f"/api/patients/{p['id']}").json() == u

    assert api.delete(f"/api/patients/{p['id']}").status_code == 204
    assert api.get(f"/api/patients/{p['id']}").status_code == 404
    assert [x["id"] for x in api.get("/api/patients").json()] == [other["id"]]


@pytest.mark.parametrize("method,url", [
    ("GET", "/api/patients/999"), ("DELETE", "/api/patients/999"),
    ("GET", "/api/patients/999/export"), ("GET", "/api/sessions?patient=999"),
    ("GET", "/api/sessions.csv?patient=999"),
])
def test_an_unknown_patient_is_404_patient_not_found(api, method, url):
    r = api.request(method, url)
    assert r.status_code == 404 and r.json()["detail"] == "patient not found"
    # the error family's item beside it: a reason and the resource, no sentence to parse
    assert r.json()["errors"] == [{"field": "patient", "value": 999, "allowed": None,
                                   "reason": "not_found", "params": {"what": "patient", "id": 999},
                                   "msg": "patient not found"}]


def test_updating_an_unknown_patient_is_404(api):
    r = api.put("/api/patients/999", json={"code": "X", "leg": ORTHOSIS_LEG})
    assert r.status_code == 404 and r.json()["detail"] == "patient not found"


def test_a_taken_code_is_409_naming_code(api):
    new_patient(api, "P-1")
    second = new_patient(api, "P-2")
    r = api.post("/api/patients", json={"code": "P-1", "leg": ORTHOSIS_LEG})
    assert r.status_code == 409
    (d,) = r.json()["detail"]
    assert d["field"] == "code" and d["value"] == "P-1" and "already" in d["msg"]
    r = api.put(f"/api/patients/{second['id']}", json={"code": "P-1", "leg": ORTHOSIS_LEG})
    assert r.status_code == 409 and r.json()["detail"][0]["field"] == "code"
    assert len(api.get("/api/patients").json()) == 2


def test_an_outdated_version_is_409_naming_version(api):
    p = new_patient(api)
    body = {"code": p["code"], "leg": ORTHOSIS_LEG, "version": 1}
    assert api.put(f"/api/patients/{p['id']}", json=body | {"notes": "first"}).status_code == 200
    r = api.put(f"/api/patients/{p['id']}", json=body | {"notes": "second"})
    assert r.status_code == 409 and r.json()["detail"][0]["field"] == "version"
    assert api.get(f"/api/patients/{p['id']}").json()["notes"] == "first"


BAD_PATIENTS = [
    ("leg outside the device", {"leg": dict(ORTHOSIS_LEG, thigh_mm=500.0)}, "leg.thigh_mm", "305..395"),
    ("NaN", {"leg": dict(ORTHOSIS_LEG, shank_mm=float("nan"))}, "leg.shank_mm", "finite"),
    ("Infinity", {"leg": dict(ORTHOSIS_LEG, hip_max_deg=float("inf"))}, "leg.hip_max_deg", "finite"),
    ("min above max", {"leg": dict(ORTHOSIS_LEG, knee_min_deg=-20.0, knee_max_deg=-40.0)},
     "leg.knee_min_deg", "knee_max_deg"),
    ("misspelt leg field", {"leg": {**ORTHOSIS_LEG, "thigh": 1.0}}, "leg.thigh", "only the fields"),
    ("a string for a number", {"leg": dict(ORTHOSIS_LEG, thigh_mm="350")}, "leg.thigh_mm", "number"),
    ("no leg", {"leg": None}, "leg", "object"),
    ("unknown device", {"device": "no-such-robot"}, "device", "orthosis-2014"),
    ("a name-like code", {"code": "Jane Doe"}, "code", "matching"),
    ("an empty code", {"code": ""}, "code", "at least 1"),
    ("NUL in the notes", {"notes": "a\x00b"}, "notes", "matching"),
    ("unknown field", {"name": "Jane"}, "name", "only the fields"),
]


@pytest.mark.parametrize("what,change,field,needle", BAD_PATIENTS, ids=[b[0] for b in BAD_PATIENTS])
def test_a_bad_patient_is_422_naming_the_field(api, what, change, field, needle):
    body = {"code": "P-9", "leg": ORTHOSIS_LEG} | change
    if body["leg"] is None:
        del body["leg"]
        needle = "required"
    assert_422_names(raw(api, "POST", "/api/patients", body), field, needle)
    p = new_patient(api, "P-10")
    assert_422_names(raw(api, "PUT", f"/api/patients/{p['id']}", body), field, needle)
    assert api.get(f"/api/patients/{p['id']}").json() == p
    assert [x["code"] for x in api.get("/api/patients").json()] == ["P-10"]


@pytest.mark.parametrize("url,field", [
    ("/api/patients/abc", "path.patient_id"), ("/api/patients/0", "path.patient_id"),
    (f"/api/patients/{2**64}", "path.patient_id"), ("/api/sessions?patient=-1", "query.patient"),
    ("/api/patients?limit=0", "query.limit"),
])
def test_bad_ids_and_queries_are_422_naming_them(api, url, field):
    r = api.get(url)
    assert r.status_code == 422 and r.json()["detail"][0]["field"] == field


# -- plans, export and import ------------------------------------------------------------

def _add_plans(store, patient_id):
    prof = store.patient_profile(patient_id)
    a = store.add_plan(patient_id, "largest circle", CIRCLE, None, True, {"valid": True, "checks": []},
                       prof)
    b = store.add_plan(patient_id, "line", {"kind": "line", "start_mm": [200.0, -400.0],
                                            "end_mm": [350.0, -300.0], "duration_s": 6.0},
                       {"margin_deg": 5.0}, False, {"valid": False, "violations": [{"t_s": 1.5}]},
                       prof)
    return a, b


def test_export_then_import_gives_new_ids_and_the_same_patient_and_plans(api):
    store = api.app.state.store
    new_patient(api, "P-0")  # so that ids differ between the original and the copy
    p = new_patient(api, "P-1", dict(ORTHOSIS_LEG, posture="sitting"), notes="x")
    a, b = _add_plans(store, p["id"])
    r = api.get(f"/api/patients/{p['id']}/export")
    assert r.status_code == 200 and "attachment" in r.headers["content-disposition"]
    doc = r.json()
    assert doc["format"] == "rehab-console.patient" and doc["format_version"] == 2
    assert doc["patient"]["code"] == "P-1" and [x["name"] for x in doc["plans"]] == ["largest circle", "line"]

    assert api.delete(f"/api/patients/{p['id']}").status_code == 204
    api.post("/api/patients", json={"code": "P-2", "leg": ORTHOSIS_LEG})   # takes the next id
    r = api.post("/api/patients/import", json=doc)
    assert r.status_code == 201, r.text
    imp = r.json()
    assert imp["id"] not in (p["id"],) and imp["code"] == "P-1" and imp["leg"] == p["leg"]
    assert imp["notes"] == "x" and imp["device"] == p["device"] and imp["created_at"] == p["created_at"]
    assert set(imp["plan_ids"]) == {str(a.id), str(b.id)}
    assert not set(imp["plan_ids"].values()) & {a.id, b.id}

    plans = store.list_plans(imp["id"])
    assert [pl.id for pl in plans] == [imp["plan_ids"][str(a.id)], imp["plan_ids"][str(b.id)]]
    for old, new in zip((a, b), plans, strict=True):
        assert new.patient_id == imp["id"]
        for f in ("name", "trajectory", "limits", "valid", "validation", "profile", "created_at"):
            assert getattr(new, f) == getattr(old, f), f
        assert new.stale and not old.stale   # a file is not trusted: revalidate here

    again = api.get(f"/api/patients/{imp['id']}/export").json()
    assert again["patient"]["leg"] == doc["patient"]["leg"]
    assert [x["trajectory"] for x in again["plans"]] == [x["trajectory"] for x in doc["plans"]]


def test_importing_a_taken_code_is_409_or_takes_a_suffix(api):
    p = new_patient(api, "P-1")
    doc = api.get(f"/api/patients/{p['id']}/export").json()
    r = api.post("/api/patients/import", json=doc)
    assert r.status_code == 409
    (d,) = r.json()["detail"]
    assert d["field"] == "patient.code" and "on_conflict=suffix" in d["msg"]
    codes = [api.post("/api/patients/import?on_conflict=suffix", json=doc).json()["code"]
             for _ in range(2)]
    assert codes == ["P-1-2", "P-1-3"]
    long = new_patient(api, "L" * 64)
    doc = api.get(f"/api/patients/{long['id']}/export").json()
    r = api.post("/api/patients/import?on_conflict=suffix", json=doc)
    assert r.json()["code"] == "L" * 62 + "-2"


def test_a_bad_import_is_422_naming_the_field_and_stores_nothing(api):
    p = new_patient(api, "P-1")
    _add_plans(api.app.state.store, p["id"])
    doc = api.get(f"/api/patients/{p['id']}/export").json()
    api.delete(f"/api/patients/{p['id']}")
    cases = [
        ({"patient": doc["patient"] | {"leg": dict(ORTHOSIS_LEG, thigh_mm=10.0)}},
         "patient.leg.thigh_mm", "305..395"),
        ({"patient": doc["patient"] | {"device": "nope"}}, "patient.device", "orthosis-2014"),
        ({"plans": [doc["plans"][0] | {"validation": {"worst": float("nan")}}]},
         "plans[0].validation", "worst"),
        ({"plans": [doc["plans"][0] | {"trajectory": CIRCLE | {"radius_mm": float("inf")}}]},
         "plans[0].trajectory.radius_mm", "finite"),
        ({"plans": [doc["plans"][0] | {"profile": {"a": "\x00"}}]}, "plans[0].profile", "NUL"),
        ({"plans": [doc["plans"][0] | {"validation": {"a": {"b": {"n": 2**70}}}}]}, "plans[0].validation",
         "2**53"),
        ({"format_version": 3}, "format_version", "2"),
        ({"patient": doc["patient"] | {"created_at": "yesterday"}}, "patient.created_at", "datetime"),
    ]
    for change, field, needle in cases:
        r = raw(api, "POST", "/api/patients/import", doc | change)
        assert r.status_code == 422, (field, r.text)
        hit = [d for d in r.json()["detail"] if d["field"].startswith(field)]
        assert hit and needle in hit[0]["msg"] + str(hit[0]["allowed"]), (field, r.json())
    assert api.get("/api/patients").json() == []


def test_an_integer_beyond_64_bits_is_a_422_not_a_500(api):
    r = api.post("/api/patients", json={"code": "P-1", "leg": dict(ORTHOSIS_LEG, thigh_mm=2**64)})
    assert r.status_code == 422


# -- stale plans -------------------------------------------------------------------------

def test_a_plan_is_stale_once_the_profile_changes_until_it_is_revalidated(store):
    p = store.create_patient("P-1", ORTHOSIS_LEG, "orthosis-2014")
    prof = store.patient_profile(p.id)
    assert prof == {"leg": ORTHOSIS_LEG, "device": "orthosis-2014"}
    plan = store.add_plan(p.id, "c", CIRCLE, None, True, {"valid": True}, prof)
    assert not plan.stale and plan.profile_hash == p.profile_hash == profile_hash(prof)

    store.update_patient(p.id, code="P-1", leg=ORTHOSIS_LEG, device="orthosis-2014", notes="new")
    assert not store.get_plan(plan.id).stale          # the notes are not the profile
    store.update_patient(p.id, code="P-1", leg=dict(ORTHOSIS_LEG, thigh_mm=351.0),
                         device="orthosis-2014")
    assert store.get_plan(plan.id).stale and [x.stale for x in store.list_plans(p.id)] == [True]
    fresh = store.revalidate_plan(plan.id, valid=False, validation={"valid": False},
                                  profile=store.patient_profile(p.id))
    assert not fresh.stale and not fresh.valid and fresh.validated_at > plan.validated_at
    store.update_patient(p.id, code="P-1", leg=ORTHOSIS_LEG, device="llr-ro-2018")
    assert store.get_plan(plan.id).stale               # another device is another profile


def test_a_plan_validated_against_an_old_profile_is_stored_stale(store):
    p = store.create_patient("P-1", ORTHOSIS_LEG, "orthosis-2014")
    before = store.patient_profile(p.id)
    store.update_patient(p.id, code="P-1", leg=dict(ORTHOSIS_LEG, hip_max_deg=60.0),
                         device="orthosis-2014")
    assert store.add_plan(p.id, "c", CIRCLE, None, True, {}, before).stale


def test_the_profile_hash_ignores_int_or_float_and_the_sign_of_zero():
    a = make_profile({"thigh_mm": 350, "hip_min_deg": -0.0, "posture": None}, "orthosis-2014")
    b = make_profile({"hip_min_deg": 0.0, "thigh_mm": 350.0}, "orthosis-2014")
    assert profile_hash(a) == profile_hash(b)
    assert profile_hash(a) != profile_hash(make_profile({"thigh_mm": 350.0}, "llr-ro-2018"))


def test_validation_reports_with_numpy_arrays_are_stored_as_plain_json(store):
    p = store.create_patient("P-1", ORTHOSIS_LEG, "orthosis-2014")
    report = {"valid": False, "checks": [{"worst": np.float64(np.inf), "ok": np.bool_(False)}],
              "samples": {"t_s": np.linspace(0, 1, 3), "points_mm": np.zeros((3, 2))}}
    plan = store.add_plan(p.id, "c", CIRCLE, None, False, report)
    got = store.get_plan(plan.id).validation
    assert got == {"valid": False, "checks": [{"worst": None, "ok": False}],
                   "samples": {"t_s": [0.0, 0.5, 1.0], "points_mm": [[0.0, 0.0]] * 3}}


def test_plans_are_found_only_under_their_patient(store):
    p = store.create_patient("P-1", ORTHOSIS_LEG, "orthosis-2014")
    q = store.create_patient("P-2", ORTHOSIS_LEG, "orthosis-2014")
    plan = store.add_plan(p.id, "c", CIRCLE, None, True, {})
    assert store.get_plan(plan.id, patient_id=p.id).id == plan.id
    with pytest.raises(NotFoundError, match="plan not found"):
        store.get_plan(plan.id, patient_id=q.id)
    with pytest.raises(NotFoundError, match="patient not found"):
        store.add_plan(10**9, "c", CIRCLE, None, True, {})
    with pytest.raises(NotFoundError, match="patient not found"):
        store.list_plans(10**9)


# -- sessions ----------------------------------------------------------------------------

T0 = datetime(2025, 3, 1, 9, 0, tzinfo=UTC)


def test_sessions_are_listed_per_patient_and_exported_as_csv(api):
    store = api.app.state.store
    p = new_patient(api, "P-1")
    q = new_patient(api, "P-2")
    a, b = _add_plans(store, p["id"])
    (c, _) = _add_plans(store, q["id"])
    store.record_session(a.id, started_at=T0, ended_at=T0 + timedelta(seconds=80),
                         cycles_completed=10, stopped_early=False)
    store.record_session(b.id, started_at=T0 + timedelta(hours=1),
                         ended_at=T0 + timedelta(hours=1, seconds=12.5), cycles_completed=2,
                         stopped_early=True)
    store.record_session(c.id, started_at=T0, ended_at=None, cycles_completed=0, stopped_early=True)
    running = store.start_session(a.id, started_at=T0 + timedelta(hours=2))
    done = store.finish_session(running.id, cycles_completed=3, stopped_early=False,
                                ended_at=T0 + timedelta(hours=2, seconds=30))
    assert done.duration_s == 30.0

    mine = api.get("/api/sessions", params={"patient": p["id"]}).json()
    assert [(s["plan_id"], s["plan_name"], s["cycles_completed"], s["stopped_early"]) for s in mine] == [
        (a.id, "largest circle", 10, False), (b.id, "line", 2, True), (a.id, "largest circle", 3, False)]
    assert mine[0]["duration_s"] == 80.0 and mine[0]["started_at"] == "2025-03-01T09:00:00+00:00"
    assert len(api.get("/api/sessions").json()) == 4

    r = api.get("/api/sessions.csv", params={"patient": p["id"]})
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/csv")
    rows = list(csv.DictReader(io.StringIO(r.text)))
    assert [(x["patient_code"], x["plan_name"], x["cycles_completed"], x["stopped_early"],
             x["duration_s"]) for x in rows] == [
        ("P-1", "largest circle", "10", "false", "80.000"), ("P-1", "line", "2", "true", "12.500"),
        ("P-1", "largest circle", "3", "false", "30.000")]
    everyone = list(csv.DictReader(io.StringIO(api.get("/api/sessions.csv").text)))
    assert len(everyone) == 4 and {x["ended_at"] for x in everyone if x["patient_code"] == "P-2"} == {""}


def test_csv_cells_cannot_become_spreadsheet_formulas(store):
    p = store.create_patient("P-1", ORTHOSIS_LEG, "orthosis-2014")
    plan = store.add_plan(p.id, '=HYPERLINK("http://x","y")', CIRCLE, None, True, {})
    store.record_session(plan.id, started_at=T0, ended_at=T0, cycles_completed=0, stopped_early=False)
    (row,) = csv.DictReader(io.StringIO(store.sessions_csv()))
    assert row["plan_name"] == "'" + '=HYPERLINK("http://x","y")'


def test_a_session_cannot_end_before_it_starts_or_count_negative_cycles(store):
    p = store.create_patient("P-1", ORTHOSIS_LEG, "orthosis-2014")
    plan = store.add_plan(p.id, "c", CIRCLE, None, True, {})
    with pytest.raises(ValueError, match="before"):
        store.record_session(plan.id, started_at=T0, ended_at=T0 - timedelta(seconds=1),
                             cycles_completed=0, stopped_early=False)
    with pytest.raises(ValueError, match="cycles_completed"):
        store.record_session(plan.id, started_at=T0, ended_at=T0, cycles_completed=-1,
                             stopped_early=False)
    assert store.list_sessions() == []


def test_deleting_a_patient_deletes_their_plans_and_sessions(store):
    p = store.create_patient("P-1", ORTHOSIS_LEG, "orthosis-2014")
    q = store.create_patient("P-2", ORTHOSIS_LEG, "orthosis-2014")
    for who in (p, q):
        plan = store.add_plan(who.id, "c", CIRCLE, None, True, {})
        store.record_session(plan.id, started_at=T0, ended_at=T0, cycles_completed=1,
                             stopped_early=False)
    store.delete_patient(p.id)
    with pytest.raises(NotFoundError):
        store.list_plans(p.id)
    assert [s.patient_id for s in store.list_sessions()] == [q.id]
    assert len(store.list_plans(q.id)) == 1
    with pytest.raises(NotFoundError):
        store.delete_patient(p.id)


def test_deleting_a_plan_keeps_its_sessions_in_the_history(store):
    p = store.create_patient("P-1", ORTHOSIS_LEG, "orthosis-2014")
    plan = store.add_plan(p.id, "c", CIRCLE, None, True, {})
    store.record_session(plan.id, started_at=T0, ended_at=T0, cycles_completed=1, stopped_early=False)
    store.delete_plan(plan.id)
    (s,) = store.list_sessions(p.id)
    assert s.plan_id is None and s.plan_name == "c"


# -- the database itself -----------------------------------------------------------------

def test_ids_are_never_reused(store):
    a = store.create_patient("P-1", ORTHOSIS_LEG, "orthosis-2014")
    store.delete_patient(a.id)
    assert store.create_patient("P-2", ORTHOSIS_LEG, "orthosis-2014").id > a.id


def test_everything_is_there_after_closing_and_reopening(db_url):
    s = Store(db_url)
    p = s.create_patient("P-1", ORTHOSIS_LEG, "orthosis-2014", "n")
    plan = s.add_plan(p.id, "c", CIRCLE, None, True, {"valid": True})
    s.close()
    s = Store(db_url)
    try:
        assert s.get_patient(p.id) == p and s.get_plan(plan.id) == plan
    finally:
        s.close()


def test_the_migrated_schema_matches_the_tables(store):
    from alembic.autogenerate import compare_metadata
    from alembic.runtime.migration import MigrationContext
    from alembic.script import ScriptDirectory

    from app.store import Base, _alembic_config

    assert store.revision == ScriptDirectory.from_config(_alembic_config()).get_current_head()
    with store._engine.connect() as c:
        assert compare_metadata(MigrationContext.configure(c), Base.metadata) == []


def test_a_database_from_a_newer_console_is_refused(db_url):
    s = Store(db_url)
    with s._write_engine.begin() as c:
        c.exec_driver_sql("UPDATE alembic_version SET version_num = 'ffffffff'")
    s.close()
    with pytest.raises(StoreError, match="ffffffff.*newer"):
        Store(db_url)


def _race(n, fn):
    """Run ``fn(i)`` in ``n`` threads released together; what each returned or raised."""
    barrier = threading.Barrier(n)
    results: list = [None] * n

    def run(i):
        barrier.wait()
        try:
            results[i] = fn(i)
        except (ConflictError, NotFoundError) as e:
            results[i] = e

    threads = [threading.Thread(target=run, args=(i,)) for i in range(n)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return results


def test_concurrent_updates_of_one_version_let_exactly_one_win(store):
    p = store.create_patient("P-1", ORTHOSIS_LEG, "orthosis-2014")
    results = _race(8, lambda i: store.update_patient(
        p.id, code="P-1", leg=ORTHOSIS_LEG, device="orthosis-2014", notes=f"writer {i}",
        expected_version=1))
    assert sorted(getattr(r, "field", "ok") for r in results) == ["ok"] + ["version"] * 7
    assert store.get_patient(p.id).version == 2


def test_concurrent_unconditional_updates_all_land(store):
    p = store.create_patient("P-1", ORTHOSIS_LEG, "orthosis-2014")
    results = _race(8, lambda i: store.update_patient(
        p.id, code="P-1", leg=ORTHOSIS_LEG, device="orthosis-2014", notes=f"writer {i}"))
    assert sorted(r.version for r in results) == list(range(2, 10))
    assert store.get_patient(p.id).version == 9


def test_concurrent_creates_of_one_code_let_exactly_one_win(store):
    results = _race(8, lambda i: store.create_patient("P-1", ORTHOSIS_LEG, "orthosis-2014",
                                                      f"writer {i}"))
    assert sorted(getattr(r, "field", "ok") for r in results) == ["code"] * 7 + ["ok"]
    assert len(store.list_patients()) == 1


def test_sqlite_is_opened_with_wal_full_sync_foreign_keys_and_a_busy_timeout(tmp_path):
    path = tmp_path / "sub" / DB_FILENAME
    s = Store(sqlite_url(path))
    try:
        with s._engine.connect() as c:
            pragma = {k: c.exec_driver_sql(f"PRAGMA {k}").scalar()
                      for k in ("journal_mode", "synchronous", "foreign_keys", "busy_timeout")}
        assert pragma == {"journal_mode": "wal", "synchronous": 2, "foreign_keys": 1,
                          "busy_timeout": 30000}
        assert path.stat().st_mode & 0o777 == 0o600
        assert s.integrity_check() == ["ok"]
    finally:
        s.close()


def test_the_store_is_in_the_data_dir_unless_a_url_is_set(tmp_path, monkeypatch):
    from app.settings import Settings
    from app.store import database_url

    monkeypatch.delenv("REHAB_CONSOLE_DATABASE_URL", raising=False)
    assert database_url(Settings(data_dir=tmp_path)) == sqlite_url(tmp_path / "rehab.sqlite3")
    monkeypatch.setenv("REHAB_CONSOLE_DATABASE_URL", "postgresql://u@127.0.0.1/db")
    assert database_url(Settings(data_dir=tmp_path)) == "postgresql://u@127.0.0.1/db"
    with pytest.raises(StoreError, match="file"):
        Store("sqlite://")


def test_the_migrations_ship_inside_the_package_and_run_from_the_alembic_command(tmp_path):
    import app

    assert MIGRATIONS_DIR.parent == Path(app.__file__).resolve().parent
    assert (MIGRATIONS_DIR / "env.py").is_file() and (MIGRATIONS_DIR / "script.py.mako").is_file()
    env = dict(os.environ, REHAB_CONSOLE_DATABASE_URL=sqlite_url(tmp_path / "cli.sqlite3"))
    cmd = [sys.executable, "-m", "alembic", "-c", str(MIGRATIONS_DIR / "alembic.ini")]
    subprocess.run(cmd + ["upgrade", "head"], env=env, cwd=ROOT, check=True, capture_output=True)
    out = subprocess.run(cmd + ["current"], env=env, cwd=ROOT, check=True, capture_output=True,
                         text=True).stdout
    from alembic.script import ScriptDirectory

    from app.store import _alembic_config

    head = ScriptDirectory.from_config(_alembic_config()).get_current_head()
    assert f"{head} (head)" in out
    sql = subprocess.run(cmd + ["upgrade", "head", "--sql"], env=env, cwd=ROOT, check=True,
                         capture_output=True, text=True).stdout
    assert "CREATE TABLE patients" in sql


def test_a_playback_is_recorded_under_a_plan_only_when_it_is_that_plan(api):
    """POST /api/playback with plan_id records a session of that plan: it must be the
    plan's trajectory on its patient's stored leg, current and valid; anything else is a
    409 (404 for an unknown plan) and records nothing."""
    p = new_patient(api, "PB-1")
    c = api.post("/api/plans/circles", json={"leg": ORTHOSIS_LEG}).json()["largest"]
    traj = {"kind": "circle", "center_mm": c["center_mm"], "radius_mm": c["radius_mm"] - 10,
            "period_s": 20.0}
    plan = api.post(f"/api/patients/{p['id']}/plans", json={"name": "circle", "trajectory": traj})
    assert plan.status_code == 201 and plan.json()["valid"] is True, plan.text
    pid = plan.json()["id"]
    body = {"leg": ORTHOSIS_LEG, "trajectory": traj, "patient_id": p["id"], "plan_id": pid}

    def sessions() -> int:
        return len(api.get("/api/sessions", params={"patient_id": p["id"]}).json())

    try:
        for change, needle in (({"trajectory": {**traj, "radius_mm": traj["radius_mm"] - 5}}, "trajectory"),
                               ({"leg": {**ORTHOSIS_LEG, "thigh_mm": ORTHOSIS_LEG["thigh_mm"] + 10}}, "leg"),
                               ({"limits": {"margin_deg": 1}}, "limits")):
            r = api.post("/api/playback", json={**body, **change})
            assert r.status_code == 409, (change, r.text)
            assert needle in r.json()["detail"]["message"]
        assert api.post("/api/playback", json={**body, "plan_id": 10**6}).status_code == 404
        assert sessions() == 0
        r = api.post("/api/playback", json=body)
        assert r.status_code == 200, r.text
        assert r.json()["what"]["plan"] == {"id": pid, "name": "circle"}
        assert r.json()["what"]["patient"] == {"id": p["id"], "code": "PB-1"}
        halt(api)
        assert sessions() == 1
        # the player calls its finish listeners (which close the session) just after it
        # reaches idle: wait for the session's end, not only the player's
        deadline = time.monotonic() + 30.0
        while (s := api.get("/api/sessions", params={"patient_id": p["id"]}).json()[0])["ended_at"] is None \
                and time.monotonic() < deadline:
            time.sleep(0.02)
        assert s["stopped_early"] is True, s
        # the query names: patient and patient_id filter alike; two different ones are a 422
        assert api.get("/api/sessions", params={"patient": p["id"]}).json() == \
            api.get("/api/sessions", params={"patient_id": p["id"]}).json()
        r = api.get("/api/sessions", params={"patient": p["id"], "patient_id": p["id"] + 1})
        assert r.status_code == 422 and r.json()["detail"][0]["field"] == "patient_id"
        assert api.get("/api/sessions.csv", params={"patient_id": p["id"]}).text.count("\n") == 2
        # a changed profile makes the plan stale: not played as that plan
        upd = api.put(f"/api/patients/{p['id']}",
                      json={"code": "PB-1", "leg": {**ORTHOSIS_LEG, "hip_max_deg": 60}})
        assert upd.status_code == 200
        r = api.post("/api/playback", json=body)
        assert r.status_code == 409 and r.json()["detail"]["stale"] is True
    finally:
        halt(api)


def test_the_report_of_a_played_session_draws_the_planned_path(api):
    """A console play keeps no trace: its report draws the planned path from the session's
    trajectory (sampled at 50 Hz), inside the workspace outline."""
    p = new_patient(api, "PB-2")
    c = api.post("/api/plans/circles", json={"leg": ORTHOSIS_LEG}).json()["largest"]
    traj = {"kind": "circle", "center_mm": c["center_mm"], "radius_mm": c["radius_mm"] - 10,
            "period_s": 20.0}
    try:
        r = api.post("/api/playback", json={"leg": ORTHOSIS_LEG, "trajectory": traj, "patient_id": p["id"]})
        assert r.status_code == 200, r.text
    finally:
        halt(api)
    sid = api.get("/api/sessions", params={"patient_id": p["id"]}).json()[0]["id"]
    html = api.get(f"/api/sessions/{sid}/report.html").text
    assert "planned path" in html and "measured path" not in html
    # the planned path holds the circle: a lap of it (20 s at 50 Hz) on the circle its
    # bounding box draws (the ramps in and out of the circle lie inside it)
    pts = re.findall(r'<polyline points="([^"]+)"', html)
    assert len(pts) == 1
    xy = np.array([[float(v) for v in q.split(",")] for q in pts[0].split()])
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    r_px = np.hypot(*(xy - (lo + hi) / 2).T)
    assert abs((hi - lo)[0] - (hi - lo)[1]) < 0.2  # 0.1 px: the report writes one decimal
    assert np.sum(np.abs(r_px - (hi - lo)[0] / 2) < 0.2) >= 20 * 50


def test_a_plan_is_read_and_deleted_by_id_and_its_sessions_stay(api):
    p = new_patient(api, "PD-1")
    q = new_patient(api, "PD-2")
    c = api.post("/api/plans/circles", json={"leg": ORTHOSIS_LEG}).json()["largest"]
    traj = {"kind": "circle", "center_mm": c["center_mm"], "radius_mm": c["radius_mm"] - 10, "period_s": 20}
    made = api.post(f"/api/patients/{p['id']}/plans", json={"name": "keep", "trajectory": traj}).json()
    gone = api.post(f"/api/patients/{p['id']}/plans",
                    json={"name": "drop", "trajectory": {**traj, "period_s": 0.5}}).json()
    assert made["valid"] is True and gone["valid"] is False
    one = api.get(f"/api/patients/{p['id']}/plans/{gone['id']}")
    assert one.status_code == 200 and one.json() == [x for x in api.get(
        f"/api/patients/{p['id']}/plans").json() if x["id"] == gone["id"]][0]
    # why it is not valid travels with it: the failed checks
    assert "joint_speed" in {ch["name"] for ch in one.json()["validation"]["checks"] if not ch["ok"]}
    api.app.state.store.record_session(gone["id"], started_at=T0, ended_at=T0 + timedelta(seconds=5),
                                       cycles_completed=1, stopped_early=False)
    assert api.get(f"/api/patients/{q['id']}/plans/{gone['id']}").status_code == 404  # not q's
    assert api.delete(f"/api/patients/{q['id']}/plans/{gone['id']}").status_code == 404
    assert api.delete(f"/api/patients/{p['id']}/plans/{gone['id']}").status_code == 204
    assert api.get(f"/api/patients/{p['id']}/plans/{gone['id']}").status_code == 404
    assert api.delete(f"/api/patients/{p['id']}/plans/{gone['id']}").status_code == 404
    assert [x["id"] for x in api.get(f"/api/patients/{p['id']}/plans").json()] == [made["id"]]
    history = api.get("/api/sessions", params={"patient": p["id"]}).json()
    assert len(history) == 1 and history[0]["plan_id"] is None and history[0]["plan_name"] == "drop"


def test_a_stored_plan_plays_with_its_options_in_the_body(api):
    """POST .../plans/{id}/play {speed, loop}: the body is read (it used to be ignored);
    the old query parameters still work and must agree with the body."""
    p = new_patient(api, "PP-1")
    c = api.post("/api/plans/circles", json={"leg": ORTHOSIS_LEG}).json()["largest"]
    traj = {"kind": "circle", "center_mm": c["center_mm"], "radius_mm": c["radius_mm"] - 10, "period_s": 20}
    pid = api.post(f"/api/patients/{p['id']}/plans", json={"name": "c", "trajectory": traj}).json()["id"]
    url = f"/api/patients/{p['id']}/plans/{pid}/play"
    try:
        r = api.post(url, json={"speed": 1.5, "loop": True})
        assert r.status_code == 200, r.text
        assert r.json()["speed"] == 1.5 and r.json()["loop"] is True
        assert r.json()["what"]["plan"]["name"] == "c" and r.json()["what"]["patient"]["code"] == "PP-1"
        # another plan's play while this one moves is refused (stop it first), and says so
        r = api.post(url, json={})
        assert r.status_code == 409 and "stop it first" in r.json()["detail"]["message"]
        halt(api)
        r = api.post(url, json={})
        assert r.status_code == 200 and r.json()["speed"] == 1.0 and r.json()["loop"] is False
        # x10 (a 2 s lap) fails the plan's checks: refused with its own reason, the speed kept
        r = api.post("/api/playback/speed", json={"speed": 10})
        assert r.status_code == 409, r.text
        [item] = r.json()["errors"]
        assert (item["reason"], item["field"], item["value"]) == ("speed_refused", "speed", 10)
        assert item["params"]["failed"] == r.json()["detail"]["failed"] and item["params"]["failed"]
        assert item["msg"].startswith("speed x10 refused: the plan fails ")
        assert api.get("/api/playback").json()["speed"] == 1.0
        halt(api)
        assert api.post(url + "?speed=2").json()["speed"] == 2.0
        halt(api)
        r = api.post(url + "?speed=2", json={"speed": 3})
        assert r.status_code == 422 and r.json()["detail"][0]["field"] == "speed"
        r = api.post(url, json={"speed": 11})
        assert r.status_code == 422 and r.json()["detail"][0]["field"] == "speed"
        r = api.post(url, json={"speed": 1, "extra": 1})
        assert r.status_code == 422
    finally:
        halt(api)


def halt(api) -> None:
    """Stop the leg's player and wait until it is at rest (a stop decelerates first)."""
    api.post("/api/playback/stop")
    assert api.app.state.player.wait_for_state("idle", 30.0)


# -- the patient's own limits (migration 0005) and console plays as sessions (issue 14 item 7)

PATIENT_LIMITS = {"margin_deg": 7.5, "knee_max_speed_dps": 40.0, "hip_max_torque_nm": 30.0,
                  "comfort_pct": 65.0}


def test_a_patients_limits_are_stored_restored_kept_by_an_update_without_them_and_exported(api):
    p = new_patient(api, "PL-1", limits=PATIENT_LIMITS)
    assert p["limits"] == PATIENT_LIMITS
    assert api.get(f"/api/patients/{p['id']}").json()["limits"] == PATIENT_LIMITS
    # an update that leaves them out keeps them; one that gives them replaces them
    up = api.put(f"/api/patients/{p['id']}", json={"code": "PL-1", "leg": ORTHOSIS_LEG, "notes": "n"})
    assert up.status_code == 200 and up.json()["limits"] == PATIENT_LIMITS
    up = api.put(f"/api/patients/{p['id']}", json={"code": "PL-1", "leg": ORTHOSIS_LEG,
                                                   "limits": {"comfort_pct": 90}})
    assert up.json()["limits"] == {"comfort_pct": 90.0}
    assert up.json()["profile_hash"] == p["profile_hash"]  # limits are not the profile: no plan goes stale
    up = api.put(f"/api/patients/{p['id']}", json={"code": "PL-1", "leg": ORTHOSIS_LEG, "limits": None})
    assert up.json()["limits"] is None
    # export and import carry them
    api.put(f"/api/patients/{p['id']}", json={"code": "PL-1", "leg": ORTHOSIS_LEG, "limits": PATIENT_LIMITS})
    doc = api.get(f"/api/patients/{p['id']}/export").json()
    assert doc["patient"]["limits"] == PATIENT_LIMITS
    r = api.post("/api/patients/import?on_conflict=suffix", json=doc)
    assert r.status_code == 201 and r.json()["limits"] == PATIENT_LIMITS and r.json()["code"] == "PL-1-2"


@pytest.mark.parametrize("field, value, allowed", [("comfort_pct", 0, "1"), ("comfort_pct", 101, "100"),
                                                   ("knee_max_speed_dps", -1, "0"), ("margin_deg", 31, "30")])
def test_a_limit_out_of_range_is_a_422_naming_it_and_its_range(api, field, value, allowed):
    r = api.post("/api/patients", json={"code": "PL-2", "leg": ORTHOSIS_LEG, "limits": {field: value}})
    assert_422_names(r, f"limits.{field}", allowed)
    assert api.get("/api/patients", params={"code": "PL-2"}).json() == []


def test_a_console_play_with_a_patient_and_no_plan_is_a_session_of_that_patient(api):
    p = new_patient(api, "PS-1")
    c = api.post("/api/plans/circles", json={"leg": ORTHOSIS_LEG}).json()["largest"]
    traj = {"kind": "circle", "center_mm": c["center_mm"], "radius_mm": c["radius_mm"] - 10, "period_s": 20.0}
    try:
        r = api.post("/api/playback", json={"leg": ORTHOSIS_LEG, "trajectory": traj})
        assert r.status_code == 200, r.text
        halt(api)
        assert api.get("/api/sessions", params={"patient_id": p["id"]}).json() == []  # no patient: none
        r = api.post("/api/playback", json={"leg": ORTHOSIS_LEG, "trajectory": traj, "patient_id": p["id"]})
        assert r.status_code == 200, r.text
        halt(api)
        # the player's finish listener closes the session on its own thread: wait for it
        deadline = time.monotonic() + 30
        while True:
            (s,) = api.get("/api/sessions", params={"patient_id": p["id"]}).json()
            if s["ended_at"] is not None or time.monotonic() > deadline:
                break
            time.sleep(0.05)
        assert s["plan_id"] is None and s["patient_id"] == p["id"] and s["stopped_early"] is True
        assert s["plan_name"].startswith("circle r ") and s["ended_at"] is not None
    finally:
        halt(api)


def test_migration_0005_adds_the_patients_limits_keeping_every_patient(tmp_path):
    from alembic import command

    from app.store import _alembic_config, _make_engine

    url = sqlite_url(tmp_path / "old.sqlite3")
    eng = _make_engine(url).execution_options(rehab_write=True)
    with eng.connect() as conn, conn.begin():
        command.upgrade(_alembic_config(conn), "0003")
        conn.exec_driver_sql("INSERT INTO patients (code, leg, device, notes, created_at, updated_at,"
                             " version) VALUES ('P-1', '{}', 'orthosis-2014', 'n', '2025-01-01', "
                             "'2025-01-01', 2)")
    eng.dispose()
    s = Store(url)
    try:
        assert s.revision >= "0005"
        (p,) = s.list_patients()
        assert (p.code, p.notes, p.version, p.limits) == ("P-1", "n", 2, None)
        q = s.update_patient(p.id, code="P-1", leg=dict(ORTHOSIS_LEG), device="orthosis-2014",
                             limits={"comfort_pct": 70.0})
        assert s.get_patient(q.id).limits == {"comfort_pct": 70.0}
    finally:
        s.close()
