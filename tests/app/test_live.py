"""The push channel /api/live (issue 11, item 4): who may listen, what a client without the
token is told, and the hub's bounds (a client that falls behind is dropped, not queued
for without end; a full house is refused)."""

from __future__ import annotations

import asyncio
import json

import pytest
from starlette.websockets import WebSocketDisconnect

from app.live import LiveHub
from tests.conftest import SIM_LEG

TOKEN = "live-token-for-the-tests-0123456789"


@pytest.fixture(scope="module")
def remote(tmp_path_factory):
    """An app with an access token (remote mode), in process, no 3D view."""
    from fastapi.testclient import TestClient

    from app.main import create_app
    from app.settings import Settings

    app = create_app(Settings(data_dir=tmp_path_factory.mktemp("live-remote"), token=TOKEN,
                              enable_viewer=False))
    with TestClient(app) as c:
        yield c


def _auth() -> dict:
    return {"Authorization": f"Bearer {TOKEN}"}


def _play(c) -> None:
    circle = c.post("/api/plans/circles", json={"leg": SIM_LEG, "device": "llr-ro-2018"},
                    headers=_auth()).json()["largest"]
    p = c.post("/api/patients", json={"code": "LIVE-1", "leg": SIM_LEG, "device": "llr-ro-2018"},
               headers=_auth()).json()
    traj = {"kind": "circle", "center_mm": circle["center_mm"], "radius_mm": circle["radius_mm"] - 5,
            "period_s": 30}
    plan = c.post(f"/api/patients/{p['id']}/plans", json={"name": "live", "trajectory": traj},
                  headers=_auth()).json()
    r = c.post(f"/api/patients/{p['id']}/plans/{plan['id']}/play", json={}, headers=_auth())
    assert r.status_code == 200, r.text


def test_the_live_channel_needs_the_token_or_the_viewer_cookie_in_remote_mode(remote):
    c = remote
    with pytest.raises(WebSocketDisconnect) as e:
        with c.websocket_connect("/api/live") as ws:
            ws.receive_text()
    assert e.value.code == 4401
    with pytest.raises(WebSocketDisconnect) as e:  # another site's page: refused first
        with c.websocket_connect("/api/live", headers={**_auth(), "Origin": "http://evil.example"}) as ws:
            ws.receive_text()
    assert e.value.code == 4403
    with c.websocket_connect("/api/live", headers=_auth()) as ws:
        assert json.loads(ws.receive_text())["type"] == "hello"
    # a page gets the viewer cookie once (with the header) and the browser sends it
    assert c.post("/api/viewer-access", headers=_auth()).json()["cookie_set"] is True
    try:
        with c.websocket_connect("/api/live") as ws:
            hello = json.loads(ws.receive_text())
            state = json.loads(ws.receive_text())
        assert hello["type"] == "hello" and state["type"] == "state"
        assert set(state["state"]) >= {"leg", "ankle"}
    finally:
        c.cookies.clear()


def test_without_the_token_the_state_says_what_plays_but_not_for_whom(remote):
    c = remote
    _play(c)
    try:
        mine = c.get("/api/live", headers=_auth()).json()["state"]["leg"]["what"]
        assert mine["patient"]["code"] == "LIVE-1" and mine["plan"]["name"] == "live"
        assert mine["leg"]["thigh_mm"] == SIM_LEG["thigh_mm"]
        for path in ("/api/live", "/api/playback"):
            r = c.get(path).json()
            what = r["state"]["leg"]["what"] if path == "/api/live" else r["what"]
            assert what["kind"] == "circle" and "circle r" in what["description"]
            assert not {"patient", "plan", "leg"} & set(what), (path, what)
        with c.websocket_connect("/api/live", headers=_auth()) as ws:  # let in: told all
            for _ in range(2):
                m = json.loads(ws.receive_text())
            assert m["state"]["leg"]["what"]["patient"]["code"] == "LIVE-1"
    finally:
        c.post("/api/playback/stop", headers=_auth())
        assert c.app.state.player.wait_for_state("idle", 30.0)


# -- the hub's bounds -------------------------------------------------------------------------

class StuckSocket:
    """A websocket whose client stopped reading: every send after the first ``free`` blocks."""

    def __init__(self, free: int):
        self.free = free
        self.sent: list[dict] = []
        self.closed: tuple[int, str] | None = None
        self.release = asyncio.Event()
        self.gone = asyncio.Event()

    async def accept(self):
        pass

    async def receive(self):
        await self.gone.wait()
        return {"type": "websocket.disconnect"}

    async def send_text(self, text: str):
        if len(self.sent) >= self.free:
            await self.release.wait()
        self.sent.append(json.loads(text))

    async def close(self, code: int = 1000, reason: str = ""):
        self.closed = (code, reason)
        self.gone.set()


def test_a_client_that_falls_behind_is_dropped_and_a_full_house_refused():
    async def scenario():
        hub = LiveHub(queue_size=8, max_clients=1, state_hz=50, send_timeout_s=0.3)
        hub.add_source("leg", lambda: {"state": "idle", "moving": False})
        slow = StuckSocket(free=2)  # hello and the first state, then it reads no more
        task = asyncio.create_task(hub.serve(slow))
        while len(slow.sent) < 2:
            await asyncio.sleep(0.01)
        late = StuckSocket(free=100)
        await hub.serve(late)  # one client at most: refused at once
        assert late.closed is not None and late.closed[0] == 1013 and not late.sent
        for i in range(100):  # far more than its queue holds
            hub.event("leg", "cycle", n=i)
        await asyncio.wait_for(task, 5)
        return hub, slow

    hub, slow = asyncio.run(scenario())
    assert slow.closed == (1013, "too slow: reconnect") and hub.dropped == 1 and hub.clients == 0
    assert len(slow.sent) == 2


def test_state_messages_are_rate_limited_and_events_are_not():
    async def scenario():
        hub = LiveHub(state_hz=10, heartbeat_s=60)
        tick = {"n": 0}

        def snap():
            tick["n"] += 1
            return {"state": "playing", "moving": True, "t_s": tick["n"]}

        hub.add_source("leg", snap)
        ws = StuckSocket(free=10**6)
        task = asyncio.create_task(hub.serve(ws))
        await asyncio.sleep(0.05)
        loop = asyncio.get_running_loop()
        t0 = loop.time()
        for i in range(30):  # 30 events in about a second
            hub.event("leg", "cycle", n=i)
            await asyncio.sleep(1 / 30)
        elapsed = loop.time() - t0
        await ws.close()
        await asyncio.wait_for(task, 5)
        return ws.sent, elapsed

    sent, elapsed = asyncio.run(scenario())
    events = [m for m in sent if m["type"] == "event"]
    states = [m for m in sent if m["type"] == "state"]
    assert [m["n"] for m in events] == list(range(30))  # every event, in order
    assert len(states) <= 10 * elapsed + 3  # at most 10 a second (plus the first)
    assert len(states) >= 3
    assert [m["seq"] for m in sent] == sorted(m["seq"] for m in sent)
