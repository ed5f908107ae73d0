"""A run over REST on a ROS 2 robot (issue 15, the console side): the device's links are
listed for the Run view, and ``POST /api/runs`` with ``link: {"kind": "ros2"}`` drives
``rehab-console sim-robot`` in another process over DDS on loopback, reports the link's
health while it runs, stops across the processes and keeps the session with its trace."""

from __future__ import annotations

import time

import pytest

pytest.importorskip("cyclonedds")

import robot.links  # noqa: E402,F401
from robot.demos import seed001_demo  # noqa: E402
from robot.runs import prepare  # noqa: E402
from tests.ros2_support import (  # noqa: E402
    LAB_TIMINGS,
    fresh_domain,
    lab_device_file,
    link_overrides,
    rest_link_overrides,
    sim_robot,
)

pytestmark = [pytest.mark.dds, pytest.mark.xdist_group("dds")]


@pytest.fixture(scope="module")
def api(tmp_path_factory):
    from fastapi.testclient import TestClient

    from app.main import create_app
    from app.settings import Settings

    data = tmp_path_factory.mktemp("runs-ros2")
    lab_device_file(data / "devices")  # this machine's loose feedback timeout, as a site sets it
    app = create_app(Settings(data_dir=data, enable_viewer=False))
    with TestClient(app) as c:
        yield c
        c.post("/api/runs/current/estop")


def test_the_run_view_lists_the_links_a_device_offers(api):
    r = api.get("/api/devices/llr-ro-2018/links")
    assert r.status_code == 200
    kinds = [x["kind"] for x in r.json()["links"]]
    assert kinds == ["sim", "ros2"]
    ros = r.json()["links"][1]["settings"]
    assert ros["controller"] and isinstance(ros["domain_id"], int)
    assert api.get("/api/devices/no-such-device/links").status_code == 404


def _demo_request() -> dict:
    """Seed 001 subject I as leg + device + trajectory: the leg's device is then the one
    of this console's devices folder (the lab file), not the built-in preset."""
    from app.services.demos import demo_payload

    p = demo_payload("seed001-subject-1")
    return {"leg": p["leg"], "device": p["device"], "trajectory": p["trajectory"]}


@pytest.mark.parametrize("key", ["feedback_timeout_s", "watchdog_timeout_s"])
def test_a_rest_link_spec_may_tighten_a_timeout_but_never_loosen_it(api, key):
    """The device file (this console's) sets the value; a request above it is a 422
    naming the field and the range up to that value, and nothing starts."""
    domain = fresh_domain()
    have = LAB_TIMINGS[key]
    loose = {"kind": "ros2", **link_overrides(domain), key: have + 0.5}
    r = api.post("/api/runs", json={**_demo_request(), "link": loose})
    assert r.status_code == 422, r.text
    d = r.json()["detail"][0]
    assert d["field"] == f"link.{key}" and d["value"] == have + 0.5
    lo = {"feedback_timeout_s": 0.01, "watchdog_timeout_s": 0.05}[key]
    assert f"{lo:g}..{have:g} s" in str(r.json())  # the allowed range, up to the device's
    assert api.get("/api/runs/current").json()["state"] in ("idle", "stopped", "completed",
                                                            "faulted")


def test_a_run_on_a_domain_where_no_robot_answers_is_refused_as_device_not_ready(api):
    """Nothing listens on a fresh domain: a 409 whose error item has the reason
    ``device_not_ready`` with the link's kind (what the Run view turns into "No ROS 2
    robot answered on domain N"), and nothing runs."""
    spec = {"kind": "ros2", **rest_link_overrides(fresh_domain()), "connect_timeout_s": 0.5}
    r = api.post("/api/runs", json={**_demo_request(), "link": spec})
    assert r.status_code == 409, r.text
    items = r.json()["errors"]
    assert [it["reason"] for it in items] == ["device_not_ready"], items
    assert items[0]["params"]["link"] == "ros2"
    assert api.get("/api/runs/current").json()["state"] != "running"


def _wait(api, pred, timeout_s):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        st = api.get("/api/runs/current").json()
        if pred(st):
            return st
        time.sleep(0.05)
    return api.get("/api/runs/current").json()


def test_a_demo_runs_on_the_sim_robot_over_ros2_with_its_health_and_stops(api):
    demo = seed001_demo(1)
    jt = prepare(demo.leg, demo.trajectory)
    domain = fresh_domain()
    with sim_robot(domain, demo.leg, initial_q=jt.start_rad):
        r = api.post("/api/runs", json={**_demo_request(), "link": {"kind": "ros2",
                                                                    **rest_link_overrides(domain)}})
        assert r.status_code == 201, r.text
        assert r.json()["link"]["kind"] == "ros2"
        sid = r.json()["session_id"]
        st = _wait(api, lambda s: s["state"] == "running" and s["t_s"] > 1.5, 60)
        assert st["state"] == "running", (st["fault"], st["link"])
        h = st["link"]["health"]
        assert h["domain_id"] == domain and h["feedback_hz"] >= 50, h
        r = api.post("/api/runs/current/stop")
        assert r.status_code == 200
        st = _wait(api, lambda s: s["state"] in ("stopped", "completed", "faulted"), 30)
        assert st["state"] == "stopped", st
    s = api.get(f"/api/sessions/{sid}").json()
    assert s["ended"] == "stopped" and s["trace_samples"] > 100
    tr = api.get(f"/api/sessions/{sid}/trace").json()
    # the robot followed the plan: the measured knee within a degree of the planned one
    worst = max(abs(a - b) for a, b in zip(tr["knee_planned_deg"], tr["knee_measured_deg"], strict=True))
    assert worst < 1.0


def test_a_ros2_robot_away_from_the_start_is_moved_there_first_then_runs_the_plan(api):
    """The sim-robot process rests 15 deg (hip) and 20 deg (knee) off the plan's start:
    the run no longer answers 409; it moves there (phase moving_to_start) and runs."""
    import math

    import numpy as np

    demo = seed001_demo(1)
    jt = prepare(demo.leg, demo.trajectory)
    away = jt.start_rad + np.radians([15.0, 20.0, 0.0])
    domain = fresh_domain()
    with sim_robot(domain, demo.leg, initial_q=away):
        r = api.post("/api/runs", json={**_demo_request(), "link": {"kind": "ros2",
                                                                    **rest_link_overrides(domain)}})
        assert r.status_code == 201, r.text
        run = r.json()
        assert (run["state"], run["phase"]) == ("running", "moving_to_start")
        assert np.allclose(np.radians(run["move"]["from_deg"]), away, atol=math.radians(0.5))
        assert np.allclose(np.radians(run["move"]["to_deg"]), jt.start_rad, atol=1e-9)
        seen = []

        def moved(s):
            if not seen or seen[-1] != s["phase"]:
                seen.append(s["phase"])
            return s["phase"] == "plan" and s["t_s"] > 1.0

        st = _wait(api, moved, 90)
        assert st["state"] == "running" and st["phase"] == "plan", (seen, st["fault"])
        assert seen[0] == "moving_to_start", seen
        api.post("/api/runs/current/stop")
        st = _wait(api, lambda s: s["state"] in ("stopped", "completed", "faulted"), 30)
        assert st["state"] == "stopped", st
    tr = api.get(f"/api/sessions/{run['session_id']}/trace").json()
    # the plan began at its start: the first measured sample within a degree of it
    assert abs(math.radians(tr["hip_measured_deg"][0]) - jt.start_rad[0]) < math.radians(1.0)
    assert abs(math.radians(tr["knee_measured_deg"][0]) - jt.start_rad[1]) < math.radians(1.0)
