"""The app's typed state (app/state.py) and the store package's public names."""

from __future__ import annotations

import pytest
from fastapi import FastAPI
from fastapi.testclient import TestClient

from app.main import create_app
from app.settings import Settings
from app.state import AppState, View, app_state
from tests.conftest import ORTHOSIS_LEG


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    return create_app(Settings(data_dir=tmp_path_factory.mktemp("state"), enable_viewer=False))


def test_create_app_puts_one_typed_state_on_the_app_with_every_part_installed(app):
    st = app.state
    assert isinstance(st, AppState)
    assert st.store is not None and st.accounts is not None and st.runs is not None
    assert st.live is not None and st.settings is not None and st.custom_devices_dir is not None
    assert isinstance(st.leg_view, View) and isinstance(st.ankle_view, View)
    # the viewer is disabled: no scenes, but both players run
    assert st.scene is None and st.ankle_scene is None
    assert st.player is st.leg_view.player and st.ankle_player is st.ankle_view.player
    assert st.player is not st.ankle_player
    assert st.on_playback_started is not None and st.auth_mode == "single-user"


def test_the_state_refuses_a_key_it_does_not_declare(app):
    with pytest.raises(AttributeError):
        app.state.player_speed_check = lambda speed: None   # the old string-keyed bus
    with pytest.raises(AttributeError):
        app.state.something_new = 1


def test_a_playback_s_speed_check_lives_on_its_view_and_is_asked_before_a_speed_change(app):
    from app.convert import leg_from_rest
    from app.services.playback import start_playback
    from robot.motion import TrajectoryMotion
    from robot.plans.trajectory import CircleTrajectory

    leg = leg_from_rest(**ORTHOSIS_LEG)
    motion = TrajectoryMotion(leg, CircleTrajectory(center_m=(0.45, -0.15), radius_m=0.08, period_s=4.0))
    asked = []

    def check(speed):
        asked.append(speed)
        return None

    with TestClient(app) as c:
        start_playback(app.state, motion, loop=True, leg=leg,
                       check_speed=check)
        try:
            assert app.state.leg_view.speed_check is check
            assert app.state.ankle_view.speed_check is None   # the ankle's view is its own
            r = c.post("/api/playback/speed", json={"speed": 0.5})
            assert r.status_code == 200, r.text
            assert asked == [0.5]
        finally:
            c.post("/api/playback/stop")


def test_a_bare_app_gets_a_typed_state_on_first_use():
    bare = FastAPI()
    st = app_state(bare)
    assert isinstance(st, AppState) and bare.state is st and app_state(bare) is st


def test_every_name_imported_from_app_store_before_the_split_is_still_there():
    import app.store as store

    names = ["DB_FILENAME", "MIGRATIONS_DIR", "Store", "StoreError", "NotFoundError",
             "ConflictError", "PatientRecord", "PlanRecord", "SessionRecord", "AssessmentRecord",
             "database_url", "sqlite_url", "make_profile", "profile_hash", "migrate", "AuditEvent",
             "audit_dict", "User", "AuthToken", "AuditRow", "LIMIT_FIELDS", "Base", "PlaySession",
             "_alembic_config", "_make_engine"]
    missing = [n for n in names if not hasattr(store, n)]
    assert missing == []
    assert (store.MIGRATIONS_DIR / "env.py").is_file()
    for method in ("create_patient", "add_plan", "start_session", "start_run", "append_trace",
                   "mark_interrupted", "add_assessment", "accept_assessment", "export_patient",
                   "import_patient_with_plans", "record_audit", "audit_csv", "sessions_csv",
                   "integrity_check", "_reading", "_writing"):
        assert callable(getattr(store.Store, method)), method
