"""The typed answers (issue 12, item 7): each route's ``response_model`` describes every
field the route sends, so nothing is lost if an answer is ever filtered through its model
and the OpenAPI document (and schemathesis' response checks) see the real shape.

For each case the answer's JSON is read back through the route's own response model and
dumped again: a field the model does not know is dropped by pydantic (``extra="ignore"``),
a value of another shape is refused, so the round trip is the same JSON only when the
model holds all of it.  The cases reach the optional parts too (an ankle profile, a lead-
screw device, the lift in mm, geometry, a posture).
"""

from __future__ import annotations

import math
from datetime import datetime

import pytest
from fastapi.routing import APIRoute
from fastapi.testclient import TestClient
from pydantic import TypeAdapter

from app.assessment_schemas import AssessmentOut
from app.main import create_app
from app.settings import Settings
from tests.contract.cases import CIRCLE_OUT, D1, FREE, LEG2, LINE
from tests.records_data import seed

ORTH = {"leg": LEG2, "device": "orthosis-2014"}
CIRC = {"kind": "circle", "center_mm": [450.0, -300.0], "radius_mm": 40.0, "period_s": 10.0}
SAMPLES = {"kind": "samples", "t_s": [0, 0.5, 1.0, 1.5, 2.0],
           "points_mm": [[450, -250], [455, -250], [460, -248], [462, -245], [465, -240]]}
FLEX = {"mode": "flexion", "amplitude_deg": 10, "cycles": 2}
FOOT = {"mode": "foot_angle", "foot_deg": 5}
ELLIPSE = {"kind": "ellipse", "center_deg": [0, 0], "radii_deg": [30, 12], "period_s": 4}
AFREE = {"kind": "freeform", "waypoints_deg": [[0, 0], [10, 5], [20, -5], [5, 0]], "duration_s": 5}
ASAMPLES = {"theta_deg": [0, 5, 10, 5, 0], "psi_deg": [0, 1, 2, 1, 0]}

#: (name, method, path, body): answers whose models were typed, with their optional parts
CASES = [
    ("validate-circle", "POST", "/api/validate", {**ORTH, "trajectory": CIRC, "sample_hz": 3}),
    ("validate-llr", "POST", "/api/validate", {**D1, "trajectory": CIRCLE_OUT, "sample_hz": 3}),
    ("validate-no-samples", "POST", "/api/validate",
     {**ORTH, "trajectory": CIRC, "include_samples": False}),
    ("validate-foot", "POST", "/api/validate",
     {**ORTH, "trajectory": {**CIRC, "ankle": FOOT}, "sample_hz": 3}),
    ("validate-samples", "POST", "/api/validate", {**ORTH, "trajectory": SAMPLES}),
    ("validate-line-fast", "POST", "/api/validate",
     {**ORTH, "trajectory": {**LINE, "duration_s": 0.2}, "sample_hz": 20}),
    ("fastest-circle-ankle", "POST", "/api/plans/fastest",
     {**ORTH, "trajectory": {**CIRC, "ankle": FLEX}, "sample_hz": 2}),
    ("fastest-line", "POST", "/api/plans/fastest", {**ORTH, "trajectory": LINE, "sample_hz": 2}),
    ("fastest-freeform-closed", "POST", "/api/plans/fastest",
     {**ORTH, "trajectory": {**FREE, "closed": True}, "sample_hz": 2}),
    ("fastest-time-optimal", "POST", "/api/plans/fastest",
     {**ORTH, "trajectory": FREE, "timing": "time-optimal", "sample_hz": 2}),
    ("fastest-samples", "POST", "/api/plans/fastest", {**ORTH, "trajectory": SAMPLES, "sample_hz": 2}),
    ("fastest-infeasible", "POST", "/api/plans/fastest", {**D1, "trajectory": CIRCLE_OUT, "sample_hz": 2}),
    ("devices", "GET", "/api/devices", None),
    ("custom-device", "POST", "/api/devices", {"id": "typed-escm", "base": "orthosis-2014",
                                               "knee_escm": {"a2_mm": 80, "b2_mm": 60,
                                                             "beta2_deg": 80}}),
    ("custom-device-motors", "POST", "/api/devices", {"id": "typed-motor", "base": "llr-ro-2018"}),
    ("workspace-lying", "POST", "/api/workspace",
     {"leg": {**LEG2, "posture": "lying"}, "device": "orthosis-2014"}),
    ("workspace-llr", "POST", "/api/workspace", D1),
    ("mechanism-hip", "POST", "/api/mechanism/hip", {"step_deg": 10}),
    ("live", "GET", "/api/live", None),
    ("ankle-map", "POST", "/api/ankle/map", {"lambdas": [1.0, 1.0, 2.5, 5.0, 4.0, 1.5],
                                             "n_psi": 3, "n_theta": 4}),
    ("freeform-leaves", "POST", "/api/plans/freeform",
     {"waypoints_mm": [[400, -300], [900, 0], [420, -230]], "duration_s": 5, "sample_hz": 3, **ORTH}),
    ("ankle-ellipse-mm-geometry", "POST", "/api/ankle/validate",
     {"trajectory": ELLIPSE, "a1_mm": 70, "sample_hz": 5, "include_geometry": True}),
    ("ankle-line", "POST", "/api/ankle/validate",
     {"trajectory": {"kind": "line", "start_deg": [0, 0], "end_deg": [75, 30], "duration_s": 4},
      "sample_hz": 5}),
    ("ankle-freeform-rom", "POST", "/api/ankle/validate",
     {"trajectory": AFREE, "sample_hz": 5, "rom": {"theta_max_deg": 15}}),
    ("ankle-samples", "POST", "/api/ankle/validate", {"trajectory": ASAMPLES, "r": 4.0}),
    ("ankle-lift-beyond", "POST", "/api/ankle/validate",
     {"trajectory": ELLIPSE, "sample_hz": 5, "lift": {"kind": "sweep", "r_from": 0.5, "r_to": 20.0}}),
    ("ankle-lift-samples", "POST", "/api/ankle/validate",
     {"trajectory": ASAMPLES, "lift": {"kind": "samples", "r": [4, 4.1, 4.2, 4.1, 4]}}),
    ("ankle-lift-constant", "POST", "/api/ankle/validate",
     {"trajectory": ELLIPSE, "sample_hz": 5, "lift": {"kind": "constant", "r": 4.0}}),
    ("ankle-lift-waypoints", "POST", "/api/ankle/validate",
     {"trajectory": AFREE, "sample_hz": 5, "lift": {"kind": "waypoints", "r": [4, 4.2, 4.4, 4]}}),
    ("fastest-line-foot", "POST", "/api/plans/fastest",
     {**ORTH, "trajectory": {**LINE, "ankle": FOOT}, "sample_hz": 2}),
    ("demos", "GET", "/api/demos", None),
    ("demo-figures", "GET", "/api/demos/{demo_id}/figures", None),
    ("links-orthosis", "GET", "/api/devices/{device_id}/links", None),
    ("links-llr", "GET", "/api/devices/{device_id}/links", None),
    ("links-custom", "GET", "/api/devices/{device_id}/links", None),
    ("custom-devices", "GET", "/api/devices/custom", None),
    ("simulate-demo", "POST", "/api/simulate", {"demo": "seed001-subject-2"}),
    ("simulate-cycling", "POST", "/api/simulate", {"demo": "seed000-cycling"}),
    ("simulate-flexion-patient", "POST", "/api/simulate",
     {**ORTH, "trajectory": {**CIRC, "period_s": 2.0, "ankle": FLEX}, "path_tolerance_deg": 1.0,
      "limits": {"hip_max_speed_dps": 50}, "patient_model": {"spasticity_level": 2, "hip_effort_nm": 5}}),
    ("simulate-samples", "POST", "/api/simulate", {**ORTH, "trajectory": SAMPLES}),
    ("simulate-refused", "POST", "/api/simulate",  # the simulated device cannot hold the start
     {**ORTH, "trajectory": {**CIRC, "period_s": 2.0}, "path_tolerance_deg": 0.01,
      "patient_model": {"spasticity_level": 10, "hip_effort_nm": 500, "knee_effort_nm": -500}}),
    ("me-single-user", "GET", "/api/me", None),
    ("tokens-single-user", "GET", "/api/me/tokens", None),
    ("audit", "GET", "/api/audit", None),
]

#: the path of each case whose route has path parameters
URLS = {"demo-figures": "/api/demos/seed000-cycling/figures",
        "links-orthosis": "/api/devices/orthosis-2014/links",
        "links-llr": "/api/devices/llr-ro-2018/links", "links-custom": "/api/devices/typed-escm/links"}


@pytest.fixture(scope="module")
def app_client(tmp_path_factory):
    app = create_app(Settings(data_dir=tmp_path_factory.mktemp("typed"), enable_viewer=False))
    with TestClient(app, base_url="http://127.0.0.1:8000") as c:
        yield app, c


def _routes(routes, prefix: str = ""):
    for r in routes:
        if isinstance(r, APIRoute):
            yield r
        elif hasattr(r, "original_router"):  # an included router (FastAPI >= 0.16x)
            yield from _routes(r.original_router.routes)


def response_model(app, method: str, path: str):
    """The route's declared response model (what the OpenAPI document says it answers)."""
    for r in _routes(app.routes):
        if r.path == path and method in r.methods:
            return r.response_model
    raise LookupError(f"{method} {path}")


def first_loss(sent, kept, path: str = "") -> str | None:
    """Where ``kept`` (the answer read back through its model) differs from ``sent``."""
    if isinstance(sent, dict) and isinstance(kept, dict):
        if set(sent) != set(kept):
            return f"{path}: fields {sorted(set(sent) ^ set(kept))} lost or added"
        return next((d for k in sent if (d := first_loss(sent[k], kept[k], f"{path}.{k}"))), None)
    if isinstance(sent, list) and isinstance(kept, list):
        if len(sent) != len(kept):
            return f"{path}: {len(sent)} items != {len(kept)}"
        return next((d for i, (a, b) in enumerate(zip(sent, kept, strict=True))
                     if (d := first_loss(a, b, f"{path}[{i}]"))), None)
    if isinstance(sent, bool) or isinstance(kept, bool):
        return None if sent is kept else f"{path}: {sent!r} != {kept!r}"
    if isinstance(sent, (int, float)) and isinstance(kept, (int, float)):
        return None if sent == kept or math.isnan(sent) and math.isnan(kept) else \
            f"{path}: {sent!r} != {kept!r}"
    if isinstance(sent, str) and isinstance(kept, str) and sent != kept:
        try:  # a datetime the model writes back as ...Z where the store wrote +00:00
            return None if datetime.fromisoformat(sent) == datetime.fromisoformat(kept) else \
                f"{path}: {sent!r} != {kept!r}"
        except ValueError:
            pass
    return None if sent == kept and type(sent) is type(kept) else f"{path}: {sent!r} != {kept!r}"


def read_back(model, body):
    adapter = TypeAdapter(model)
    return adapter.dump_python(adapter.validate_python(body), mode="json", exclude_unset=True,
                               by_alias=True)


def test_the_check_sees_a_dropped_field():
    from app.schemas import CheckedOut

    body = {"continuous": True, "proven": True, "points": 1, "refined_points": 0, "spans": 1,
            "checked_s": 1.0, "motion_s": 1.0, "max_cell_s": 0.1, "returned_samples": 2,
            "bound": "b"}
    assert first_loss(body, read_back(CheckedOut, body)) is None
    assert "surprise" in first_loss({**body, "surprise": 1}, read_back(CheckedOut, {**body, "surprise": 1}))
    assert first_loss({"v": True}, {"v": 1}) is not None


@pytest.mark.parametrize(("name", "method", "path", "body"), CASES, ids=[c[0] for c in CASES])
def test_the_response_model_keeps_every_field_sent(app_client, name, method, path, body):
    app, c = app_client
    r = c.request(method, URLS.get(name, path), json=body)
    assert r.status_code in (200, 201), r.text[:500]
    sent = r.json()
    if name == "simulate-refused":
        assert sent["ended"] == "refused" and sent["tracking"] is None, sent
    loss = first_loss(sent, read_back(response_model(app, method, path), sent), name)
    assert loss is None, loss


def test_the_stored_answers_keep_every_field_sent(app_client):
    """The answers built from the store: a patient's progress (ROM readings and their
    proposals, scores, sessions, exercises, tracking), an accepted ROM assessment."""
    app, c = app_client
    pid = seed(app.state.store, code="TYPED-1")["patient"]
    url = f"/api/patients/{pid}"
    rom = c.post(f"{url}/assessments", json={"date": "2025-05-02", "kind": "rom", "values": {
        "source": "goniometer", "hip_flexion_deg": 95, "knee_flexion_deg": 105,
        "knee_extension_deg": -15}})
    assert rom.status_code == 201, rom.text
    loss = first_loss(rom.json(), read_back(AssessmentOut, rom.json()), "assessment")
    assert loss is None, loss
    calls = [("GET", "/api/patients/{patient_id}/assessments", f"{url}/assessments", None),
             ("GET", "/api/patients/{patient_id}/assessments/{assessment_id}",
              f"{url}/assessments/{rom.json()['id']}", None),
             ("GET", "/api/patients/{patient_id}/progress", f"{url}/progress", None),
             ("GET", "/api/patients/{patient_id}/progress", f"{url}/progress?from=2025-03-10", None),
             ("POST", "/api/patients/{patient_id}/assessments/{assessment_id}/accept",
              f"{url}/assessments/{rom.json()['id']}/accept", {"reason": "measured twice"}),
             ("GET", "/api/patients/{patient_id}/progress", f"{url}/progress", None)]
    imported = c.post("/api/patients/import?on_conflict=suffix",
                      json=c.get(f"{url}/export").json())
    assert imported.status_code == 201, imported.text[:500]
    url2 = f"/api/patients/{imported.json()['id']}"
    calls += [("GET", "/api/patients/{patient_id}/assessments", f"{url2}/assessments", None),
              ("GET", "/api/patients/{patient_id}/progress", f"{url2}/progress", None)]
    for method, route, path, body in calls:
        r = c.request(method, path, json=body)
        assert r.status_code == 200, r.text[:500]
        sent = r.json()
        loss = first_loss(sent, read_back(response_model(app, method, route), sent), path)
        assert loss is None, loss


def test_the_playing_states_keep_every_field_sent(app_client):
    """The players' states while something plays (what, pose, transition), read back
    through the answers that carry them, and the live state beside them."""
    app, c = app_client
    pid = c.post("/api/patients", json={"code": "TYPED-PLAY", **ORTH}).json()["id"]
    plan = c.post(f"/api/patients/{pid}/plans", json={"name": "c", "trajectory": CIRC}).json()
    played = c.post(f"/api/patients/{pid}/plans/{plan['id']}/play")
    assert played.status_code == 200, played.text[:500]
    c.post("/api/playback/stop")
    # a stop decelerates first: play again once the player is at rest
    assert app.state.player.wait_for_state("idle", 30.0)
    leg = c.post("/api/playback", json={**ORTH, "trajectory": {**CIRC, "ankle": FLEX}})
    ankle = c.post("/api/ankle/playback", json={"trajectory": ELLIPSE, "sample_hz": 5})
    try:
        assert leg.status_code == 200, leg.text[:500]
        assert ankle.status_code == 200, ankle.text[:500]
        answers = [("POST", "/api/playback", leg.json()), ("POST", "/api/ankle/playback", ankle.json()),
                   ("POST", "/api/patients/{patient_id}/plans/{plan_id}/play", played.json())]
        for method, path in (("GET", "/api/playback"), ("GET", "/api/ankle/playback"),
                             ("GET", "/api/live"), ("POST", "/api/playback/pause"),
                             ("GET", "/api/playback")):
            r = c.request(method, path)
            assert r.status_code == 200, r.text[:500]
            answers.append((method, path, r.json()))
        assert answers[3][2]["what"]["kind"] == "circle" and answers[3][2]["pose"] is not None
        assert answers[6][2]["transition"]["kind"] == "pause"  # a ramp in progress
        assert played.json()["what"]["plan"] == {"id": plan["id"], "name": "c"}
        for method, path, sent in answers:
            loss = first_loss(sent, read_back(response_model(app, method, path), sent), path)
            assert loss is None, loss
    finally:
        c.post("/api/playback/stop")
        c.post("/api/ankle/playback/stop")


def _run_end(app, c) -> dict:
    """The run's last state, once it ended (completed, stopped or faulted)."""
    assert app.state.runs.current.wait(30.0)
    return c.get("/api/runs/current").json()


def test_the_runs_and_their_sessions_keep_every_field_sent(app_client):
    """A run's states (idle, moving to the start, running, paused, completed, stopped,
    faulted by an emergency stop), read back through the run routes' model; its session
    and trace, a playback's session, a deleted device."""
    app, c = app_client
    c.post("/api/playback/stop")  # nothing else moves: a playback left by another test
    c.post("/api/ankle/playback/stop")
    assert app.state.player.wait_for_state("idle", 30.0)
    answers = [("GET", "/api/runs/current", c.get("/api/runs/current")),
               ("POST", "/api/runs/current/stop", c.post("/api/runs/current/stop"))]
    pid = c.post("/api/patients", json={"code": "TYPED-RUN", **ORTH}).json()["id"]
    plan = c.post(f"/api/patients/{pid}/plans",
                  json={"name": "r", "trajectory": {**CIRC, "period_s": 2.0}}).json()
    run = c.post("/api/runs", json={"plan_id": plan["id"], "patient_id": pid})
    assert run.status_code == 201, run.text[:800]
    answers += [("POST", "/api/runs", run), ("GET", "/api/runs/current", c.get("/api/runs/current")),
                ("POST", "/api/runs/current/pause", c.post("/api/runs/current/pause"))]
    answers += [("GET", "/api/runs/current", c.get("/api/runs/current")),
                ("POST", "/api/runs/current/resume", c.post("/api/runs/current/resume"))]
    done = _run_end(app, c)
    assert done["state"] == "completed" and done["summary"]["effort_nm"], done
    answers.append(("GET", "/api/runs/current", c.get("/api/runs/current")))
    sessions = [done["session_id"]]
    # given samples with a flexion, then stopped
    slow = {"mode": "flexion", "amplitude_deg": 3, "cycles": 1}
    samples = c.post("/api/runs", json={**ORTH, "trajectory": {**SAMPLES, "ankle": slow}})
    assert samples.status_code == 201, samples.text[:800]
    assert samples.json()["what"]["trajectory"] == {"kind": "samples",
                                                    "ankle": {**slow, "center_deg": 0.0}}
    answers += [("POST", "/api/runs", samples),
                ("POST", "/api/runs/current/stop", c.post("/api/runs/current/stop"))]
    sessions.append(_run_end(app, c)["session_id"])
    # the foot at another angle than where the last run left it: a move to the start first,
    # emergency-stopped (the guard's fault)
    moved = c.post("/api/runs", json={**ORTH, "trajectory": {**CIRC, "period_s": 2.0, "ankle": FOOT},
                                      "speed": 1.5, "path_tolerance_deg": 1.5})
    assert moved.status_code == 201, moved.text[:800]
    assert moved.json()["move"]["active"], moved.text[:800]
    answers += [("POST", "/api/runs", moved),
                ("POST", "/api/runs/current/estop", c.post("/api/runs/current/estop"))]
    sessions.append(_run_end(app, c)["session_id"])
    answers.append(("GET", "/api/runs/current", c.get("/api/runs/current")))
    played = c.post(f"/api/patients/{pid}/plans/{plan['id']}/play")
    assert played.status_code == 200, played.text[:500]
    c.post("/api/playback/stop")
    assert app.state.player.wait_for_state("idle", 30.0)
    for s in c.get(f"/api/sessions?patient_id={pid}").json():
        sessions.append(s["id"])
    assert len(set(sessions)) == 4, sessions
    answers.append(("GET", "/api/sessions", c.get(f"/api/sessions?patient_id={pid}")))
    for sid in sorted(set(sessions)):
        answers += [("GET", "/api/sessions/{session_id}", c.get(f"/api/sessions/{sid}")),
                    ("GET", "/api/sessions/{session_id}/trace", c.get(f"/api/sessions/{sid}/trace"))]
    assert c.post("/api/devices", json={"id": "typed-gone", "base": "orthosis-2014"}).status_code == 201
    c.post("/api/patients", json={"code": "TYPED-DEV", "leg": LEG2, "device": "typed-gone"})
    answers += [("DELETE", "/api/devices/{device_id}", c.delete("/api/devices/typed-gone?force=true")),
                ("GET", "/api/patients/{patient_id}/audit", c.get(f"/api/patients/{pid}/audit"))]
    for method, path, r in answers:
        assert r.status_code in (200, 201), (path, r.text[:500])
        sent = r.json()
        loss = first_loss(sent, read_back(response_model(app, method, path), sent), path)
        assert loss is None, loss


def test_the_accounts_answers_keep_every_field_sent(tmp_path):
    """A console with accounts: the login, who is signed in (a session, an API token),
    the tokens, the users, the audit trail of it all."""
    from app.accounts import Accounts
    from app.store import DB_FILENAME, Store, sqlite_url

    store = Store(sqlite_url(tmp_path / DB_FILENAME))
    Accounts(store).add_user("ada", "admin-secret-Pw-1", "administrator")
    store.close()
    app = create_app(Settings(data_dir=tmp_path, enable_viewer=False))
    with TestClient(app, base_url="http://127.0.0.1:8000") as c:
        c.post("/api/auth/login", json={"username": "ada", "password": "a-wrong-password"})
        answers = [("POST", "/api/auth/login", c.post("/api/auth/login", json={
            "username": "ada", "password": "admin-secret-Pw-1"})), ("GET", "/api/me", c.get("/api/me"))]
        kept = c.post("/api/me/tokens", json={"name": "kept", "expires_days": 3})
        gone = c.post("/api/me/tokens", json={"name": "gone"})
        answers += [("POST", "/api/me/tokens", kept), ("POST", "/api/me/tokens", gone),
                    ("GET", "/api/me", c.get("/api/me", headers={
                        "Authorization": f"Bearer {kept.json()['token']}"})),
                    ("DELETE", "/api/me/tokens/{token_id}", c.delete(f"/api/me/tokens/{gone.json()['id']}")),
                    ("GET", "/api/me/tokens", c.get("/api/me/tokens"))]
        user = c.post("/api/users", json={"username": "zed", "password": "zed-password-123"})
        answers += [("POST", "/api/users", user),
                    ("PATCH", "/api/users/{user_id}", c.patch(f"/api/users/{user.json()['id']}",
                                                              json={"disabled": True})),
                    ("GET", "/api/users", c.get("/api/users")),
                    ("GET", "/api/users/{user_id}/tokens", c.get("/api/users/1/tokens")),
                    ("DELETE", "/api/users/{user_id}/tokens/{token_id}",
                     c.delete(f"/api/users/1/tokens/{kept.json()['id']}")),
                    ("GET", "/api/audit", c.get("/api/audit"))]
        assert answers[-1][2].json()[0]["action"] == "auth.login-refused"
        # the last run a killed server left (as app.services.runs.install_runs reads it
        # back from its open session): its link as it was asked for
        assert app.state.runs.current is None
        app.state.runs.interrupted = {"id": 7, "state": "interrupted", "session_id": 7, "t_s": None,
                                      "duration_s": None, "fault": None,
                                      "link": {"kind": "sim", "console_id": "0" * 32}}
        answers.append(("GET", "/api/runs/current", c.get("/api/runs/current")))
        for method, path, r in answers:
            assert r.status_code in (200, 201), (path, r.text[:500])
            sent = r.json()
            loss = first_loss(sent, read_back(response_model(app, method, path), sent), path)
            assert loss is None, loss
    app.state.store.close()
