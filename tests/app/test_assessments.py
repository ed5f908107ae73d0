"""Assessments: ROM measurements, the lower-extremity Fugl-Meyer score and scored tests.
A ROM assessment proposes limits clipped to the device's range and the workspace area
before and after; the patient's limits and workspace change only when the therapist
accepts, and then equal the proposal.  Migration 0004 upgrades a database at 0003
keeping every row."""

from __future__ import annotations

import sqlite3
from datetime import UTC, datetime, timedelta

import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from app.settings import Settings
from app.store import DB_FILENAME, Store, sqlite_url
from tests.app.test_store import db_url  # noqa: F401 - the SQLite / PostgreSQL database fixture
from tests.conftest import ORTHOSIS_LEG

LIMITS = ("hip_min_deg", "hip_max_deg", "knee_min_deg", "knee_max_deg")


@pytest.fixture(scope="module")
def c(tmp_path_factory):
    d = tmp_path_factory.mktemp("assess")
    app = create_app(Settings(data_dir=d, enable_viewer=False))
    with TestClient(app, base_url="http://127.0.0.1:8000") as client:
        client.data_dir = d
        yield client
    app.state.store.close()


def _patient(c, code):
    r = c.post("/api/patients", json={"code": code, "leg": ORTHOSIS_LEG})
    assert r.status_code == 201, r.text
    return r.json()


def _area(c, leg, device="orthosis-2014"):
    r = c.post("/api/workspace", json={"leg": leg, "device": device})
    assert r.status_code == 200, r.text
    return r.json()["area_mm2"]


def _field_error(r):
    assert r.status_code == 422, r.text
    return r.json()["detail"][0]


@pytest.mark.parametrize("score", [-1, 35, 3.5, "20", True])
def test_a_fugl_meyer_score_outside_0_to_34_or_not_whole_is_a_422_naming_the_field_and_range(c, score):
    p = _patient(c, f"FM-{abs(hash(repr(score))) % 10**6}")
    e = _field_error(c.post(f"/api/patients/{p['id']}/assessments",
                            json={"date": "2025-03-01", "kind": "fugl-meyer-le", "values": {"score": score}}))
    assert e["field"] == "values.score"
    if isinstance(score, int) and not isinstance(score, bool):
        assert "<= 34" in e["allowed"] and ">= 0" in e["allowed"]
    assert c.get(f"/api/patients/{p['id']}/assessments").json() == []


def test_fugl_meyer_scores_0_and_34_and_a_scored_test_are_stored_as_given(c):
    p = _patient(c, "FM-OK")
    for day, score in (("2025-03-01", 0), ("2025-04-01", 34)):
        r = c.post(f"/api/patients/{p['id']}/assessments",
                   json={"date": day, "kind": "fugl-meyer-le", "values": {"score": score}})
        assert r.status_code == 201, r.text
        assert r.json()["proposal"] is None
    r = c.post(f"/api/patients/{p['id']}/assessments",
               json={"date": "2025-03-15", "kind": "scored-test", "notes": "with a frame",
                     "values": {"name": "Berg balance", "score": 41, "max": 56}})
    assert r.status_code == 201, r.text
    got = c.get(f"/api/patients/{p['id']}/assessments").json()
    assert [(a["date"], a["kind"], a["values"]) for a in got] == [
        ("2025-03-01", "fugl-meyer-le", {"score": 0}),
        ("2025-03-15", "scored-test", {"name": "Berg balance", "score": 41.0, "max": 56.0}),
        ("2025-04-01", "fugl-meyer-le", {"score": 34})]
    only = c.get(f"/api/patients/{p['id']}/assessments?kind=scored-test").json()
    assert [a["values"]["name"] for a in only] == ["Berg balance"]
    e = _field_error(c.post(f"/api/patients/{p['id']}/assessments",
                            json={"date": "2025-03-15", "kind": "scored-test",
                                  "values": {"name": "Berg", "score": 57, "max": 56}}))
    assert e["field"] == "values" and "above max" in e["msg"]
    # a bool or a text is not a score (schemathesis found false stored as 0.0)
    for bad in ({"score": False}, {"max": True}, {"score": "41"}):
        r = c.post(f"/api/patients/{p['id']}/assessments",
                   json={"date": "2025-03-15", "kind": "scored-test",
                         "values": {"name": "Berg", "score": 41, "max": 56, **bad}})
        assert r.status_code == 422, (bad, r.text)
        assert _field_error(r)["field"] == f"values.{next(iter(bad))}", r.text
    assert len(c.get(f"/api/patients/{p['id']}/assessments?kind=scored-test").json()) == 1


def test_a_bad_date_kind_or_empty_rom_is_a_422_naming_the_field(c):
    p = _patient(c, "BAD-IN")
    url = f"/api/patients/{p['id']}/assessments"
    future = (datetime.now(UTC).date() + timedelta(days=3)).isoformat()
    rom = {"source": "goniometer", "knee_flexion_deg": 100}
    for day in (future, "1899-12-31", "2025-13-01"):
        assert _field_error(c.post(url, json={"date": day, "kind": "rom", "values": rom}))["field"] == "date"
    e = _field_error(c.post(url, json={"date": "2025-01-01", "kind": "mood", "values": {}}))
    assert e["field"] == "kind" and "'rom'" in e["allowed"]
    e = _field_error(c.post(url, json={"date": "2025-01-01", "kind": "rom",
                                       "values": {"source": "goniometer"}}))
    assert e["field"] == "values" and "at least one" in e["msg"]
    e = _field_error(c.post(url, json={"date": "2025-01-01", "kind": "rom",
                                       "values": {"source": "tape", "knee_flexion_deg": 90}}))
    assert e["field"] == "values.source"
    e = _field_error(c.post(url, json={"date": "2025-01-01", "kind": "rom",
                                       "values": {"source": "device", "knee_flexion_deg": 181}}))
    assert e["field"] == "values.knee_flexion_deg" and "<= 180" in e["allowed"]
    assert c.get(url).json() == []
    assert c.post("/api/patients/999999/assessments",
                  json={"date": "2025-01-01", "kind": "rom", "values": rom}).status_code == 404


def test_a_rom_assessment_changes_neither_limits_nor_workspace_until_accepted_and_then_equals_the_proposal(c):
    p = _patient(c, "ROM-1")
    url = f"/api/patients/{p['id']}/assessments"
    area0 = _area(c, p["leg"])
    # hip flexion 95 is beyond the orthosis (0..70): clipped, and said so
    r = c.post(url, json={"date": "2025-05-02", "kind": "rom", "values": {
        "source": "goniometer", "hip_flexion_deg": 95, "knee_flexion_deg": 105, "knee_extension_deg": -15}})
    assert r.status_code == 201, r.text
    a = r.json()
    prop = a["proposal"]
    assert prop["acceptable"] and prop["problems"] == []
    assert prop["before"] == {k: ORTHOSIS_LEG[k] for k in LIMITS}
    assert prop["after"] == {"hip_min_deg": 0.0, "hip_max_deg": 70.0, "knee_min_deg": -105.0,
                             "knee_max_deg": -15.0}
    assert [(x["field"], x["measured_deg"], x["proposed_deg"]) for x in prop["clipped"]] == [
        ("hip_max_deg", 95.0, 70.0)]
    assert "0..70 deg" in prop["clipped"][0]["reason"]
    assert prop["unchanged"] == ["hip_min_deg"]
    assert prop["workspace_before"]["area_mm2"] == pytest.approx(area0, rel=1e-12)
    expect_after = _area(c, {**ORTHOSIS_LEG, **prop["after"]})
    assert prop["workspace_after"]["area_mm2"] == pytest.approx(expect_after, rel=1e-12)
    assert expect_after < area0   # a smaller knee range, a smaller workspace
    assert prop["area_change_mm2"] == pytest.approx(expect_after - area0, rel=1e-9)
    # nothing changed yet
    now = c.get(f"/api/patients/{p['id']}").json()
    assert now["leg"] == p["leg"] and now["version"] == p["version"]
    assert _area(c, now["leg"]) == area0
    # accepting needs a reason
    acc = f"{url}/{a['id']}/accept"
    assert _field_error(c.post(acc, json={}))["field"] == "reason"
    assert _field_error(c.post(acc, json={"reason": "   "}))["field"] == "reason"
    assert c.get(f"/api/patients/{p['id']}").json()["leg"] == p["leg"]
    r = c.post(acc, json={"reason": "new goniometer readings"})
    assert r.status_code == 200, r.text
    after = c.get(f"/api/patients/{p['id']}").json()
    assert {k: after["leg"][k] for k in LIMITS} == prop["after"]
    assert {k: v for k, v in after["leg"].items() if k not in LIMITS} == \
        {k: v for k, v in p["leg"].items() if k not in LIMITS}
    assert after["version"] == p["version"] + 1
    assert _area(c, after["leg"]) == pytest.approx(prop["workspace_after"]["area_mm2"], rel=1e-12)
    got = c.get(f"{url}/{a['id']}").json()
    assert got["accepted_by"] == "local" and got["accept_reason"] == "new goniometer readings"
    # once only
    r = c.post(acc, json={"reason": "again"})
    assert r.status_code == 409 and "accepted already" in r.text
    assert c.get(f"/api/patients/{p['id']}").json()["version"] == after["version"]


def test_a_proposal_made_before_the_patient_changed_is_refused_and_changes_nothing(c):
    p = _patient(c, "ROM-STALE")
    url = f"/api/patients/{p['id']}/assessments"
    a = c.post(url, json={"date": "2025-05-02", "kind": "rom",
                          "values": {"source": "device", "knee_flexion_deg": 90}}).json()
    r = c.put(f"/api/patients/{p['id']}",
              json={"code": "ROM-STALE", "leg": {**ORTHOSIS_LEG, "thigh_mm": 360.0}})
    assert r.status_code == 200
    changed = r.json()
    r = c.post(f"{url}/{a['id']}/accept", json={"reason": "x"})
    assert r.status_code == 409 and r.json()["detail"][0]["field"] == "version"
    assert c.get(f"/api/patients/{p['id']}").json() == changed
    assert c.get(f"{url}/{a['id']}").json()["accepted_at"] is None


def test_a_proposal_that_leaves_no_range_cannot_be_accepted(c):
    p = _patient(c, "ROM-NONE")
    url = f"/api/patients/{p['id']}/assessments"
    # a knee that flexes 5 deg and stops 10 deg short of straight: min -5 is not below max -10
    a = c.post(url, json={"date": "2025-05-02", "kind": "rom", "values": {
        "source": "goniometer", "knee_flexion_deg": 5, "knee_extension_deg": -10}}).json()
    assert not a["proposal"]["acceptable"] and a["proposal"]["workspace_after"] is None
    assert "no knee range" in a["proposal"]["problems"][0]
    r = c.post(f"{url}/{a['id']}/accept", json={"reason": "x"})
    assert r.status_code == 409
    assert c.get(f"/api/patients/{p['id']}").json()["leg"] == p["leg"]


def test_a_knee_hyperextension_reading_is_clipped_to_the_device_s_least_flexed_knee(c):
    p = _patient(c, "ROM-HYPER")
    a = c.post(f"/api/patients/{p['id']}/assessments", json={"date": "2025-05-02", "kind": "rom", "values": {
        "source": "goniometer", "knee_extension_deg": 5}}).json()
    clip = a["proposal"]["clipped"]
    assert a["proposal"]["after"]["knee_max_deg"] == -10.0   # orthosis-2014 knee: -130..-10 deg
    assert [(x["field"], x["measured_deg"]) for x in clip] == [("knee_max_deg", 5.0)]
    assert "-130..-10 deg" in clip[0]["reason"]


def test_a_deleted_assessment_is_gone_and_its_trail_stays(c):
    p = _patient(c, "DEL-1")
    url = f"/api/patients/{p['id']}/assessments"
    a = c.post(url, json={"date": "2025-05-02", "kind": "fugl-meyer-le", "values": {"score": 20}}).json()
    assert c.delete(f"{url}/{a['id']}", headers={"X-Audit-Reason": "entered twice"}).status_code == 204
    assert c.get(f"{url}/{a['id']}").status_code == 404
    assert c.delete(f"{url}/{a['id']}").status_code == 404
    trail = c.get(f"/api/patients/{p['id']}/audit").json()
    assert [x["action"] for x in trail] == ["patient.create", "assessment.create", "assessment.delete"]
    assert trail[-1]["reason"] == "entered twice" and trail[-1]["detail"]["values"] == {"score": 20}
    other = _patient(c, "DEL-2")
    b = c.post(url, json={"date": "2025-05-02", "kind": "fugl-meyer-le", "values": {"score": 3}}).json()
    # another patient's id does not reach it
    assert c.get(f"/api/patients/{other['id']}/assessments/{b['id']}").status_code == 404
    assert c.delete(f"/api/patients/{other['id']}/assessments/{b['id']}").status_code == 404


def test_migration_0004_upgrades_a_database_at_0003_keeping_every_row(tmp_path):
    from alembic import command

    from app.store import _alembic_config, _make_engine

    url = sqlite_url(tmp_path / "old.sqlite3")
    eng = _make_engine(url).execution_options(rehab_write=True)
    with eng.connect() as conn, conn.begin():
        command.upgrade(_alembic_config(conn), "0003")
        conn.exec_driver_sql("INSERT INTO patients (code, leg, device, notes, created_at, updated_at,"
                             " version) VALUES ('P-1', '{}', 'orthosis-2014', 'n', '2025-01-01', "
                             "'2025-01-01', 1), ('P-2', '{}', 'llr-ro-2018', '', '2025-01-02', "
                             "'2025-01-02', 3)")
        conn.exec_driver_sql("INSERT INTO plans (patient_id, name, trajectory, valid, created_at)"
                             " VALUES (1, 'c', '{}', 1, '2025-01-01')")
        conn.exec_driver_sql("INSERT INTO sessions (plan_id, patient_id, plan_name, started_at, "
                             "ended_at, cycles_completed, stopped_early, kind, ended) VALUES "
                             "(1, 1, 'c', '2025-01-01', '2025-01-01 00:01:00', 3, 0, 'run', 'completed')")
        conn.exec_driver_sql("INSERT INTO session_traces (session_id, seq, samples, data) "
                             "VALUES (1, 0, 2, x'0102')")
        conn.exec_driver_sql("INSERT INTO users (username, role, password_hash, disabled, failed_logins,"
                             " created_at, password_changed_at) VALUES ('ada', 'administrator', "
                             "'$argon2id$x', 0, 0, '2025-01-01', '2025-01-01')")
        conn.exec_driver_sql("INSERT INTO auth_tokens (user_id, kind, name, token_hash, created_at) "
                             "VALUES (1, 'api', 't', 'ab', '2025-01-01')")
        conn.exec_driver_sql("INSERT INTO audit (at, user, action, target, patient_id, reason) VALUES "
                             "('2025-01-01', 'ada', 'patient.create', 'patient/1', 1, NULL), "
                             "('2025-01-02', 'ada', 'plan.create', 'plan/1', 1, 'why')")
    eng.dispose()
    tables = ("patients", "plans", "sessions", "session_traces", "users", "auth_tokens", "audit")

    def rows(path):
        db = sqlite3.connect(path)
        try:
            return {t: db.execute(f"SELECT * FROM {t} ORDER BY id").fetchall() for t in tables}
        finally:
            db.close()

    before = rows(tmp_path / "old.sqlite3")
    s = Store(url)
    try:
        assert s.revision >= "0004"  # the head; 0004 on the way
        after = rows(tmp_path / "old.sqlite3")
        for t in tables:  # every row kept; later migrations only add columns at the end
            assert len(after[t]) == len(before[t]), t
            assert [r[:len(b)] for r, b in zip(after[t], before[t], strict=True)] == before[t], t
        # 0004's two new audit columns, null for every old record
        assert all(r[len(b):len(b) + 2] == (None, None) for r, b in zip(after["audit"], before["audit"],
                                                                       strict=True))
        assert [x["action"] for x in s.list_audit()] == ["patient.create", "plan.create"]
        assert s.list_assessments(1) == []
        assert s.integrity_check() == ["ok"]
    finally:
        s.close()
    db = sqlite3.connect(tmp_path / "old.sqlite3")
    try:   # still append-only after the new columns
        for sql in ("UPDATE audit SET user = 'mallory'", "DELETE FROM audit"):
            with pytest.raises(sqlite3.DatabaseError, match="append-only"):
                db.execute(sql)
    finally:
        db.close()


def test_the_database_has_an_assessments_table_with_its_patient_foreign_key(c):
    db = sqlite3.connect(c.data_dir / DB_FILENAME)
    try:
        fks = db.execute("PRAGMA foreign_key_list(assessments)").fetchall()
    finally:
        db.close()
    assert [(f[2], f[3], f[4], f[6]) for f in fks] == [("patients", "patient_id", "id", "CASCADE")]


def test_migration_0004_keeps_every_row_on_each_backend(db_url):  # noqa: F811
    """The same upgrade through SQLAlchemy (SQLite here; PostgreSQL when
    REHAB_CONSOLE_TEST_POSTGRES_URL is set): rows written at 0003 are all there at 0004,
    the audit rows with the two new columns null, and the trail still append-only."""
    from alembic import command
    from sqlalchemy import MetaData, select
    from sqlalchemy.exc import DBAPIError

    from app.store import _alembic_config, _make_engine

    t0 = datetime(2025, 1, 1, tzinfo=UTC)
    eng = _make_engine(db_url).execution_options(rehab_write=True)
    with eng.connect() as conn, conn.begin():
        command.upgrade(_alembic_config(conn), "0003")
    md = MetaData()
    md.reflect(eng, only=["patients", "plans", "sessions", "users", "audit"])
    t = md.tables
    with eng.begin() as conn:
        conn.execute(t["patients"].insert(), [
            {"code": "P-1", "leg": {"thigh_mm": 350.0}, "device": "orthosis-2014", "notes": "n",
             "created_at": t0, "updated_at": t0, "version": 1},
            {"code": "P-2", "leg": {}, "device": "llr-ro-2018", "notes": "", "created_at": t0,
             "updated_at": t0, "version": 3}])
        pid = conn.execute(select(t["patients"].c.id).where(t["patients"].c.code == "P-1")).scalar_one()
        conn.execute(t["plans"].insert(), [{"patient_id": pid, "name": "c", "trajectory": {"kind": "circle"},
                                            "valid": True, "created_at": t0}])
        conn.execute(t["sessions"].insert(), [{"patient_id": pid, "plan_name": "c", "started_at": t0,
                                               "cycles_completed": 3, "stopped_early": False,
                                               "kind": "run", "ended": "completed"}])
        conn.execute(t["users"].insert(), [{"username": "ada", "role": "administrator", "password_hash": "x",
                                            "disabled": False, "failed_logins": 0, "created_at": t0,
                                            "password_changed_at": t0}])
        conn.execute(t["audit"].insert(), [
            {"at": t0, "user": "ada", "action": "patient.create", "target": "patient/1", "patient_id": pid},
            {"at": t0, "user": "ada", "action": "plan.create", "target": "plan/1", "patient_id": pid,
             "reason": "why", "detail": {"a": 1}}])

    def rows(engine, names):
        with engine.connect() as conn:
            return {n: [tuple(r) for r in conn.execute(select(*[t[n].c[k] for k in t[n].c.keys()])
                                                         .order_by(t[n].c.id))] for n in names}

    names = ("patients", "plans", "sessions", "users", "audit")
    before = rows(eng, names)
    eng.dispose()
    s = Store(db_url)
    try:
        assert s.revision >= "0004"  # the head; 0004 on the way
        eng2 = _make_engine(db_url)
        try:
            assert rows(eng2, names) == before
            with eng2.connect() as conn:
                new_cols = conn.exec_driver_sql("SELECT imported_at, original_id FROM audit").fetchall()
            assert [tuple(r) for r in new_cols] == [(None, None), (None, None)]
            for sql in ("UPDATE audit SET reason = 'mallory'", "DELETE FROM audit"):
                with pytest.raises(DBAPIError, match="append-only"), eng2.begin() as conn:
                    conn.exec_driver_sql(sql)
        finally:
            eng2.dispose()
        assert [x["action"] for x in s.list_audit()] == ["patient.create", "plan.create"]
        assert s.list_assessments(pid) == []
    finally:
        s.close()
