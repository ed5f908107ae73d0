"""The ankle profile (`trajectory.ankle`) end to end (issue 17): runs and the simulated
orthosis drive the ankle along it, the runtime guard sees it, `/api/simulate` answers its
tracking and torque, `/api/plans/fastest` includes its limits, stored plans keep it."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from fastapi.testclient import TestClient

from tests.app.test_runs_api import wait_state as _wait_state
from tests.conftest import ORTHOSIS_LEG

pytestmark = pytest.mark.xdist_group("ankle-runs")

DEVICE = "orthosis-2014"
CIRCLE = {"kind": "circle", "center_mm": [550, -100], "radius_mm": 50, "period_s": 8}
FLEX = {"mode": "flexion", "amplitude_deg": 10.0, "center_deg": 0.0, "cycles": 2}


def _app(data_dir):
    from app.main import create_app
    from app.settings import Settings

    return create_app(Settings(data_dir=data_dir, enable_viewer=False))


@pytest.fixture(scope="module")
def api(tmp_path_factory):
    with TestClient(_app(tmp_path_factory.mktemp("ankle-runs"))) as c:
        yield c
        c.post("/api/runs/current/estop")


def wait_state(api, states, timeout_s=60.0) -> dict:
    """tests/app/test_runs_api.py's wait, with a minute for a whole run with its profile."""
    return _wait_state(api, states, timeout_s)


def flexion_deg(t, T, prof=FLEX):
    """The profile as the README defines it: ``C - A cos(2 pi n t / T)``."""
    return prof["center_deg"] - prof["amplitude_deg"] * np.cos(2 * np.pi * prof["cycles"] * t / T)


def ankle_error_bound_deg(prof=FLEX, T=12.0) -> float:
    """The sim's ankle tracking error, derived from its parameters: the feed-forward
    carries the model's dynamics, so what the ankle's PD must hold is the disturbance the
    model leaves out, the patient's passive moment and the friction,
    ``k |q - q0| + (c + f_v) |q'| + f_c`` at their peaks; quasi-static, the error is that
    over ``kp``.  x1.5 for the dynamics of the loop (kd, the velocity filter, encoder)."""
    import robot.links  # noqa: F401  (before robot.sim)
    from robot.sim import SimParams

    p = SimParams()
    q = math.radians(abs(prof["center_deg"]) + prof["amplitude_deg"])
    qd = math.radians(prof["amplitude_deg"]) * 2 * math.pi * prof["cycles"] / T
    pm, fr = p.patient, p.friction
    dist = (pm.stiffness_nm_per_rad[2] * abs(q - pm.rest_angle_rad[2])
            + (pm.damping_nm_s_per_rad[2] + fr.viscous_nm_s_per_rad[2]) * qd + fr.coulomb_nm[2])
    return 1.5 * math.degrees(dist / p.controller.kp_nm_per_rad[2])


def test_a_run_with_a_flexion_profile_completes_and_its_measured_ankle_follows_the_planned_one(api):
    api.post("/api/runs/current/estop")
    r = api.post("/api/runs", json={"leg": ORTHOSIS_LEG, "device": DEVICE,
                                    "trajectory": {**CIRCLE, "ankle": FLEX}})
    assert r.status_code == 201, r.text
    run = r.json()
    assert run["what"]["trajectory"]["ankle"] == FLEX
    end = wait_state(api, ("completed", "stopped", "faulted"))
    assert end["state"] == "completed", end
    T = end["duration_s"]
    tr = api.get(f"/api/sessions/{run['session_id']}/trace").json()
    t = np.asarray(tr["t_s"])
    planned = np.asarray(tr["ankle_planned_deg"])
    measured = np.asarray(tr["ankle_measured_deg"])
    # the device was driven along the profile: the trace's setpoint is the profile's
    # within one trace sample of its stamp (10 ms at the profile's peak speed A w)
    peak_dps = FLEX["amplitude_deg"] * 2 * math.pi * FLEX["cycles"] / T
    assert np.allclose(planned, flexion_deg(t, T), atol=peak_dps * 0.01)
    assert planned.max() - planned.min() == pytest.approx(2 * FLEX["amplitude_deg"], abs=0.01)
    err = np.abs(measured - planned)
    bound = ankle_error_bound_deg(FLEX, T)
    assert err.max() <= bound, (err.max(), bound)
    # and it really moved: the measured swing is the planned one within the error
    assert measured.max() - measured.min() >= 2 * FLEX["amplitude_deg"] - 2 * bound
    s = api.get(f"/api/sessions/{run['session_id']}").json()
    assert s["tracking"]["ankle"]["max_abs_deg"] == pytest.approx(err.max(), abs=1e-3)
    assert s["trajectory"]["ankle"] == FLEX
    # the session's report plots the ankle beside hip and knee
    html = api.get(f"/api/sessions/{run['session_id']}/report.html").text
    assert "ankle: planned and measured" in html and "knee: planned and measured" in html


def test_simulate_answers_the_ankles_tracking_and_torque_and_the_guard_stops_on_the_ankle(api):
    body = {"leg": ORTHOSIS_LEG, "device": DEVICE, "trajectory": {**CIRCLE, "ankle": FLEX}}
    d = api.post("/api/simulate", json=body).json()
    assert d["completed"] is True, d
    bound = ankle_error_bound_deg(FLEX, d["duration_s"])
    ank = d["tracking"]["ankle"]["max_abs_deg"]
    # the bound is the sim's own: the error is most of it (the passive moment it neglects)
    assert bound / 3 < ank <= bound
    assert 0 < d["effort_nm"]["ankle"]["max_abs_nm"] < 5.0  # orthosis-2014's ankle: 5 N m
    held = api.post("/api/simulate", json={**body, "trajectory": CIRCLE}).json()
    assert held["tracking"]["ankle"]["max_abs_deg"] < ank / 10  # held at 0: nothing to track
    # a path tolerance between the ankle's error and the hip's and knee's: the ankle trips it
    tol = ank / 2
    assert max(d["tracking"][j]["max_abs_deg"] for j in ("hip", "knee")) < tol
    g = api.post("/api/simulate", json={**body, "path_tolerance_deg": tol}).json()
    assert g["completed"] is False and g["ended"] == "guard", g
    assert g["fault"]["check"] == "tracking" and g["fault"]["joint"] == "ankle"
    assert abs(g["fault"]["value"]) > g["fault"]["limit"] == pytest.approx(tol)


def test_an_ankle_too_fast_is_refused_before_anything_moves_naming_the_ankle_the_value_and_the_limit(api):
    api.post("/api/runs/current/estop")
    before = api.get("/api/runs/current").json()
    n_sessions = len(api.get("/api/sessions").json())
    fast = {**FLEX, "cycles": 20}  # A w = 10 deg x 2 pi 20 / 12 s = 104.7 deg/s > 60
    body = {"leg": ORTHOSIS_LEG, "device": DEVICE, "trajectory": {**CIRCLE, "ankle": fast}}
    for path in ("/api/runs", "/api/simulate"):
        r = api.post(path, json=body)
        assert r.status_code == 409, (path, r.text)
        det = r.json()["detail"]
        assert "ankle_speed" in det["failed"]
        c = next(c for c in det["checks"] if c["name"] == "ankle_speed")
        assert c["joint"] == "ankle" and c["ok"] is False and c["unit"] == "deg/s"
        assert c["worst"] == pytest.approx(10 * 2 * math.pi * 20 / 12.0, rel=1e-6)
        assert c["limit"] == pytest.approx(60.0)
        v = next(v for v in det["violations"] if v["check"] == "ankle_speed")
        assert "ankle" in v["message"] and "60" in v["message"]
    after = api.get("/api/runs/current").json()
    assert after["id"] == before["id"] and after["state"] == before["state"]
    assert len(api.get("/api/sessions").json()) == n_sessions


@pytest.mark.parametrize("path", ["/api/runs", "/api/simulate", "/api/plans/fastest"])
def test_a_bad_profile_is_a_422_naming_the_field_and_the_range(api, path):
    body = {"leg": ORTHOSIS_LEG, "device": DEVICE,
            "trajectory": {**CIRCLE, "ankle": {**FLEX, "amplitude_deg": 95}}}
    r = api.post(path, json=body)
    assert r.status_code == 422, r.text
    item = r.json()["detail"][0]
    assert item["field"] == "trajectory.ankle.amplitude_deg"
    assert "90" in item["allowed"]


def _oracle_peaks(T: float, prof=FLEX) -> tuple[float, float]:
    """Peak |ankle'| (deg/s) and |ankle''| (deg/s^2) of the profile over [0, T] by central
    finite differences on a 20 000-point grid (nothing of the validator's)."""
    t = np.linspace(0.0, T, 20_001)
    q = flexion_deg(t, T, prof)
    h = t[1] - t[0]
    v = (q[2:] - q[:-2]) / (2 * h)
    a = (q[2:] - 2 * q[1:-1] + q[:-2]) / (h * h)
    return float(np.abs(v).max()), float(np.abs(a).max())


def test_fastest_with_a_profile_is_never_faster_than_the_ankle_allows(api):
    body = {"leg": ORTHOSIS_LEG, "device": DEVICE, "trajectory": {**CIRCLE, "ankle": FLEX},
            "include_samples": False}
    d = api.post("/api/plans/fastest", json=body).json()
    assert d["feasible"] is True and d["trajectory"]["ankle"] == FLEX, d
    T = d["duration_s"]
    v, a = _oracle_peaks(T)
    # the finite differences' own error is below 1e-6 relative on this grid
    assert v <= 60.0 * (1 + 1e-6) and a <= 240.0 * (1 + 1e-6), (T, v, a)
    # the ankle is what bounds it: without the profile the answer is shorter, and 2 %
    # faster than the answer the ankle's acceleration is past its limit
    bare = api.post("/api/plans/fastest", json={**body, "trajectory": CIRCLE}).json()
    assert bare["duration_s"] < T
    assert _oracle_peaks(0.98 * T)[1] > 240.0
    # the answer, as answered, passes the validator with the profile
    r = api.post("/api/validate", json={"leg": ORTHOSIS_LEG, "device": DEVICE,
                                        "trajectory": d["trajectory"], "include_samples": False})
    assert r.json()["valid"] is True


def _patient(api, code, leg=ORTHOSIS_LEG):
    r = api.post("/api/patients", json={"code": code, "leg": leg, "device": DEVICE})
    assert r.status_code == 201, r.text
    return r.json()


def test_a_stored_plan_keeps_its_profile_through_a_reload_runs_with_it_and_goes_stale(tmp_path):
    traj = {**CIRCLE, "ankle": FLEX}
    with TestClient(_app(tmp_path)) as api:
        p = _patient(api, "ANK-1")
        r = api.post(f"/api/patients/{p['id']}/plans", json={"name": "circle + flexion",
                                                             "trajectory": traj})
        assert r.status_code == 201, r.text
        plan = r.json()
        assert plan["valid"] is True and plan["trajectory"]["ankle"] == FLEX
        names = [c["name"] for c in plan["validation"]["checks"]]
        assert {"ankle_range", "ankle_speed", "ankle_acceleration"} <= set(names)
    with TestClient(_app(tmp_path)) as api:   # the store reloaded by a new console
        got = api.get(f"/api/patients/{p['id']}/plans/{plan['id']}").json()
        assert got["trajectory"]["ankle"] == FLEX and got["stale"] is False
        re = api.post(f"/api/patients/{p['id']}/plans/{plan['id']}/revalidate").json()
        speed = next(c for c in re["validation"]["checks"] if c["name"] == "ankle_speed")
        assert speed["worst"] == pytest.approx(10 * 2 * math.pi * 2 / 12.0, rel=1e-6)
        # it runs with its profile
        r = api.post("/api/runs", json={"plan_id": plan["id"]})
        assert r.status_code == 201, r.text
        assert r.json()["what"]["trajectory"]["ankle"] == FLEX
        api.post("/api/runs/current/stop")
        assert wait_state(api, ("stopped", "completed"))["state"] in ("stopped", "completed")
        # and plays with it
        r = api.post(f"/api/patients/{p['id']}/plans/{plan['id']}/play", json={})
        assert r.status_code == 200, r.text
        api.post("/api/playback/stop")
        # the patient's ankle range narrows past the profile's 10 deg: stale, refused, invalid
        leg2 = {**ORTHOSIS_LEG, "ankle_min_deg": -5.0, "ankle_max_deg": 5.0}
        r = api.put(f"/api/patients/{p['id']}", json={"code": "ANK-1", "leg": leg2, "device": DEVICE})
        assert r.status_code == 200, r.text
        assert api.get(f"/api/patients/{p['id']}/plans/{plan['id']}").json()["stale"] is True
        r = api.post("/api/runs", json={"plan_id": plan["id"]})
        assert r.status_code == 409 and r.json()["detail"]["stale"] is True
        re = api.post(f"/api/patients/{p['id']}/plans/{plan['id']}/revalidate").json()
        assert re["stale"] is False and re["valid"] is False
        failed = [c["name"] for c in re["validation"]["checks"] if not c["ok"] and c["severity"] == "error"]
        assert failed == ["ankle_range"], failed


def test_time_optimal_with_a_profile_never_answers_a_motion_the_ankle_fails(api):
    """toppra times hip and knee; the answer is validated again with the ankle profile, and
    when the time-optimal motion fails it (here the flexion over its 1.4 s is too fast)
    the answer is the uniform one, which the finite-difference oracle passes."""
    body = {"leg": ORTHOSIS_LEG, "device": DEVICE, "trajectory": {**CIRCLE, "ankle": FLEX},
            "timing": "time-optimal", "include_samples": False}
    d = api.post("/api/plans/fastest", json=body).json()
    assert d["feasible"] is True and d["trajectory"]["ankle"] == FLEX, d
    v, a = _oracle_peaks(d["duration_s"])
    assert v <= 60.0 * (1 + 1e-6) and a <= 240.0 * (1 + 1e-6), (d["duration_s"], v, a)
    if d["method"] == "uniform":
        assert "ankle" in d["reason"]
        # and its code says so, for the pages to say it in their language
        assert d["reason_code"] == "optimal_fails_ankle", d
        p = d["reason_params"]
        assert p["optimal_failed"] and p["optimal_s"] < d["duration_s"], p
        assert p["value_s"] == d["value_s"] and p["field"] == d["field"], p
    else:
        assert d["reason_code"] == "time_optimal", d
    r = api.post("/api/validate", json={"leg": ORTHOSIS_LEG, "device": DEVICE,
                                        "trajectory": d["trajectory"], "include_samples": False})
    assert r.json()["valid"] is True


def test_a_stop_during_a_flexion_run_brings_the_ankle_to_rest_within_its_acceleration_limit(api):
    """The link's stop ramp (rate r: ankle'' = q'' r^2 + q' r') is planned and checked on
    all three joints: the setpoint's ankle decelerates within 240 deg/s^2 and ends at rest."""
    api.post("/api/runs/current/estop")
    prof = {**FLEX, "cycles": 8}  # A w = 41.9 deg/s, A w^2 = 175 deg/s^2 of 240
    r = api.post("/api/runs", json={"leg": ORTHOSIS_LEG, "device": DEVICE,
                                    "trajectory": {**CIRCLE, "ankle": prof}})
    assert r.status_code == 201, r.text
    time.sleep(2.0)
    api.post("/api/runs/current/stop")
    end = wait_state(api, ("stopped", "completed", "faulted"))
    assert end["state"] == "stopped", end
    tr = api.get(f"/api/sessions/{r.json()['session_id']}/trace").json()
    t = np.asarray(tr["t_s"])
    v = np.asarray(tr["ankle_planned_dps"])
    assert np.abs(v).max() > 20.0  # it was moving
    # mean accelerations over each 10 ms sample interval are at most the peak
    acc = np.abs(np.diff(v) / np.diff(t))
    assert acc.max() <= 240.0 * (1 + 1e-3), acc.max()
    assert abs(v[-1]) <= 240.0 * 0.01  # at rest within one sample of its ramp's end
