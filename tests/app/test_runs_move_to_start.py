"""A run whose device is away from the plan's start moves there first (issue 13/15): the
pre-flight plans the move from the measured pose, validated over continuous time within
the limits, the run's phase says ``moving_to_start`` (its state ``running``: every
page's Stop stops it), then the plan runs.  On the
simulated orthosis (which stays where the last run left it) and on the ROS 2 sim-robot
in another process over loopback DDS."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from fastapi.testclient import TestClient

pytestmark = pytest.mark.xdist_group("runs-move")

DEMO = "seed001-subject-1"


@pytest.fixture(scope="module")
def api(tmp_path_factory):
    from app.main import create_app
    from app.settings import Settings

    app = create_app(Settings(data_dir=tmp_path_factory.mktemp("runs-move"), enable_viewer=False,
                              sim_keeps_pose=True))
    with TestClient(app) as c:
        yield c
        c.post("/api/runs/current/estop")


def _watch(api, until, timeout_s):
    """The (state, phase) pairs seen (in order, once each) until ``until(state)`` or the
    timeout."""
    seen, deadline = [], time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        st = api.get("/api/runs/current").json()
        key = (st["state"], st.get("phase"))
        if not seen or seen[-1] != key:
            seen.append(key)
        if until(st):
            return st, seen
        time.sleep(0.03)
    return api.get("/api/runs/current").json(), seen


def _ended(st):
    return st["state"] in ("completed", "stopped", "faulted")


def test_a_sim_run_after_a_stop_mid_plan_moves_to_the_start_first_then_runs_the_plan(api):
    from app.services.demos import demo as _demo

    jt_start = None
    r = api.post("/api/runs", json={"demo": DEMO})
    assert r.status_code == 201 and r.json()["state"] == "running" and r.json()["move"] is None
    assert r.json()["phase"] == "plan"
    _watch(api, lambda s: s["t_s"] > 6.0, 30)  # a quarter of the lap: far from the start
    api.post("/api/runs/current/stop")
    st, _ = _watch(api, _ended, 30)
    assert st["state"] == "stopped"
    pose = np.radians([st["pose"]["hip_deg"], st["pose"]["knee_deg"], st["pose"]["ankle_deg"]])

    r = api.post("/api/runs", json={"demo": DEMO})
    assert r.status_code == 201, r.text
    run = r.json()
    from robot.runs import prepare

    d = _demo(DEMO)
    jt_start = prepare(d.leg, d.trajectory).start_rad
    assert (run["state"], run["phase"]) == ("running", "moving_to_start") and run["moving"]
    mv = run["move"]
    # the move starts where the last run left the device (within what the leg settles
    # under the hold after the stop: the seed's 0.3 deg tracking figure) and ends at the
    # plan's start
    assert np.allclose(np.radians(mv["from_deg"]), pose, atol=math.radians(0.3))
    assert np.allclose(np.radians(mv["to_deg"]), jt_start, atol=1e-9)
    assert max(abs(a - b) for a, b in zip(mv["from_deg"], mv["to_deg"], strict=True)) > 5.0
    st, seen = _watch(api, lambda s: s["phase"] == "plan" and s["t_s"] > 0.5, 60)
    assert seen[0] == ("running", "moving_to_start") and ("running", "plan") in seen, seen
    assert st["move"]["active"] is False
    api.post("/api/runs/current/stop")
    st, _ = _watch(api, _ended, 30)
    assert st["state"] == "stopped"
    s = api.get(f"/api/sessions/{run['session_id']}").json()
    tr = api.get(f"/api/sessions/{run['session_id']}/trace").json()
    # the session's trace is the plan's only: it begins at the plan's start, at rest
    assert s["trace_samples"] > 10 and tr["t_s"][0] == 0.0
    assert abs(math.radians(tr["hip_planned_deg"][0]) - jt_start[0]) < 1e-4
    assert abs(tr["hip_measured_deg"][0] - tr["hip_planned_deg"][0]) < 0.3
    assert abs(tr["knee_measured_deg"][0] - tr["knee_planned_deg"][0]) < 0.3


def test_a_stop_during_the_move_ends_the_run_stopped_without_starting_the_plan(api):
    r = api.post("/api/runs", json={"demo": DEMO})
    assert r.status_code == 201
    _watch(api, lambda s: s["t_s"] > 6.0, 30)
    api.post("/api/runs/current/estop")
    _watch(api, _ended, 30)
    r = api.post("/api/runs", json={"demo": DEMO})
    assert r.status_code == 201 and r.json()["phase"] == "moving_to_start"
    sid = r.json()["session_id"]
    _watch(api, lambda s: s["move"] and s["move"]["t_s"] and s["move"]["t_s"] > 0.2, 30)
    api.post("/api/runs/current/stop")
    st, seen = _watch(api, _ended, 30)
    assert st["state"] == "stopped" and ("running", "plan") not in seen, (seen, st["fault"])
    s = api.get(f"/api/sessions/{sid}").json()
    assert s["ended"] == "stopped" and s["trace_samples"] == 0


def test_the_move_is_validated_over_continuous_time_and_refused_when_it_breaks_a_limit():
    """A move the validator refuses (a request's speed limit below what even a slow move
    needs is not possible: the move is timed to the link's limits; so the check here is
    the validator's verdict on the move itself, and its refusal wording)."""
    from robot.demos import seed001_demo
    from robot.links import joint_limits
    from robot.links.move import MinimumJerkMove, move_to_start
    from robot.runs import prepare
    from robot.validation import make_limits, validate_motion

    d = seed001_demo(1)
    jt = prepare(d.leg, d.trajectory)
    lim = joint_limits(d.leg)
    q_from = 0.5 * (lim.lower_rad + lim.upper_rad)
    mv = move_to_start(q_from, jt.start_rad, lim)
    ok = validate_motion(d.leg, MinimumJerkMove(q_from, jt.start_rad, mv.duration_s), sample_hz=1.0)
    assert ok.valid
    # the same path in a tenth of the time breaks the speed limit: the validator says so
    fast = validate_motion(d.leg, MinimumJerkMove(q_from, jt.start_rad, mv.duration_s / 10),
                           limits=make_limits(d.leg.device), sample_hz=1.0)
    assert not fast.valid and "joint_speed" in fast.failed
