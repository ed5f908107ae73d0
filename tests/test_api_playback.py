"""POST /api/playback validates first: an invalid trajectory never plays."""

import time

import httpx

from .conftest import SIM_LEG


def _circle(base, period_s):
    c = httpx.post(base + "/api/plans/circles", json={"leg": SIM_LEG, "device": "llr-ro-2018"},
                   timeout=10).json()["largest"]
    return {"leg": SIM_LEG, "device": "llr-ro-2018",
            "trajectory": {"kind": "circle", "center_mm": c["center_mm"], "radius_mm": c["radius_mm"],
                           "period_s": period_s}}


def test_a_valid_trajectory_plays_and_the_controls_answer(live_server):
    body = _circle(live_server, 4.0)
    r = httpx.post(live_server + "/api/playback", json=body, timeout=20)
    assert r.status_code == 200, r.text
    assert r.json()["state"] == "playing" and r.json()["duration_s"] == 6.0
    time.sleep(0.5)
    st = httpx.get(live_server + "/api/playback", timeout=5).json()
    assert st["state"] == "playing" and 0 < st["t_s"] < 6
    assert httpx.post(live_server + "/api/playback/pause", timeout=5).json()["state"] == "paused"
    assert httpx.post(live_server + "/api/playback/seek", json={"t_s": 3.0}, timeout=5).json()["t_s"] == 3.0
    r = httpx.post(live_server + "/api/playback/seek", json={"t_s": 99.0}, timeout=5)
    assert r.status_code == 422 and r.json()["detail"][0]["field"] == "t_s"
    assert httpx.post(live_server + "/api/playback/resume", timeout=5).json()["state"] == "playing"
    assert httpx.post(live_server + "/api/playback/stop", timeout=5).json()["state"] in ("idle", "stopped")


def test_an_invalid_trajectory_gets_409_with_the_reasons_and_does_not_play(live_server):
    httpx.post(live_server + "/api/playback/stop", timeout=5)
    r = httpx.post(live_server + "/api/playback", json=_circle(live_server, 0.5), timeout=20)
    assert r.status_code == 409
    d = r.json()["detail"]
    assert "joint_speed" in d["failed"] and d["violations"][0]["message"]
    assert httpx.get(live_server + "/api/playback", timeout=5).json()["state"] != "playing"


def test_malformed_playback_requests_get_422(live_server):
    body = _circle(live_server, 4.0)
    body["speed"] = 0
    r = httpx.post(live_server + "/api/playback", json=body, timeout=10)
    assert r.status_code == 422 and r.json()["detail"][0]["field"] == "speed"


def test_the_speed_factor_is_validated_as_played(live_server):
    """A speed factor plays faster than planned: joint speeds x speed, accelerations x
    speed^2.  At the fastest safe period, speed 1 plays; speed 2, at the start or later,
    is refused naming the checks; a slower speed is checked too and passes."""
    base = _circle(live_server, 4.0)
    f = httpx.post(live_server + "/api/plans/fastest",
                   json={k: base[k] for k in ("leg", "device", "trajectory")}, timeout=60).json()
    assert f["feasible"] and f["field"] == "period_s"
    body = {**base, "trajectory": f["trajectory"]}
    httpx.post(live_server + "/api/playback/stop", timeout=5)
    r = httpx.post(live_server + "/api/playback", json={**body, "speed": 2.0}, timeout=20)
    assert r.status_code == 409, r.text
    d = r.json()["detail"]
    assert "joint_speed" in d["failed"] and "at speed x2" in d["message"]
    assert httpx.get(live_server + "/api/playback", timeout=5).json()["state"] != "playing"
    # the same trajectory validates at speed 1 (the report's own speeds are within limits)
    v = httpx.post(live_server + "/api/validate", json={**body, "include_samples": False}, timeout=20).json()
    assert v["valid"] is True
    r = httpx.post(live_server + "/api/playback", json={**body, "loop": True}, timeout=20)
    assert r.status_code == 200 and r.json()["speed"] == 1.0
    try:
        r = httpx.post(live_server + "/api/playback/speed", json={"speed": 2.0}, timeout=20)
        assert r.status_code == 409 and "joint_speed" in r.json()["detail"]["failed"]
        assert httpx.get(live_server + "/api/playback", timeout=5).json()["speed"] == 1.0
        r = httpx.post(live_server + "/api/playback/speed", json={"speed": 0.5}, timeout=20)
        assert r.status_code == 200 and r.json()["speed"] == 0.5
        # played at half speed the duration in the player's own time is unchanged
        assert r.json()["duration_s"] == f["validation"]["duration_s"]
    finally:
        httpx.post(live_server + "/api/playback/stop", timeout=5)
