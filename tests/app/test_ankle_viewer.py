"""The ankle trainer in 3D (issue 7, item 5): its player, its REST controls, its proxied viser
scene on a real uvicorn server, and the pose that reaches the scene.

No timing assertions (machines are noisy): frames are counted, not timed.
"""

from __future__ import annotations

import asyncio
import math
import time

import httpx
import numpy as np
import pytest

from tests.app.test_viewer import decode_frame, viser_frames
from tests.conftest import serve_in_thread

ELLIPSE = {"kind": "ellipse", "center_deg": [0, 0], "radii_deg": [30, 12], "period_s": 4}
TOO_FAR = {"kind": "ellipse", "center_deg": [0, 0], "radii_deg": [50, 12], "period_s": 8}  # theta 50 > 40


# -- the motion -----------------------------------------------------------------------------

@pytest.mark.parametrize("traj", [
    {"kind": "ellipse", "center_deg": [5, -2], "radii_deg": [30, 12], "period_s": 4, "cycles": 2},
    {"kind": "line", "start_deg": [-30, 0], "end_deg": [30, 15], "duration_s": 4},
    {"kind": "freeform", "waypoints_deg": [[0, 0], [10, 5], [20, -3]], "duration_s": 5, "closed": True},
    {"kind": "freeform", "waypoints_deg": [[0, 0], [10, 5], [20, -3]], "duration_s": 5},
])
def test_the_played_motion_is_the_exercise_that_was_validated(traj):
    """The ankle's continuous motion passes through the validated samples with their exact
    rates, and its rates are the derivatives of its angles (finite differences)."""
    from app.schemas_ankle import AnkleValidateRequest
    from app.services.ankle import build_path
    from robot.ankle.motion import AnkleMotion

    path = build_path(AnkleValidateRequest.model_validate({"trajectory": traj}))
    m = AnkleMotion.from_path(path)
    assert m.duration_s == pytest.approx(path.duration_s)
    js = m.joint_state(path.t_s - path.t_s[0])
    v, a = path.rates()
    np.testing.assert_allclose(js.q[:, 0], path.theta_rad, atol=1e-12)
    np.testing.assert_allclose(js.q[:, 1], path.psi_rad, atol=1e-12)
    np.testing.assert_allclose(js.qd[:, :2], v, atol=1e-12)
    np.testing.assert_allclose(js.qdd[:, :2], a, atol=1e-12)
    t = np.linspace(0.0, m.duration_s, 20001)
    fine = m.joint_state(t)
    h = t[1] - t[0]
    assert np.max(np.abs(np.gradient(fine.q, h, axis=0)[2:-2] - fine.qd[2:-2])) < 1e-5
    assert np.max(np.abs(np.gradient(fine.qd, h, axis=0)[2:-2] - fine.qdd[2:-2])) < 1e-3


def test_given_samples_play_through_a_c2_spline_through_every_sample():
    from robot.ankle import exercises as ax
    from robot.ankle.motion import AnkleMotion

    t = np.linspace(0.0, 3.0, 61)
    path = ax.samples_path(20 * np.sin(t), 8 * np.cos(2 * t), t)
    m = AnkleMotion.from_path(path)
    js = m.joint_state(t)
    np.testing.assert_allclose(js.q[:, 0], path.theta_rad, atol=1e-12)
    np.testing.assert_allclose(js.q[:, 1], path.psi_rad, atol=1e-12)
    knots = t[1:-1]
    for side in (-1e-9, 1e-9):  # speed and acceleration continuous at every knot
        a, b = m.joint_state(knots + side), m.joint_state(knots - side)
        assert np.max(np.abs(a.qd - b.qd)) < 1e-6 and np.max(np.abs(a.qdd - b.qdd)) < 1e-5


# -- REST, in process (no viser) ---------------------------------------------------------------

@pytest.fixture(scope="module")
def aclient(tmp_path_factory):
    from fastapi.testclient import TestClient

    from app.main import create_app
    from app.settings import Settings

    app = create_app(Settings(data_dir=tmp_path_factory.mktemp("ankle-play"), enable_viewer=False,
                              devices_dir=tmp_path_factory.mktemp("ankle-play-devices")))
    with TestClient(app) as c:
        yield c


def test_a_valid_exercise_plays_and_the_controls_drive_the_ankle_player(aclient):
    c = aclient
    player = c.app.state.ankle_player
    t = c.post("/api/ankle/validate", json={"trajectory": ELLIPSE}).json()["samples"]["t_s"]
    d = t[-1] - t[0]  # the period and the ramps in and out
    r = c.post("/api/ankle/playback", json={"trajectory": ELLIPSE, "speed": 1.2, "loop": True})
    assert r.status_code == 200, r.text
    st = r.json()
    assert st["state"] == "playing" and st["speed"] == 1.2 and st["loop"] is True
    assert st["duration_s"] == pytest.approx(d) and d > 4.0 and st["viewer"] is False
    assert st["what"]["kind"] == "ellipse" and "ellipse" in st["what"]["description"]
    # the leg's player is another player: untouched
    assert c.get("/api/playback").json()["state"] == "idle"
    r = c.post("/api/ankle/playback/seek", json={"t_s": 1.5})
    assert r.status_code == 409 and "pause first" in r.json()["detail"][0]["msg"]
    assert c.post("/api/ankle/playback/pause").json()["state"] in ("pausing", "paused")
    assert player.wait_for_state("paused", 10.0)
    s = c.post("/api/ankle/playback/seek", json={"t_s": 1.5}).json()
    assert s["state"] == "seeking" and s["seek_target_s"] == 1.5
    assert player.wait_for_state("paused", 20.0)
    assert c.get("/api/ankle/playback").json()["t_s"] == pytest.approx(1.5)
    bad = c.post("/api/ankle/playback/seek", json={"t_s": d + 1.0})
    assert bad.status_code == 422 and bad.json()["detail"][0]["field"] == "t_s"
    assert f"0..{d:g} s" in bad.json()["detail"][0]["allowed"]
    assert c.post("/api/ankle/playback/speed", json={"speed": 0.5}).json()["speed"] == 0.5
    assert c.post("/api/ankle/playback/resume").json()["state"] == "playing"
    assert c.get("/api/ankle/playback").json()["state"] == "playing"
    assert c.post("/api/ankle/playback/stop").json()["state"] in ("stopping", "idle")
    assert player.wait_for_state("idle", 10.0)
    r = c.post("/api/ankle/playback/pause")
    assert r.status_code == 409 and r.json()["detail"][0]["field"] == "state"


def test_an_open_exercise_does_not_loop(aclient):
    c = aclient
    line = {"kind": "freeform", "waypoints_deg": [[0, 0], [10, 5], [20, -3]], "duration_s": 5}
    r = c.post("/api/ankle/playback", json={"trajectory": line, "loop": True})
    assert r.status_code == 409
    d = r.json()["detail"]
    assert d["control"] == "loop" and "cannot loop" in d["message"]
    assert c.get("/api/ankle/playback").json()["state"] == "idle"
    r = c.post("/api/ankle/playback", json={"trajectory": line})
    assert r.status_code == 200 and r.json()["loopable"] is False
    try:
        r = c.post("/api/ankle/playback/loop", json={"loop": True})
        assert r.status_code == 409 and r.json()["detail"][0]["field"] == "loop"
        assert "cannot loop" in r.json()["detail"][0]["msg"]
    finally:
        c.post("/api/ankle/playback/stop")
        c.app.state.ankle_player.wait_for_state("idle", 10.0)


def test_an_invalid_exercise_never_plays_and_says_why(aclient):
    r = aclient.post("/api/ankle/playback", json={"trajectory": TOO_FAR})
    assert r.status_code == 409, r.text
    d = r.json()["detail"]
    assert d["failed"] == ["rom"] and "rom" in d["message"]
    v = d["violations"][0]
    assert v["check"] == "rom" and "theta" in v["message"]
    assert aclient.get("/api/ankle/playback").json()["state"] == "idle"
    # unreachable at this lift: the IK check fails (r far below eq. 9's range)
    r = aclient.post("/api/ankle/playback", json={"trajectory": ELLIPSE, "r": 1.0})
    assert r.status_code == 409 and "ik" in r.json()["detail"]["failed"]


@pytest.mark.parametrize("body, field", [
    ({"trajectory": ELLIPSE, "speed": 0}, "speed"),
    ({"trajectory": ELLIPSE, "speed": 11}, "speed"),
    ({"trajectory": ELLIPSE, "loop": "yes"}, "loop"),
    ({"trajectory": ELLIPSE, "lambdas": [1, 1, 2.5, 5.5, 4.5]}, "lambdas"),
    ({"trajectory": {**ELLIPSE, "period_s": -1}}, "trajectory.period_s"),
])
def test_malformed_playback_requests_are_422_naming_the_field(aclient, body, field):
    r = aclient.post("/api/ankle/playback", json=body)
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["field"] == field


def test_a_restarted_app_plays_again(tmp_path):
    """Shutdown closes the players; a second start (test clients, embedding apps) reopens
    them instead of answering 500."""
    from fastapi.testclient import TestClient

    from app.main import create_app
    from app.settings import Settings

    app = create_app(Settings(data_dir=tmp_path, enable_viewer=False, devices_dir=tmp_path / "dev"))
    for _ in range(2):
        with TestClient(app) as c:
            r = c.post("/api/ankle/playback", json={"trajectory": ELLIPSE})
            assert r.status_code == 200, r.text
            assert r.json()["state"] == "playing"
        assert app.state.ankle_player.state()["state"] == "idle"
    from tests.app.test_viewer import _line

    app.state.player.reopen()
    assert app.state.player.play(_line())["state"] == "playing"
    app.state.player.close()


# -- a real server with the 3D view ------------------------------------------------------------

@pytest.fixture(scope="module")
def ankle_server(tmp_path_factory):
    from app.main import create_app
    from app.settings import Settings

    app = create_app(Settings(data_dir=tmp_path_factory.mktemp("ankle-3d"),
                              devices_dir=tmp_path_factory.mktemp("ankle-3d-devices")))
    with serve_in_thread(app) as base:
        yield app, base


pytestmark_http = pytest.mark.http


@pytestmark_http
def test_the_ankle_scene_is_proxied_on_its_own_viser_server(ankle_server):
    app, base = ankle_server
    r = httpx.get(base + "/ankle-viewer/", timeout=30)
    assert r.status_code == 200 and b"<title>Viser</title>" in r.content
    r = httpx.get(base + "/ankle-viewer", follow_redirects=False)
    assert r.status_code == 307 and r.headers["location"] == "/ankle-viewer/"
    scene = app.state.ankle_scene
    assert scene.started and scene.host == "127.0.0.1"
    assert scene.port not in (int(base.rsplit(":", 1)[1]), app.state.scene.port)


async def _ankle_frames(url: str, seconds: float) -> tuple[int, set[str]]:
    """Messages that move a node of the ankle scene, over ``seconds`` after a warm-up."""
    moved: set[str] = set()
    n = 0
    async for data in viser_frames(url, seconds, warmup=1.0):
        names = {str(m.get("name")) for m in decode_frame(data)
                 if m.get("type") in ("SetPositionMessage", "SetOrientationMessage")}
        if names:
            n += 1
            moved |= names
    return n, moved


@pytestmark_http
def test_playing_streams_the_platform_and_the_scene_shows_the_players_pose(ankle_server):
    app, base = ankle_server
    with httpx.Client(base_url=base, timeout=60) as c:
        r = c.post("/api/ankle/playback", json={"trajectory": ELLIPSE, "loop": True})
        assert r.status_code == 200, r.text
        assert r.json()["viewer"] is True
        try:
            n, moved = asyncio.run(_ankle_frames(base.replace("http://", "ws://") + "/ankle-viewer", 2.0))
            print(f"\nankle scene: {n} pose messages in 2 s through /ankle-viewer; nodes moved: "
                  f"{len(moved)}")
            assert n > 10 and len(moved) >= 4
            # paused and sought, the scene holds exactly the pose of the path at that time
            c.post("/api/ankle/playback/pause")
            assert app.state.ankle_player.wait_for_state("paused", 10.0)
            smp = c.post("/api/ankle/validate", json={"trajectory": {**ELLIPSE}, "sample_hz": 1000}).json()
            smp = smp["samples"]
            ts, psi_ref, theta_ref = (np.asarray(smp[k], float) for k in ("t_s", "psi_deg", "theta_deg"))
            scene = app.state.ankle_scene
            for t in (0.0, 1.3, 2.9):
                assert c.post("/api/ankle/playback/seek", json={"t_s": t}).status_code == 200
                assert app.state.ankle_player.wait_for_state("paused", 20.0)
                deadline = time.monotonic() + 10
                want = (np.interp(t, ts - ts[0], psi_ref), np.interp(t, ts - ts[0], theta_ref))
                # the seek's time law lands on t in float64 after its ramp, to about 1e-11 s
                # (CI saw 1.1e-9 deg off); 1e-6 deg is 1e-8 s at 100 deg/s, while a frame
                # 1 ms off would be ~0.1 deg
                tol = 1e-6
                while time.monotonic() < deadline and \
                        abs(math.degrees(scene.current_pose()[0]) - want[0]) > tol:
                    time.sleep(0.02)
                psi, theta = scene.current_pose()
                assert math.degrees(psi) == pytest.approx(np.interp(t, ts - ts[0], psi_ref), abs=tol)
                assert math.degrees(theta) == pytest.approx(np.interp(t, ts - ts[0], theta_ref), abs=tol)
        finally:
            c.post("/api/ankle/playback/stop")
            app.state.ankle_player.wait_for_state("idle", 10.0)
        # the leg's scene did not move
        assert app.state.player.state()["state"] == "idle"


def test_the_ankle_speed_factor_is_validated_as_played(aclient):
    """The ellipse (30, 12) deg at 4 s peaks at 47.1 deg/s and 74 deg/s^2: x1.2 plays
    (56.5 deg/s), x2 (94 deg/s) is refused at the start and as a later change."""
    c = aclient
    r = c.post("/api/ankle/playback", json={"trajectory": ELLIPSE, "speed": 2.0})
    assert r.status_code == 409
    d = r.json()["detail"]
    assert d["failed"] == ["speed"] and "at speed x2" in d["message"]
    assert c.get("/api/ankle/playback").json()["state"] == "idle"
    r = c.post("/api/ankle/playback", json={"trajectory": ELLIPSE, "loop": True})
    assert r.status_code == 200
    try:
        r = c.post("/api/ankle/playback/speed", json={"speed": 2.0})
        assert r.status_code == 409 and r.json()["detail"]["failed"] == ["speed"]
        [item] = r.json()["errors"]
        assert (item["reason"], item["field"], item["value"]) == ("speed_refused", "speed", 2.0)
        assert item["params"] == {"speed": 2.0, "failed": ["speed"]}
        assert r.json()["detail"]["message"] == item["msg"] == \
            "speed x2 refused: the exercise fails speed"
        assert c.get("/api/ankle/playback").json()["speed"] == 1.0
        r = c.post("/api/ankle/playback/speed", json={"speed": 1.2})
        assert r.status_code == 200 and r.json()["speed"] == 1.2
        # with the patient's own, higher limit x2 plays (once the first run has stopped)
        c.post("/api/ankle/playback/stop")
        assert c.app.state.ankle_player.wait_for_state("idle", 10.0)
        r = c.post("/api/ankle/playback", json={"trajectory": ELLIPSE, "speed": 2.0, "max_speed_dps": 100})
        assert r.status_code == 200 and r.json()["speed"] == 2.0
    finally:
        c.post("/api/ankle/playback/stop")
        c.app.state.ankle_player.wait_for_state("idle", 10.0)


async def _gui_bytes(url: str, seconds: float) -> bytes:
    """Every message viser sends a new client over ``seconds`` (the GUI panel among them),
    decoded, as UTF-8 JSON bytes.  The client says its camera first, as a browser does (a
    desktop's canvas): viser counts it connected then, and sends it its legend."""
    import msgspec

    got = b""
    async for data in viser_frames(url, seconds, canvas=(1200, 640)):
        got += msgspec.json.encode(decode_frame(data))
    return got


@pytestmark_http
def test_the_3d_panel_speaks_the_language_of_the_page_that_opens_it(ankle_server):
    # the ankle page opens /ankle-viewer/?lang=<its language>; the scene builds its GUI
    # panel from the same catalogue (static/i18n/<lang>.json) and a viewer receives it
    app, base = ankle_server
    scene = app.state.ankle_scene
    ws = base.replace("http://", "ws://") + "/ankle-viewer"
    zh = {"视图", "重置视角", "图例", "蓝色", "升降高度", "踝关节三维视图"}  # the title too
    try:
        assert httpx.get(base + "/ankle-viewer/?lang=zh", timeout=30).status_code == 200
        assert scene.lang == "zh"
        got = asyncio.run(_gui_bytes(ws, 3.0))
        assert all(w.encode() in got for w in zh), [w for w in zh if w.encode() not in got]
        assert b"Reset camera" not in got
        assert b"Rehab Console" not in got  # no English title in what a Chinese viewer gets
        # an unknown language changes nothing; English again
        assert httpx.get(base + "/ankle-viewer/?lang=fr", timeout=30).status_code == 200
        assert scene.lang == "zh"
        assert httpx.get(base + "/ankle-viewer/?lang=en", timeout=30).status_code == 200
        assert scene.lang == "en"
        got = asyncio.run(_gui_bytes(ws, 3.0))
        assert b"Reset camera" in got and b"Legend" in got and "视图".encode() not in got
        assert b"Rehab Console ankle 3D" in got
    finally:
        scene.set_language("en")


def test_the_scene_panel_texts_come_from_the_catalogue_in_each_language():
    from app.i18n import catalogue, text
    from app.viewer.ankle import AnkleScene

    sc = AnkleScene(a1_m=0.05)
    assert sc.lang == "en" and "a1 = 50 mm" in sc.legend_md and "0.18 m" in sc.legend_md
    assert "**blue**" in sc.legend_md and "lift r = " in sc._status_text()
    assert sc.set_language("zh") and not sc.set_language("zh")
    assert "**蓝色**" in sc.legend_md and "a1 = 50 mm" in sc.legend_md and "升降高度" in sc._status_text()
    assert sc.set_language("xx") and sc.lang == "en"  # not a language: English
    # every panel key in both catalogues, with the same placeholders (as the pages' test)
    keys = [k for k in catalogue("en") if k.startswith("ankle.scene.")]
    assert len(keys) >= 12 and all(k in catalogue("zh") for k in keys)
    assert text("zh", "ankle.scene.legend.scale", a1_mm=70, foot_m="0.25").endswith("脚踏板长 0.25 m）")
    with pytest.raises(KeyError):
        text("en", "no.such.key.anywhere")


def test_the_title_viser_is_built_with_is_the_catalogues_in_the_panels_language(monkeypatch):
    """viser's own first panel label (ViserServer(label=...), shown until the GUI is built,
    and named in the logs) is the catalogue's title in the panel's language, for the ankle's
    view and the leg's; no English title is written into app/."""
    import viser

    from app.i18n import text
    from app.viewer.ankle import AnkleScene
    from app.viewer.leg import OrthosisScene
    from tests.conftest import ROOT, free_port

    built: list[str] = []

    class Recording(viser.ViserServer):
        def __init__(self, *args, **kwargs):
            built.append(kwargs.get("label"))
            super().__init__(*args, **kwargs)

    monkeypatch.setattr(viser, "ViserServer", Recording)
    for cls, key in ((AnkleScene, "ankle.scene.title"), (OrthosisScene, "scene3d.title")):
        sc = cls(port=free_port())
        assert sc.label == text("en", key)
        assert sc.set_language("zh") and sc.label == text("zh", key) != text("en", key)
        try:
            sc.start()
        finally:
            sc.stop()
        assert built[-1] == text("zh", key), (cls.__name__, built)
    for title in (text("en", "ankle.scene.title"), text("en", "scene3d.title")):
        assert not [p for p in (ROOT / "app").rglob("*.py") if title in p.read_text(encoding="utf-8")], title
