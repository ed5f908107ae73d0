"""POST /api/playback validates first: an invalid trajectory never plays; the controls
move only along validated motion and say why when they cannot (409); /api/live pushes
the state to every page."""

import asyncio
import json
import time

import httpx
import pytest

from tests.conftest import SIM_LEG


def wait_state(base, *states, path="/api/playback", timeout_s=30.0) -> dict:
    """Poll ``GET path`` until its state is one of ``states`` (a condition, not a sleep)."""
    deadline = time.monotonic() + timeout_s
    while True:
        st = httpx.get(base + path, timeout=10).json()
        if st["state"] in states or time.monotonic() > deadline:
            assert st["state"] in states, st
            return st
        time.sleep(0.05)


def stop(base, path="/api/playback") -> None:
    httpx.post(base + path + "/stop", timeout=10)
    wait_state(base, "idle", path=path)


def _circle(base, period_s):
    c = httpx.post(base + "/api/plans/circles", json={"leg": SIM_LEG, "device": "llr-ro-2018"},
                   timeout=10).json()["largest"]
    return {"leg": SIM_LEG, "device": "llr-ro-2018",
            "trajectory": {"kind": "circle", "center_mm": c["center_mm"], "radius_mm": c["radius_mm"],
                           "period_s": period_s}}


def test_a_valid_trajectory_plays_and_the_controls_answer(live_server):
    stop(live_server)
    body = _circle(live_server, 8.0)
    # five laps (8 s each, plus 2 s ramps at both ends: 44 s), so that a loaded machine is
    # still playing it when the controls below are tried (one 4 s lap had finished in a run)
    body["trajectory"]["cycles"] = 5
    r = httpx.post(live_server + "/api/playback", json=body, timeout=20)
    assert r.status_code == 200, r.text
    assert r.json()["state"] == "playing" and r.json()["duration_s"] == 44.0
    what = r.json()["what"]
    assert what["kind"] == "circle" and what["description"].startswith("circle r ")
    assert what["started_from"] == "api" and what["patient"] is None and what["leg"] == SIM_LEG
    wait_state(live_server, "playing")
    r = httpx.post(live_server + "/api/playback/seek", json={"t_s": 3.0}, timeout=5)
    assert r.status_code == 409 and "pause first" in r.json()["detail"][0]["msg"]
    assert httpx.post(live_server + "/api/playback/pause", timeout=5).json()["state"] in ("pausing", "paused")
    wait_state(live_server, "paused")
    r = httpx.post(live_server + "/api/playback/seek", json={"t_s": 3.0}, timeout=5)
    assert r.json()["state"] == "seeking"
    assert wait_state(live_server, "paused")["t_s"] == pytest.approx(3.0)
    r = httpx.post(live_server + "/api/playback/seek", json={"t_s": 99.0}, timeout=5)  # > 44 s
    assert r.status_code == 422 and r.json()["detail"][0]["field"] == "t_s"
    assert httpx.post(live_server + "/api/playback/resume", timeout=5).json()["state"] == "playing"
    assert httpx.post(live_server + "/api/playback/stop", timeout=5).json()["state"] in ("stopping", "idle")
    wait_state(live_server, "idle")


def test_what_the_motion_cannot_take_is_a_409_saying_why(live_server):
    stop(live_server)
    open_curve = {"leg": SIM_LEG, "device": "llr-ro-2018",
                  "trajectory": {"kind": "freeform", "waypoints_mm": [[600, -100], [650, -50], [620, 0]],
                                 "duration_s": 8}}
    r = httpx.post(live_server + "/api/playback", json={**open_curve, "loop": True}, timeout=20)
    assert r.status_code == 409
    d = r.json()["detail"]
    assert d["control"] == "loop" and "cannot loop: it ends" in d["message"]
    assert httpx.get(live_server + "/api/playback", timeout=5).json()["state"] == "idle"
    r = httpx.post(live_server + "/api/playback", json=open_curve, timeout=20)
    assert r.status_code == 200 and r.json()["loopable"] is False
    try:
        assert "ends" in r.json()["loop_refused"]
        r = httpx.post(live_server + "/api/playback/loop", json={"loop": True}, timeout=5)
        assert r.status_code == 409 and r.json()["detail"][0]["field"] == "loop"
        assert "cannot loop" in r.json()["detail"][0]["msg"]
        # a new run while this one moves: stop it first (a run never replaces a moving one)
        r = httpx.post(live_server + "/api/playback", json=_circle(live_server, 4.0), timeout=20)
        assert r.status_code == 409 and "stop it first" in r.json()["detail"]["message"]
        assert httpx.get(live_server + "/api/playback", timeout=5).json()["what"]["kind"] == "freeform"
    finally:
        stop(live_server)
    # a closed curve may loop, and loop can be turned off while it plays
    closed = {**_circle(live_server, 4.0), "loop": True}
    r = httpx.post(live_server + "/api/playback", json=closed, timeout=20)
    assert r.status_code == 200 and r.json()["loop"] is True
    try:
        r = httpx.post(live_server + "/api/playback/loop", json={"loop": False}, timeout=5)
        assert r.status_code == 200 and r.json()["loop"] is False
    finally:
        stop(live_server)


def test_an_invalid_trajectory_gets_409_with_the_reasons_and_does_not_play(live_server):
    stop(live_server)
    r = httpx.post(live_server + "/api/playback", json=_circle(live_server, 0.5), timeout=20)
    assert r.status_code == 409
    d = r.json()["detail"]
    assert "joint_speed" in d["failed"] and d["violations"][0]["message"]
    assert httpx.get(live_server + "/api/playback", timeout=5).json()["state"] != "playing"


def test_malformed_playback_requests_get_422(live_server):
    body = _circle(live_server, 4.0)
    for bad in (0, 1e-300, 0.09, 10.5):  # 1e-300 made a played duration infinite (a 500)
        body["speed"] = bad
        r = httpx.post(live_server + "/api/playback", json=body, timeout=10)
        d = r.json()["detail"][0]
        assert r.status_code == 422 and d["field"] == "speed", (bad, r.text)
        assert "0.1" in str(d), d  # the allowed range is named
    for path in ("/api/runs", "/api/simulate"):
        r = httpx.post(live_server + path, json={**_circle(live_server, 4.0), "speed": 1e-300},
                       timeout=30)
        assert r.status_code == 422 and r.json()["detail"][0]["field"] == "speed", (path, r.text)


def test_the_speed_factor_is_validated_as_played(live_server):
    """A speed factor plays faster than planned: joint speeds x speed, accelerations x
    speed^2.  At the fastest safe period, speed 1 plays; speed 2, at the start or later,
    is refused naming the checks; a slower speed is checked too and passes."""
    base = _circle(live_server, 4.0)
    f = httpx.post(live_server + "/api/plans/fastest",
                   json={k: base[k] for k in ("leg", "device", "trajectory")}, timeout=60).json()
    assert f["feasible"] and f["field"] == "period_s"
    body = {**base, "trajectory": f["trajectory"]}
    stop(live_server)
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
        assert r.json()["detail"]["message"].startswith("speed x2 refused: the trajectory fails")
        # the refusal carries its own reason, made where the speed is checked: the field
        # and value asked, the failed checks as params (the same ones as the detail's)
        [item] = r.json()["errors"]
        assert (item["reason"], item["field"], item["value"]) == ("speed_refused", "speed", 2.0)
        assert item["params"] == {"speed": 2.0, "failed": r.json()["detail"]["failed"]}
        assert item["msg"] == r.json()["detail"]["message"]
        assert httpx.get(live_server + "/api/playback", timeout=5).json()["speed"] == 1.0
        r = httpx.post(live_server + "/api/playback/speed", json={"speed": 0.5}, timeout=20)
        assert r.status_code == 200 and r.json()["speed"] == 0.5
        # played at half speed the duration in the player's own time is unchanged
        assert r.json()["duration_s"] == f["validation"]["duration_s"]
    finally:
        stop(live_server)


# -- the live channel ---------------------------------------------------------------------

async def _listen(url: str, until, timeout_s: float = 60.0) -> list[dict]:
    """Messages of the websocket at ``url`` until ``until(messages)`` is true."""
    from websockets.asyncio.client import connect

    got: list[dict] = []
    async with connect(url, proxy=None, open_timeout=30) as ws:
        deadline = time.monotonic() + timeout_s
        while not until(got):
            left = deadline - time.monotonic()
            assert left > 0, [m.get("event") or m["type"] for m in got][-20:]
            got.append(json.loads(await asyncio.wait_for(ws.recv(), timeout=left)))
    return got


def test_the_live_channel_pushes_state_changes_and_refusals_to_every_client(live_server):
    """Two clients (two tabs) on /api/live; a REST client plays, tries a refused seek and
    stops: both hear the transitions at once, the refusal with its reason, and the state
    at no more than 15 messages a second."""
    stop(live_server)
    url = live_server.replace("http://", "ws://") + "/api/live"
    body = _circle(live_server, 4.0)

    def events(msgs):
        return [m["event"] for m in msgs if m["type"] == "event" and m["source"] == "leg"]

    async def scenario():
        listeners = [asyncio.create_task(_listen(url, lambda m: "stopped" in events(m))) for _ in range(2)]
        await asyncio.sleep(1.0)  # both connected (hello and the first state)

        def act():
            assert httpx.post(live_server + "/api/playback", json=body, timeout=20).status_code == 200
            time.sleep(1.5)
            r = httpx.post(live_server + "/api/playback/seek", json={"t_s": 1.0}, timeout=5)
            assert r.status_code == 409
            httpx.post(live_server + "/api/playback/stop", timeout=5)

        await asyncio.to_thread(act)
        return await asyncio.gather(*listeners)

    for msgs in asyncio.run(scenario()):
        assert msgs[0]["type"] == "hello" and "leg" in msgs[0]["sources"] and "ankle" in msgs[0]["sources"]
        assert msgs[1]["type"] == "state" and msgs[1]["state"]["leg"]["state"] == "idle"
        ev = events(msgs)
        assert ev[0] == "started" and ev[-2:] == ["stopping", "stopped"] and "refused" in ev
        refused = next(m for m in msgs if m.get("event") == "refused")
        assert refused["control"] == "seek" and "pause first" in refused["message"]
        assert refused["state"]["state"] == "playing"
        playing = [m for m in msgs if m["type"] == "state" and m["state"]["leg"]["state"] == "playing"]
        t = [m["state"]["leg"]["t_s"] for m in playing]
        assert len(t) >= 5 and t == sorted(t) and t[-1] > t[0]  # the time moves on, pushed
        assert playing[0]["state"]["leg"]["what"]["kind"] == "circle"
        assert playing[0]["state"]["leg"]["pose"]["hip_deg"] is not None
        seqs = [m["seq"] for m in msgs]
        assert seqs == sorted(seqs)
        # rate limit: the state messages of the playing stretch, at most 15 per second
        span = len(t) / 15.0
        print(f"\nlive: {len(t)} state messages while playing ({len(msgs)} in all)")
        assert len(t) <= 15.0 * (1.5 + 2.0) + 2 and span > 0
    snap = httpx.get(live_server + "/api/live", timeout=5).json()
    assert snap["state"]["leg"]["state"] == "idle" and snap["channel"].startswith("websocket")

