"""The audit trail: every route that changes something writes exactly one record naming
the user who did it; the trail is read per patient and exported as CSV; no route
changes it and the database refuses to; migration 0003 upgrades a database at 0002
keeping every row."""

from __future__ import annotations

import csv
import io
import sqlite3
import time
from urllib.parse import quote

import pytest
from fastapi.testclient import TestClient

from app.accounts import Accounts
from app.main import create_app
from app.settings import Settings
from app.store import DB_FILENAME, Store, sqlite_url
from tests.browser.test_mechanism_page import HIP_PSO, KNEE_PSO
from tests.conftest import ORTHOSIS_LEG

THERA_PW = "therapist-pw-22"
ADMIN_PW = "admin-secret-Pw-1"

#: mutating routes that change nothing stored (computations, the 3D animation, the
#: viewer's cookie): no audit record.  A new mutating route must be put here or audited.
NOT_AUDITED = {
    ("POST", "/api/workspace"), ("POST", "/api/workspace/contains"),
    ("POST", "/api/plans/circles"), ("POST", "/api/plans/lines"), ("POST", "/api/plans/freeform"),
    ("POST", "/api/plans/fit"), ("POST", "/api/plans/fastest"), ("POST", "/api/validate"),
    ("POST", "/api/mechanism/hip"), ("POST", "/api/mechanism/knee"),
    ("POST", "/api/design/hip"), ("POST", "/api/design/knee"),
    ("POST", "/api/ankle/mean-index"), ("POST", "/api/ankle/ik"), ("POST", "/api/ankle/index"),
    ("POST", "/api/ankle/map"), ("POST", "/api/ankle/validate"), ("POST", "/api/ankle/trainer-map"),
    ("POST", "/api/ankle/sensitivity"),
    ("POST", "/api/simulate"), ("POST", "/api/viewer/preview"),
    ("POST", "/api/viewer-access"), ("DELETE", "/api/viewer-access"),
    *{("POST", f"/api/{p}playback{c}") for p in ("", "ankle/")
      for c in ("", "/pause", "/resume", "/seek", "/speed", "/loop", "/stop")}
    - {("POST", "/api/playback")},   # audited when it plays a stored plan (plan_id)
}


@pytest.fixture(scope="module")
def console(tmp_path_factory):
    d = tmp_path_factory.mktemp("audit")
    store = Store(sqlite_url(d / DB_FILENAME))
    acc = Accounts(store)
    acc.add_user("ada", ADMIN_PW, "administrator")
    acc.add_user("theo", THERA_PW, "therapist")
    store.close()
    app = create_app(Settings(data_dir=d, enable_viewer=False))
    with TestClient(app, base_url="http://127.0.0.1:8000") as c:
        c.data_dir, c.fastapi = d, app
        yield c
        c.post("/api/runs/current/estop", headers=_hdr(c, "ada"))
    app.state.store.close()


_TOKENS: dict = {}


def _hdr(c, user):
    if user not in _TOKENS:
        pw = THERA_PW if user == "theo" else ADMIN_PW
        cookies = c.post("/api/auth/login", json={"username": user, "password": pw}).cookies
        r = c.post("/api/me/tokens", json={"name": "test"}, cookies=cookies)
        c.cookies.clear()
        _TOKENS[user] = r.json()["token"]
    return {"Authorization": f"Bearer {_TOKENS[user]}"}


def _trail(c):
    return c.get("/api/audit", headers=_hdr(c, "ada")).json()


class Audited:
    """Calls a route and checks it wrote exactly one record, by ``user``, of ``action``."""

    def __init__(self, c):
        self.c = c
        self.seen: set[tuple[str, str]] = set()

    def __call__(self, method, path, template, action, user="theo", status=(200, 201, 204), **kw):
        before = _trail(self.c)
        r = self.c.request(method, path, headers={**_hdr(self.c, user), **kw.pop("headers", {})}, **kw)
        assert r.status_code in ((status,) if isinstance(status, int) else status), (path, r.text)
        after = _trail(self.c)
        assert after[:len(before)] == before  # nothing earlier changed
        # copies carried in by an import are marked imported: not records of this request
        new = [x for x in after[len(before):] if x["imported_at"] is None]
        assert len(new) == 1, (method, path, new)
        assert new[0]["action"] == action and new[0]["user"] == user, new[0]
        assert new[0]["client"].startswith("testclient api-token"), new[0]
        self.seen.add((method, template))
        return r, new[0]


def _stop_playback(c):
    """Stop the 3D playback and wait until it is at rest (a new one is refused meanwhile)."""
    c.post("/api/playback/stop", headers=_hdr(c, "theo"))
    deadline = time.monotonic() + 60
    while c.get("/api/playback").json()["state"] not in ("idle", "finished"):
        assert time.monotonic() < deadline, "the playback did not come to rest"
        time.sleep(0.05)


def _mutating_routes(app):
    return {(m.upper(), path) for path, item in app.openapi()["paths"].items()
            for m in item if m in ("post", "put", "patch", "delete")}


def test_every_mutating_route_writes_exactly_one_audit_record_with_the_right_user(console):
    c = console
    call = Audited(c)
    _hdr(c, "ada"), _hdr(c, "theo")  # tokens made before counting
    # patients
    r, rec = call("POST", "/api/patients", "/api/patients", "patient.create",
                  json={"code": "AU-1", "leg": ORTHOSIS_LEG})
    pid = r.json()["id"]
    assert rec["patient_id"] == pid and rec["target"] == f"patient/{pid}"
    looser = {**ORTHOSIS_LEG, "thigh_mm": ORTHOSIS_LEG["thigh_mm"] + 10}
    r, rec = call("PUT", f"/api/patients/{pid}", "/api/patients/{patient_id}", "patient.update",
                  json={"code": "AU-1", "leg": looser, "reason": "ROM measured 2025-06-01"})
    assert rec["reason"] == "ROM measured 2025-06-01"
    assert rec["detail"]["before"]["leg"]["thigh_mm"] == ORTHOSIS_LEG["thigh_mm"]
    assert rec["detail"]["after"]["leg"]["thigh_mm"] == looser["thigh_mm"]
    doc = c.get(f"/api/patients/{pid}/export", headers=_hdr(c, "theo")).json()
    r, rec = call("POST", "/api/patients/import?on_conflict=suffix", "/api/patients/import",
                  "patient.import", json=doc)
    copy = r.json()["id"]
    # assessments: added, accepted (with a reason), deleted
    r, rec = call("POST", f"/api/patients/{pid}/assessments", "/api/patients/{patient_id}/assessments",
                  "assessment.create", status=201,
                  json={"date": "2025-06-01", "kind": "rom",
                        "values": {"source": "goniometer", "knee_flexion_deg": 120}})
    aid = r.json()["id"]
    r, rec = call("POST", f"/api/patients/{pid}/assessments/{aid}/accept",
                  "/api/patients/{patient_id}/assessments/{assessment_id}/accept",
                  "assessment.accept", json={"reason": "goniometer, knee flexion 120"})
    assert rec["reason"] == "goniometer, knee flexion 120"
    assert rec["detail"]["after"]["knee_min_deg"] == -120
    looser = {**looser, "knee_min_deg": -120.0}
    call("DELETE", f"/api/patients/{pid}/assessments/{aid}",
         "/api/patients/{patient_id}/assessments/{assessment_id}", "assessment.delete")
    # plans
    big = c.post("/api/plans/circles", json={"leg": looser}, headers=_hdr(c, "theo")).json()["largest"]
    circle = {"kind": "circle", "center_mm": big["center_mm"], "radius_mm": big["radius_mm"] - 10,
              "period_s": 30}
    r, rec = call("POST", f"/api/patients/{pid}/plans", "/api/patients/{patient_id}/plans",
                  "plan.create", json={"name": "circle", "trajectory": circle},
                  headers={"X-Audit-Reason": quote("first session: small circle")})
    plan = r.json()["id"]
    assert r.json()["valid"] and rec["reason"] == "first session: small circle"
    call("POST", f"/api/patients/{pid}/plans/{plan}/revalidate",
         "/api/patients/{patient_id}/plans/{plan_id}/revalidate", "plan.revalidate")
    r, rec = call("POST", f"/api/patients/{pid}/plans/{plan}/play",
                  "/api/patients/{patient_id}/plans/{plan_id}/play", "plan.play")
    _stop_playback(c)
    # POST /api/playback with a plan_id records a session of the plan: audited the same way
    r, rec = call("POST", "/api/playback", "/api/playback", "plan.play",
                  json={"leg": looser, "trajectory": circle, "plan_id": plan, "patient_id": pid})
    assert rec["patient_id"] == pid and rec["detail"]["plan_id"] == plan
    _stop_playback(c)
    # without a plan_id it is the 3D animation only: nothing stored, nothing audited
    before = _trail(c)
    r = c.post("/api/playback", json={"leg": looser, "trajectory": circle}, headers=_hdr(c, "theo"))
    assert r.status_code == 200, r.text
    _stop_playback(c)
    assert _trail(c) == before
    call("DELETE", f"/api/patients/{pid}/plans/{plan}",
         "/api/patients/{patient_id}/plans/{plan_id}", "plan.delete")
    # runs (the simulated device)
    r, rec = call("POST", "/api/runs", "/api/runs", "run.start", status=201,
                  json={"demo": "seed001-subject-1", "patient_id": pid})
    assert rec["patient_id"] == pid and rec["target"] == f"session/{r.json()['session_id']}"
    time.sleep(0.3)
    call("POST", "/api/runs/current/pause", "/api/runs/current/pause", "run.pause")
    deadline = time.monotonic() + 20
    while c.get("/api/runs/current").json()["state"] != "paused" and time.monotonic() < deadline:
        time.sleep(0.05)
    call("POST", "/api/runs/current/resume", "/api/runs/current/resume", "run.resume")
    call("POST", "/api/runs/current/stop", "/api/runs/current/stop", "run.stop")
    call("POST", "/api/runs/current/estop", "/api/runs/current/estop", "run.estop", user="ada")
    # device files
    call("POST", "/api/devices", "/api/devices", "device.create", status=201,
         json={"id": "audit-dev", "name": "audit", "hip_escm": HIP_PSO, "knee_escm": KNEE_PSO})
    call("DELETE", "/api/devices/audit-dev", "/api/devices/{device_id}", "device.delete")
    # accounts
    r, rec = call("POST", "/api/me/tokens", "/api/me/tokens", "token.create", status=201,
                  json={"name": "second"})
    tid = r.json()["id"]
    call("DELETE", f"/api/me/tokens/{tid}", "/api/me/tokens/{token_id}", "token.revoke")
    r, rec = call("POST", "/api/users", "/api/users", "user.create", user="ada", status=201,
                  json={"username": "nia", "password": "nia-password-9"})
    nia = r.json()["id"]
    call("PATCH", f"/api/users/{nia}", "/api/users/{user_id}", "user.update", user="ada",
         json={"role": "administrator"})
    r = c.post("/api/auth/login", json={"username": "nia", "password": "nia-password-9"})
    c.cookies.clear()
    tok = c.post("/api/me/tokens", json={"name": "x"}, cookies=r.cookies).json()["id"]
    c.cookies.clear()
    call("DELETE", f"/api/users/{nia}/tokens/{tok}", "/api/users/{user_id}/tokens/{token_id}",
         "token.revoke", user="ada")
    # login / logout: one record each, named for whom they concern
    before = _trail(c)
    r = c.post("/api/auth/login", json={"username": "theo", "password": "not-the-password"})
    assert r.status_code == 401
    r = c.post("/api/auth/login", json={"username": "theo", "password": THERA_PW})
    assert c.post("/api/auth/logout").status_code == 204
    c.cookies.clear()
    new = _trail(c)[len(before):]
    assert [(x["action"], x["user"]) for x in new] == [
        ("auth.login-refused", "theo"), ("auth.login", "theo"), ("auth.logout", "theo")]
    call.seen |= {("POST", "/api/auth/login"), ("POST", "/api/auth/logout")}
    # the patient goes; their trail stays, readable per patient
    call("DELETE", f"/api/patients/{copy}", "/api/patients/{patient_id}", "patient.delete")
    mine = c.get(f"/api/patients/{pid}/audit", headers=_hdr(c, "theo")).json()
    assert [x["action"] for x in mine] == ["patient.create", "patient.update", "assessment.create",
                                            "assessment.accept", "assessment.delete", "plan.create",
                                            "plan.revalidate", "plan.play", "plan.play",
                                            "plan.delete",
                                            "run.start", "run.pause", "run.resume", "run.stop",
                                            "run.estop"]
    gone = c.get(f"/api/patients/{copy}/audit", headers=_hdr(c, "theo")).json()
    assert [(x["action"], x["imported_at"] is not None) for x in gone] == [
        ("patient.create", True), ("patient.update", True),   # the trail the file carried
        ("patient.import", False), ("patient.delete", False)]
    # every mutating route was called above or is a computation
    routes = _mutating_routes(c.fastapi)
    assert len(routes) > 40
    assert routes - NOT_AUDITED - call.seen == set()
    assert NOT_AUDITED <= routes  # the list names real routes


def test_the_trail_is_exported_as_csv_and_no_route_or_sql_changes_it(console):
    c = console
    h = _hdr(c, "ada")
    r = c.post("/api/patients", json={"code": "AU-CSV", "leg": ORTHOSIS_LEG}, headers=h)
    pid = r.json()["id"]
    rows = list(csv.DictReader(io.StringIO(c.get(f"/api/audit.csv?patient_id={pid}", headers=h).text)))
    assert [(x["action"], x["user"], x["patient_id"]) for x in rows] == [("patient.create", "ada", str(pid))]
    # no route writes to the trail
    for method in ("POST", "PUT", "PATCH", "DELETE"):
        for path in ("/api/audit", f"/api/patients/{pid}/audit", "/api/audit/1"):
            assert c.request(method, path, headers=h).status_code in (404, 405), (method, path)
    # the database itself refuses to change or delete a record
    db = sqlite3.connect(c.data_dir / DB_FILENAME)
    try:
        for sql in ("UPDATE audit SET user = 'mallory'", "DELETE FROM audit"):
            with pytest.raises(sqlite3.DatabaseError, match="append-only"):
                db.execute(sql)
    finally:
        db.close()
    assert all(x["user"] != "mallory" for x in _trail(c))


def test_migration_0003_upgrades_a_database_at_0002_keeping_every_row(tmp_path):
    from alembic import command

    from app.store import _alembic_config, _make_engine

    url = sqlite_url(tmp_path / "old.sqlite3")
    eng = _make_engine(url).execution_options(rehab_write=True)
    with eng.connect() as conn, conn.begin():
        command.upgrade(_alembic_config(conn), "0002")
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
    eng.dispose()

    def rows(path):
        db = sqlite3.connect(path)
        try:
            return {t: db.execute(f"SELECT * FROM {t} ORDER BY id").fetchall()
                    for t in ("patients", "plans", "sessions", "session_traces")}
        finally:
            db.close()

    before = rows(tmp_path / "old.sqlite3")
    s = Store(url)
    try:
        assert s.revision >= "0003"   # migrated to the head; 0003 in between
        after = rows(tmp_path / "old.sqlite3")  # later migrations may add columns (0005: patients.limits)
        assert {t: [r[:len(b[0])] for r in after[t]] if b else after[t] for t, b in before.items()} == before
        assert [p.code for p in s.list_patients()] == ["P-1", "P-2"]
        assert Accounts(s).count() == 0 and s.list_audit() == []
        Accounts(s).add_user("ada", ADMIN_PW, "administrator")
        assert s.integrity_check() == ["ok"]
    finally:
        s.close()
