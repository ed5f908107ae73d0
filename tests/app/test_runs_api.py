"""Runs over REST (issue 13): start, read, pause, resume, stop, emergency-stop; the
pre-flight's 409s and the 422s; every run a session with its trace; the unpaced
prediction and seed 001's demonstration over REST; the run on the live channel."""

from __future__ import annotations

import csv
import io
import math
import time

import numpy as np
import pytest
from fastapi.testclient import TestClient

from tests.conftest import ORTHOSIS_LEG

pytestmark = pytest.mark.xdist_group("runs-api")

DEMO = "seed001-subject-1"


@pytest.fixture(scope="module")
def api(tmp_path_factory):
    from app.main import create_app
    from app.settings import Settings

    app = create_app(Settings(data_dir=tmp_path_factory.mktemp("runs"), enable_viewer=False))
    with TestClient(app) as c:
        yield c
        c.post("/api/runs/current/estop")


def wait_state(api, states, timeout_s=20.0) -> dict:
    deadline = time.monotonic() + timeout_s
    while True:
        st = api.get("/api/runs/current").json()
        if st["state"] in states or time.monotonic() > deadline:
            return st
        time.sleep(0.05)


@pytest.fixture
def idle(api):
    """No run on the device before and after the test."""
    api.post("/api/runs/current/estop")
    yield api
    api.post("/api/runs/current/estop")
    wait_state(api, ("completed", "stopped", "faulted", "idle"))


def test_a_run_starts_is_read_stopped_and_kept_as_a_session_with_its_trace(idle):
    api = idle
    r = api.post("/api/runs", json={"demo": DEMO})
    assert r.status_code == 201, r.text
    run = r.json()
    assert {"id", "state", "session_id", "link"} <= run.keys()
    assert run["state"] == "running" and run["link"]["kind"] == "sim"
    time.sleep(1.5)
    cur = api.get("/api/runs/current").json()
    assert cur["id"] == run["id"] and cur["state"] == "running"
    assert 0.5 < cur["t_s"] < cur["duration_s"] == pytest.approx(22.0)
    assert cur["samples"]["stored"] > 0  # flushed to the store during the run
    st = api.post("/api/runs/current/stop").json()
    assert st["state"] in ("stopping", "stopped")
    end = wait_state(api, ("stopped",))
    assert end["state"] == "stopped" and end["summary"]["ended"] == "stopped"
    assert end["t_s"] < 22.0

    s = api.get(f"/api/sessions/{run['session_id']}").json()
    assert s["kind"] == "run" and s["ended"] == "stopped" and s["fault"] is None
    assert s["patient_id"] is None and s["trace_samples"] == end["summary"]["samples"] > 100
    assert set(s["tracking"]) == {"hip", "knee", "ankle"}
    assert s["tracking"]["knee"]["max_abs_deg"] < 2.0 and s["endpoint_error_mm"]["x_max_abs"] >= 0

    tr = api.get(f"/api/sessions/{run['session_id']}/trace").json()
    assert tr["samples"] == s["trace_samples"]
    for k in ("t_s", "hip_planned_deg", "hip_measured_deg", "knee_planned_deg",
              "knee_measured_deg", "hip_effort_nm", "measured_x_mm", "planned_y_mm"):
        assert len(tr[k]) == tr["samples"], k
    t = np.asarray(tr["t_s"])
    assert t[0] == 0.0 and np.all(np.diff(t) > 0) and np.allclose(np.diff(t), 0.01, atol=1e-6)
    # the stored tracking is the trace's own: max |planned - measured|
    err = np.abs(np.asarray(tr["knee_planned_deg"]) - np.asarray(tr["knee_measured_deg"]))
    assert err.max() == pytest.approx(s["tracking"]["knee"]["max_abs_deg"], abs=1e-3)
    # a controlled stop: the setpoint ends at rest, and the measured speed with it, within
    # the resolution of the measured speed (one encoder count per 1 ms tick, 2.7 deg/s: a
    # 1 deg/s bound on the last filtered sample failed once in CI at 1.03 deg/s)
    import robot.links  # noqa: F401  (before robot.sim)
    from robot.sim import SimParams

    p = SimParams()
    count_dps = math.degrees(p.encoder.resolution_rad / p.dt_s)
    from robot.devices import get_device
    from robot.validation import make_limits

    lim = make_limits(get_device("llr-ro-2018"))
    for j in ("hip", "knee"):
        # the setpoint is within one trace sample (10 ms) of the end of its deceleration
        a_dps2 = math.degrees(lim.max_accel_rad_s2[j])
        assert abs(tr[f"{j}_planned_dps"][-1]) <= a_dps2 * 0.01, j
        assert abs(tr[f"{j}_measured_dps"][-1]) < count_dps, j

    text = api.get(f"/api/sessions/{run['session_id']}/trace.csv").text
    rows = list(csv.DictReader(io.StringIO(text)))
    assert len(rows) == tr["samples"]
    assert float(rows[5]["knee_measured_deg"]) == pytest.approx(tr["knee_measured_deg"][5], abs=1e-6)


def test_pause_holds_resume_goes_on_and_an_emergency_stop_ends_the_run_stopped(idle):
    api = idle
    assert api.post("/api/runs", json={"demo": DEMO}).status_code == 201
    time.sleep(0.5)
    assert api.post("/api/runs/current/pause").json()["state"] == "paused"
    time.sleep(1.0)  # the pause ramp is well under a second here
    a = api.get("/api/runs/current").json()["t_s"]
    time.sleep(0.3)
    b = api.get("/api/runs/current").json()["t_s"]
    assert a == b  # at rest along the path
    assert api.post("/api/runs/current/resume").json()["state"] == "running"
    time.sleep(0.3)
    assert api.get("/api/runs/current").json()["t_s"] > b
    st = api.post("/api/runs/current/estop").json()
    assert st["state"] == "stopped", st.get("fault")  # a fault before the stop says which
    assert st["fault"]["check"] == "estop" and st["summary"]["emergency"] is True
    s = api.get(f"/api/sessions/{st['session_id']}").json()
    assert s["ended"] == "stopped" and s["fault"]["reason"] == "emergency stop"
    # nothing runs now: pause is refused, stop is fine
    r = api.post("/api/runs/current/pause")
    assert r.status_code == 409 and "no" in r.json()["detail"]["message"]
    assert api.post("/api/runs/current/stop").status_code == 200


def test_nothing_else_moves_during_a_run(idle):
    api = idle
    assert api.post("/api/runs", json={"demo": DEMO}).status_code == 201
    r = api.post("/api/runs", json={"demo": "seed001-subject-2"})
    assert r.status_code == 409 and "another run" in r.json()["detail"]["message"]
    [item] = r.json()["errors"]  # said by its code: the run's state and id
    assert item["reason"] == "state" and item["params"]["state"] in ("ready", "running")
    assert item["params"]["run_id"] == api.get("/api/runs/current").json()["id"]
    demo = next(d for d in api.get("/api/demos").json() if d["id"] == DEMO)
    r = api.post("/api/playback", json={"leg": demo["leg"], "device": demo["device"],
                                        "trajectory": demo["trajectory"]})
    assert r.status_code == 409 and "run" in r.json()["detail"]["message"]
    assert api.get("/api/playback").json()["state"] == "idle"
    api.post("/api/runs/current/stop")
    wait_state(api, ("stopped",))
    # and a playback that moves refuses a run
    r = api.post("/api/playback", json={"leg": demo["leg"], "device": demo["device"],
                                        "trajectory": demo["trajectory"]})
    assert r.status_code == 200, r.text
    try:
        r = api.post("/api/runs", json={"demo": DEMO})
        assert r.status_code == 409 and "playback" in r.json()["detail"]["message"]
        [item] = r.json()["errors"]  # said by its code: which playback, in which state
        assert item["reason"] == "playback_active" and item["params"]["playback"] == "leg"
        assert item["params"]["state"] in ("playing", "pausing", "paused", "stopping", "seeking")
    finally:
        api.post("/api/playback/stop")


@pytest.mark.parametrize("body, field", [
    ({"demo": DEMO, "speed": 0}, "speed"),
    ({"demo": DEMO, "speed": 11}, "speed"),
    ({"demo": DEMO, "link": {"kind": "usb"}}, "link.kind"),
    ({"demo": DEMO, "link": {"kind": "sim", "rate": 3}}, "link.rate"),
    ({"demo": "seed001-subject-9"}, "demo"),
    ({}, "trajectory"),
    ({"demo": DEMO, "plan_id": 1}, "demo"),
    ({"trajectory": {"kind": "circle", "center_mm": [300, -420], "radius_mm": 40,
                     "period_s": 10}}, "leg"),
    ({"demo": DEMO, "leg": ORTHOSIS_LEG}, "leg"),
    ({"demo": DEMO, "patient_id": 0}, "patient_id"),
])
def test_bad_input_is_a_422_naming_the_field(idle, body, field):
    r = idle.post("/api/runs", json=body)
    assert r.status_code == 422, r.text
    fields = [d.get("field") for d in r.json()["detail"]]
    assert any(f == field or (f or "").endswith("." + field) for f in fields), fields
    assert idle.get("/api/runs/current").json()["state"] != "running"


def test_a_trajectory_that_fails_validation_at_its_speed_is_refused_with_its_failed_checks(idle):
    r = idle.post("/api/runs", json={"demo": DEMO, "speed": 10})
    assert r.status_code == 409
    d = r.json()["detail"]
    assert d["failed"] and "speed x10" in d["message"]
    assert idle.get("/api/runs/current").json()["state"] != "running"


def test_a_patients_plan_runs_only_while_current_and_its_run_is_in_their_sessions(idle):
    api = idle
    demo = api.get("/api/demos").json()[0]
    p = api.post("/api/patients", json={"code": "RUN-1", "leg": demo["leg"],
                                        "device": demo["device"]}).json()
    plan = api.post(f"/api/patients/{p['id']}/plans", json={"name": "seed 001 circle",
                                                            "trajectory": demo["trajectory"]}).json()
    assert plan["valid"], plan
    r = api.post("/api/runs", json={"plan_id": plan["id"]})
    assert r.status_code == 201, r.text
    sid = r.json()["session_id"]
    assert r.json()["what"]["patient"]["code"] == "RUN-1"
    api.post("/api/runs/current/stop")
    wait_state(api, ("stopped",))
    mine = api.get("/api/sessions", params={"patient": p["id"]}).json()
    assert [s["id"] for s in mine] == [sid] and mine[0]["kind"] == "run"
    assert mine[0]["plan_id"] == plan["id"] and mine[0]["ended"] == "stopped"
    # the profile changes: the plan is stale and does not run
    leg2 = {**demo["leg"], "thigh_mm": 450.0}
    r = api.put(f"/api/patients/{p['id']}", json={"code": "RUN-1", "leg": leg2, "device": demo["device"]})
    assert r.status_code == 200, r.text
    r = api.post("/api/runs", json={"plan_id": plan["id"]})
    assert r.status_code == 409 and r.json()["detail"]["stale"] is True
    assert api.post("/api/runs", json={"plan_id": 999999}).status_code == 404
    assert api.post("/api/runs", json={"demo": DEMO, "patient_id": 999999}).status_code == 404


def test_the_demonstrations_are_seed_001s_subjects_with_leg_device_and_trajectory(api):
    from robot.demos import seed001_demo

    demos = api.get("/api/demos").json()
    assert [d["id"] for d in demos] == ["seed001-subject-1", "seed001-subject-2", "seed001-subject-3",
                                        "seed000-cycling"]
    for n, d in enumerate(demos[:3], 1):
        dm = seed001_demo(n)
        assert d["device"] == "llr-ro-2018" and d["leg"]["posture"] == "lying"
        assert d["leg"]["thigh_mm"] == dm.subject.thigh_mm and d["leg"]["shank_mm"] == dm.subject.calf_mm
        assert d["trajectory"]["radius_mm"] == 110.0 and d["trajectory"]["period_s"] == 20.0
        assert d["trajectory"]["center_mm"] == pytest.approx([c * 1e3 for c in dm.circle.center_m])


@pytest.mark.parametrize("n", [1, 2, 3])
def test_the_demos_errors_over_rest_equal_robot_demos_numbers(api, n):
    """POST /api/simulate with the demo's leg, device and trajectory as a client sends
    them (mm, deg) gives robot.demos' errors, to the trace's grid (1e-5 rad, 1e-5 m: the
    REST round trip of the numbers may move a sample by one grid step)."""
    from robot.demos import run_seed001

    d = api.get("/api/demos").json()[n - 1]
    r = api.post("/api/simulate", json={"leg": d["leg"], "device": d["device"],
                                        "trajectory": d["trajectory"]})
    assert r.status_code == 200, r.text
    got = r.json()
    ref = run_seed001(n)
    assert got["completed"] is True and got["fault"] is None
    for j in ("hip", "knee"):
        e = ref.summary.joints[j]
        assert got["tracking"][j]["max_abs_deg"] == pytest.approx(math.degrees(e.max_abs_rad),
                                                                  abs=math.degrees(2e-5))
        assert got["tracking"][j]["rms_deg"] == pytest.approx(math.degrees(e.rms_rad),
                                                              abs=math.degrees(2e-5))
        assert got["tracking"][j]["max_abs_deg"] < 0.3  # seed 001: every joint error < 0.3 deg
    assert got["endpoint_error_mm"]["x_max_abs"] == pytest.approx(ref.summary.endpoint_x_max_abs_m * 1e3,
                                                                  abs=2e-2)
    assert got["endpoint_error_mm"]["y_max_abs"] == pytest.approx(ref.summary.endpoint_y_max_abs_m * 1e3,
                                                                  abs=2e-2)
    peak = float(np.abs(ref.trace.effort_nm[:, 0]).max())
    assert got["effort_nm"]["hip"]["max_abs_nm"] == pytest.approx(peak, abs=0.05)
    # and by its id
    same = api.post("/api/simulate", json={"demo": d["id"]}).json()
    assert same["tracking"]["knee"]["max_abs_deg"] == pytest.approx(got["tracking"]["knee"]["max_abs_deg"],
                                                                    abs=math.degrees(2e-5))


def test_a_simulated_patient_too_spastic_to_track_within_a_tightened_tolerance_is_stopped_by_the_guard(api):
    body = {"demo": DEMO, "speed": 4, "patient_model": {"spasticity_level": 10}}
    loose = api.post("/api/simulate", json=body).json()
    assert loose["completed"] is True and 0.5 < loose["tracking"]["knee"]["max_abs_deg"] < 2.0
    r = api.post("/api/simulate", json={**body, "path_tolerance_deg": 0.5})
    assert r.status_code == 200, r.text
    got = r.json()
    assert got["completed"] is False and got["ended"] == "guard"
    f = got["fault"]
    assert f["check"] == "tracking" and f["joint"] == "knee" and f["unit"] == "deg"
    assert abs(f["value"]) > f["limit"] == pytest.approx(0.5) and f["reason"]
    assert 0 < f["t_s"] < loose["duration_s"]
    # a patient the device cannot hold at the start: refused before it moves
    r = api.post("/api/simulate", json={"demo": DEMO, "patient_model": {"knee_effort_nm": -200}})
    assert r.json()["completed"] is False and r.json()["fault"]["check"] == "setpoint"
    # the tolerance only tightens
    r = api.post("/api/simulate", json={**body, "path_tolerance_deg": 3})
    assert r.status_code == 422 and r.json()["detail"][0]["field"].endswith("path_tolerance_deg")


def test_simulate_refuses_an_invalid_trajectory_and_a_too_long_one(api):
    r = api.post("/api/simulate", json={"demo": DEMO, "speed": 10})
    assert r.status_code == 409 and r.json()["detail"]["failed"]
    d = api.get("/api/demos").json()[0]
    long = {**d["trajectory"], "cycles": 40}  # 40 x 20 s > 600 s
    r = api.post("/api/simulate", json={"leg": d["leg"], "device": d["device"], "trajectory": long})
    assert r.status_code == 422 and r.json()["detail"][0]["field"] == "speed"
    assert "600" in r.json()["detail"][0]["allowed"]


def test_the_run_is_on_the_live_channel_state_events_and_samples(idle):
    api = idle
    with api.websocket_connect("/api/live") as ws:
        hello = ws.receive_json()
        assert "run" in hello["sources"]
        assert api.post("/api/runs", json={"demo": DEMO}).status_code == 201
        got = {"samples": [], "events": [], "states": []}
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and sum(m["n"] for m in got["samples"]) < 150:
            m = ws.receive_json()
            if m["type"] == "samples":
                got["samples"].append(m)
            elif m["type"] == "event" and m["source"] == "run":
                got["events"].append(m["event"])
            elif m["type"] == "state":
                got["states"].append(m["state"]["run"]["state"])
        api.post("/api/runs/current/stop")
        while time.monotonic() < deadline + 5 and "stopped" not in got["events"]:
            m = ws.receive_json()
            if m["type"] == "event" and m["source"] == "run":
                got["events"].append(m["event"])
    assert got["events"][0] == "started" and "stopped" in got["events"]
    assert "running" in got["states"]
    s = got["samples"]
    t = np.concatenate([m["t_s"] for m in s])
    assert np.all(np.diff(t) > 0)  # in order, none twice
    assert sum(m["n"] for m in s) >= 150 and max(m["n"] for m in s) <= 200
    for m in s:
        assert len(m["hip_planned_deg"]) == len(m["knee_measured_deg"]) == len(m["measured_mm"]) == m["n"]
    err = np.abs(np.concatenate([m["knee_planned_deg"] for m in s])
                 - np.concatenate([m["knee_measured_deg"] for m in s]))
    assert err.max() < 2.0


@pytest.mark.parametrize(("detail", "reason", "params"), [
    # the details app/runs.py raises RunStartError with, and the codes a page says them by
    ({"link": "ros2", "code": "device_not_ready"}, "device_not_ready", {"link": "ros2"}),
    ({"link": "sim", "device_state": "faulted"}, "device_not_ready",
     {"link": "sim", "device_state": "faulted"}),
    ({"playback": "ankle", "playback_state": "paused"}, "playback_active",
     {"playback": "ankle", "state": "paused"}),
    ({"measured_deg": [10.0, -40.0, 0.0], "fault": None}, "away_from_start",
     {"measured_deg": [10.0, -40.0, 0.0]}),
    ({"measured_deg": [10.0, -40.0, 0.0], "failed": ["joint_speed"]}, "away_from_start",
     {"measured_deg": [10.0, -40.0, 0.0], "failed": ["joint_speed"]}),
    ({"fault": {"joint": "knee", "value": 95.0, "limit": 90.0, "unit": "deg/s", "t_s": 0.1,
                "reason": "too fast"}}, "device_refused",
     {"joint": "knee", "value": 95.0, "limit": 90.0, "unit": "deg/s"}),
    ({"fault": None}, "device_refused", {"joint": None, "value": None, "limit": None, "unit": None}),
    ({"state": "paused", "run_id": 3}, "state", {"state": "paused", "run_id": 3}),
    ({"stale": True, "failed": ["stale"]}, "stale", {"failed": ["stale"]}),
    ({"stale": False, "failed": ["valid"]}, "failed_checks", {"failed": ["valid"]}),
])
def test_a_refused_run_carries_a_reason_code_and_its_numbers(detail, reason, params):
    from app.routes.runs import _refused

    err = _refused("why, in English", **detail)
    [item] = err.items
    assert (err.status, item["field"], item["reason"], item["params"]) == (409, "run", reason, params)
    kept = {k: v for k, v in detail.items() if k != "code"}  # a named code is not detail
    assert err.body()["detail"] == {"message": "not run: why, in English", **kept}
