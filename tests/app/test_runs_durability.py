"""A server SIGKILLed during a run: after the restart its session is ``interrupted``
(never ``running`` forever) with the trace up to the last flush; and a database of
schema 0001 (playbacks only) upgrades keeping its sessions."""

from __future__ import annotations

import time

import httpx
import pytest

from tests.store_app import Server

pytestmark = pytest.mark.http


def test_a_run_cut_by_sigkill_is_interrupted_after_restart_with_its_trace(tmp_path):
    srv = Server(tmp_path).start()
    try:
        with httpx.Client(base_url=srv.base, timeout=30.0) as c:
            # a run in progress when the server dies; on a starved machine the guard may
            # stop one first (no feedback for 100 ms is a fault), then another is tried
            ended = []
            for _ in range(3):
                r = c.post("/api/runs", json={"demo": "seed001-subject-1"})
                assert r.status_code == 201, r.text
                sid = r.json()["session_id"]
                deadline = time.monotonic() + 30
                while (cur := c.get("/api/runs/current").json())["samples"]["stored"] < 200 \
                        and cur["state"] == "running":
                    assert time.monotonic() < deadline, "no trace flushed within 30 s"
                    time.sleep(0.1)
                s = c.get(f"/api/sessions/{sid}").json()
                if s["ended"] == "running":
                    break
                ended.append((s["ended"], s["fault"]))
            assert s["ended"] == "running", ended
        srv.kill()
    finally:
        srv.stop()
    srv = Server(tmp_path)
    srv.start()
    try:
        with httpx.Client(base_url=srv.base, timeout=30.0) as c:
            s = c.get(f"/api/sessions/{sid}").json()
            assert s["ended"] == "interrupted" and s["kind"] == "run"
            assert s["ended_at"] is not None and s["trace_samples"] >= 200
            tr = c.get(f"/api/sessions/{sid}/trace").json()
            assert tr["samples"] == s["trace_samples"]
            assert tr["t_s"][0] == 0.0 and tr["t_s"][-1] >= 1.99
            assert max(abs(a - b) for a, b in zip(tr["knee_planned_deg"], tr["knee_measured_deg"],
                                                  strict=True)) < 2.0
            cur = c.get("/api/runs/current").json()
            assert cur["state"] == "interrupted" and cur["session_id"] == sid
            # and the device is free again
            r = c.post("/api/runs", json={"demo": "seed001-subject-2"})
            assert r.status_code == 201, r.text
            c.post("/api/runs/current/estop")
    finally:
        srv.stop()


def test_a_schema_0001_database_upgrades_keeping_its_playback_sessions(tmp_path):
    from alembic import command

    from app.store import Store, _alembic_config, _make_engine, sqlite_url

    url = sqlite_url(tmp_path / "old.sqlite3")
    eng = _make_engine(url).execution_options(rehab_write=True)
    with eng.connect() as conn, conn.begin():
        command.upgrade(_alembic_config(conn), "0001")
        conn.exec_driver_sql("INSERT INTO patients (code, leg, device, notes, created_at, updated_at,"
                             " version) VALUES ('P', '{}', 'orthosis-2014', '', '2025-01-01', "
                             "'2025-01-01', 1)")
        conn.exec_driver_sql("INSERT INTO plans (patient_id, name, trajectory, valid, created_at)"
                             " VALUES (1, 'c', '{}', 1, '2025-01-01')")
        conn.exec_driver_sql("INSERT INTO sessions (plan_id, patient_id, plan_name, started_at, "
                             "ended_at, cycles_completed, stopped_early) VALUES "
                             "(1, 1, 'c', '2025-01-01', '2025-01-01 00:01:00', 3, 0), "
                             "(1, 1, 'c', '2025-01-02', '2025-01-02 00:00:30', 1, 1)")
    eng.dispose()
    s = Store(url)
    try:
        a, b = s.list_sessions(1)
        assert (a.kind, a.ended, a.cycles_completed) == ("playback", "completed", 3)
        assert (b.ended, b.stopped_early) == ("stopped", True)
        assert s.session_trace(a.id) == []
        run = s.start_run(patient_id=None, plan_id=None, name="x", leg={}, device="d",
                          link={"kind": "sim"}, trajectory={}, speed=1.0, repetitions=1)
        assert run.patient_id is None and run.ended == "running"
        assert s.append_trace(run.id, b"abc", 3) == 3 and s.append_trace(run.id, b"de", 2) == 5
        assert s.session_trace(run.id) == [b"abc", b"de"]
        assert s.mark_interrupted() == [run.id]
        assert s.get_session(run.id).ended == "interrupted"
        assert s.integrity_check() == ["ok"]
    finally:
        s.close()
