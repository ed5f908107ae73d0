"""Two consoles sharing one database: a console starting up closes only its own running
runs (and runs whose heartbeat is stale, and older runs that name no console), never
another live console's."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

from app.services.runs import STALE_RUN_S, console_id
from app.store import PlaySession, Store, sqlite_url


def _run(store, console):
    link = {"kind": "sim"} if console is None else {"kind": "sim", "console_id": console}
    return store.start_run(patient_id=None, plan_id=None, name="r", leg={}, device="d", link=link,
                           trajectory={}, speed=1.0, repetitions=1).id


def test_a_console_starting_closes_its_own_and_stale_runs_not_another_live_consoles(tmp_path):
    url = sqlite_url(tmp_path / "shared.sqlite3")
    a, b = Store(url), Store(url)
    try:
        mine_old = _run(a, "A")            # A was killed during this one
        theirs = _run(b, "B")              # B is running now (fresh heartbeat)
        b.append_trace(theirs, b"x", 1)
        theirs_dead = _run(b, "B")         # a B run whose heartbeat stopped long ago
        with b._writing() as s:
            s.get(PlaySession, theirs_dead).flushed_at = datetime.now(UTC) - timedelta(
                seconds=STALE_RUN_S + 5)
        legacy = _run(a, None)             # written before runs named their console
        closed = a.mark_interrupted(console_id="A", stale_after_s=STALE_RUN_S)
        assert sorted(closed) == sorted([mine_old, theirs_dead, legacy])
        assert b.get_session(theirs).ended == "running"
        assert a.get_session(mine_old).ended == "interrupted"
        # B's heartbeat keeps a run without new samples alive; B's own restart closes it
        b.heartbeat(theirs)
        assert a.mark_interrupted(console_id="A", stale_after_s=STALE_RUN_S) == []
        assert b.mark_interrupted(console_id="B", stale_after_s=STALE_RUN_S) == [theirs]
    finally:
        a.close()
        b.close()


def test_a_console_keeps_its_id_in_its_data_folder_and_another_folder_has_another(tmp_path):
    one, two = tmp_path / "one", tmp_path / "two"
    one.mkdir()
    two.mkdir()
    first = console_id(one)
    assert first and console_id(one) == first  # the same console after a restart
    assert console_id(two) != first
    assert (one / "console-id").stat().st_mode & 0o077 == 0


def test_a_run_started_by_the_app_names_its_console_in_its_session(tmp_path):
    from fastapi.testclient import TestClient

    from app.main import create_app
    from app.settings import Settings

    app = create_app(Settings(data_dir=tmp_path, enable_viewer=False))
    with TestClient(app) as c:
        r = c.post("/api/runs", json={"demo": "seed001-subject-1"})
        assert r.status_code == 201, r.text
        sid = r.json()["session_id"]
        c.post("/api/runs/current/estop")
        s = c.get(f"/api/sessions/{sid}").json()
    assert s["link"]["console_id"] == console_id(tmp_path) == app.state.runs.console_id
