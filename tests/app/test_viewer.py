"""3D view and streaming (issue 4, items 2-3): playback state machine, scene geometry,
the /viewer proxy (page and websocket) on a real uvicorn server, and a browser check.

No timing assertions: rates are printed, not asserted (machines are noisy); the only
rate check is an upper bound that catches an unpaced loop.
"""

from __future__ import annotations

import asyncio
import math
import socket
import threading
import time

import httpx
import numpy as np
import pytest

from app.convert import leg_from_rest
from app.viewer.player import FINISHED, IDLE, PAUSED, PLAYING, PlaybackStateError, Player
from robot.escm import HipESCM, KneeESCM
from robot.leg import forward_kinematics
from robot.motion import TrajectoryMotion
from robot.plans.trajectory import CircleTrajectory, LineTrajectory
from robot.workspace import Workspace
from tests.conftest import ORTHOSIS_LEG, filled_fraction, serve_in_thread

# -- helpers --------------------------------------------------------------------------


def circle_motion(leg, *, period_s=2.0, centre=(0.45, -0.15), radius=0.08):
    """A circle inside the workspace as the leg's continuous joint motion (with its ramps
    in and out: it lasts 1.5 periods)."""
    traj = CircleTrajectory(center_m=centre, radius_m=radius, period_s=period_s)
    p, _, _ = traj.evaluate(np.linspace(0.0, traj.total_duration_s, 201))
    assert Workspace(leg).contains(p).all()
    return TrajectoryMotion(leg, traj)


def decode_frame(data: bytes) -> list[dict]:
    """viser's wire format: 8-byte raw length, 8-byte compressed length, zstd msgpack."""
    import msgspec
    import zstandard

    raw_len = int.from_bytes(data[:8], "little")
    comp_len = int.from_bytes(data[8:16], "little")
    inner = zstandard.ZstdDecompressor().decompress(data[16:16 + comp_len], max_output_size=raw_len)
    return list(msgspec.msgpack.decode(inner).get("messages", ()))


def camera_message(width: int, height: int) -> bytes:
    """A browser's first message to viser: its camera, with its canvas size (viser counts the
    client connected then and runs the scene's connect callback: its legend, its framing)."""
    import msgspec

    return msgspec.msgpack.encode({
        "type": "ViewerCameraMessage", "wxyz": [1.0, 0.0, 0.0, 0.0], "position": [0.2, -2.3, 0.0],
        "fov": 0.66, "near": 0.01, "far": 100.0, "image_height": height, "image_width": width,
        "look_at": [0.2, 0.0, 0.0], "up_direction": [0.0, 0.0, 1.0]})


async def viser_frames(url: str, seconds: float, *, warmup: float = 0.0,
                       canvas: tuple[int, int] | None = None):
    """The binary frames (:func:`decode_frame`) viser sends a client of ``url`` over ``seconds``
    after ``warmup``, as they come; with ``canvas`` (width, height) the client says its
    camera first, as a browser does."""
    import viser
    from websockets.asyncio.client import connect

    async with connect(url, subprotocols=[f"viser-v{viser.__version__}"], compression=None,
                       max_size=None, proxy=None, ping_interval=None) as ws:
        assert ws.subprotocol == f"viser-v{viser.__version__}"
        if canvas is not None:
            await ws.send(camera_message(*canvas))
        t0 = time.monotonic()
        t_count, t_end = t0 + warmup, t0 + warmup + seconds
        while (now := time.monotonic()) < t_end:
            try:
                data = await asyncio.wait_for(ws.recv(), timeout=t_end - now)
            except TimeoutError:
                break
            if time.monotonic() >= t_count and isinstance(data, bytes | bytearray) and len(data) >= 16:
                yield bytes(data)


def is_pose_frame(data) -> bool:
    if not isinstance(data, bytes | bytearray) or len(data) < 16:
        return False
    return any(m.get("type") in ("SetPositionMessage", "SetOrientationMessage")
               and str(m.get("name", "")).startswith("/right/") for m in decode_frame(data))


@pytest.fixture(scope="module")
def leg():
    return leg_from_rest(**ORTHOSIS_LEG)


# -- the player (no server) -------------------------------------------------------------


class Recorder:
    def __init__(self):
        self.frames = []
        self.finished = []
        self.lock = threading.Lock()

    def on_frame(self, f):
        with self.lock:
            self.frames.append(f)

    def on_finish(self, cycles, early):
        with self.lock:
            self.finished.append((cycles, early))

    def count(self):
        with self.lock:
            return len(self.frames)


def _line(duration=0.6, cycles=1):
    """A short out-and-back line of the orthosis leg (at rest at both ends)."""
    leg = leg_from_rest(**ORTHOSIS_LEG)
    return TrajectoryMotion(leg, LineTrajectory(start_m=(0.42, -0.18), end_m=(0.46, -0.14),
                                                duration_s=duration, cycles=cycles))


def test_player_state_machine_on_its_thread():
    """The player's own thread (real time, waits on conditions only): play, pause to rest,
    a seek along the path, resume to the end, and the refusals of each state."""
    rec = Recorder()
    pl = Player(rec.on_frame, on_finish=rec.on_finish)
    try:
        assert pl.state()["state"] == IDLE
        for action in (pl.pause, pl.resume, lambda: pl.seek(0.1)):
            with pytest.raises(PlaybackStateError):
                action()
        st = pl.play(_line(2.0), speed=1.0)
        assert st["state"] == PLAYING and st["duration_s"] == pytest.approx(2.0)
        with pytest.raises(PlaybackStateError, match="stop it first"):
            pl.play(_line())
        deadline = time.monotonic() + 10
        while rec.count() < 5 and time.monotonic() < deadline:
            time.sleep(0.01)
        st = pl.pause()
        assert st["state"] in ("pausing", PAUSED)
        assert pl.wait_for_state(PAUSED, 10.0)
        t_paused = pl.state()["t_s"]
        n = rec.count()
        time.sleep(0.15)
        assert pl.state()["t_s"] == t_paused  # time stands still while paused
        assert rec.count() <= n + 1           # no frames while paused (one may be in flight)
        assert pl.pause()["state"] == PAUSED  # pause while paused: no-op
        st = pl.seek(1.5)
        assert st["state"] == "seeking"
        assert pl.wait_for_state(PAUSED, 20.0)
        assert pl.state()["t_s"] == pytest.approx(1.5)
        deadline = time.monotonic() + 5
        while rec.frames[-1].t_s != pytest.approx(1.5) and time.monotonic() < deadline:
            time.sleep(0.01)
        assert rec.frames[-1].t_s == pytest.approx(1.5)  # the move ends at its target's pose
        with pytest.raises(ValueError):
            pl.seek(2.01)
        assert pl.resume()["state"] == PLAYING
        assert pl.wait_for_state(FINISHED, 10.0)
        st = pl.state()
        assert st["t_s"] == pytest.approx(2.0) and st["cycles_completed"] == 1
        deadline = time.monotonic() + 10  # on_finish runs on the player's thread, after the state
        while not rec.finished and time.monotonic() < deadline:
            time.sleep(0.01)
        assert rec.finished == [(1, False)]
        deadline = time.monotonic() + 5
        while rec.frames[-1].t_s != pytest.approx(2.0) and time.monotonic() < deadline:
            time.sleep(0.01)
        assert rec.frames[-1].t_s == pytest.approx(2.0)  # the last frame is the end pose
        with pytest.raises(PlaybackStateError):
            pl.pause()
        st = pl.stop()
        assert st["state"] == IDLE and st["duration_s"] == 0.0
        assert rec.finished == [(1, False)]  # it had finished: no second call
        pl.stop()                            # idempotent
        assert len(rec.finished) == 1
        with pytest.raises(ValueError):
            pl.play(_line(), speed=0)
    finally:
        pl.close()


def test_player_loops_and_counts_cycles():
    rec = Recorder()
    pl = Player(rec.on_frame, on_finish=rec.on_finish)
    try:
        pl.play(_line(0.2), speed=2.0, loop=True)
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and pl.state()["cycles_completed"] < 3:
            time.sleep(0.02)
        st = pl.state()
        assert st["state"] == PLAYING and st["cycles_completed"] >= 3 and st["loop"]
        assert 0.0 <= st["t_s"] <= 0.2
        # a new run is refused while this one moves; stopped, it comes to rest first
        with pytest.raises(PlaybackStateError):
            pl.play(_line(), loop=False)
        pl.stop()
        assert pl.wait_for_state(IDLE, 10.0)
        assert rec.finished and rec.finished[0][1] is True and rec.finished[0][0] >= 3
    finally:
        pl.close()


def test_player_is_paced():
    rec = Recorder()
    pl = Player(rec.on_frame, rate_hz=60.0)
    try:
        pl.play(_line(10.0), loop=True)
        t0 = time.monotonic()
        time.sleep(1.0)
        n, dt = rec.count(), time.monotonic() - t0
        print(f"player: {n / dt:.1f} frames/s at 60 Hz")
        assert n > 0
        assert n <= 60 * dt * 1.5 + 5  # an unpaced loop would emit thousands
        speeds = [f.t_s for f in rec.frames]
        assert all(b >= a for a, b in zip(speeds, speeds[1:], strict=False))
    finally:
        pl.close()


# -- scene geometry (no browser) ------------------------------------------------------------


def test_rig_geometry_follows_the_model_and_the_escms(leg):
    from app.viewer.leg import LegRig

    rig = LegRig(leg, leg.device, "/right")
    hip_e, knee_e = HipESCM.from_device(leg.device), KneeESCM.from_device(leg.device)
    assert rig.y_leg == pytest.approx(-0.10)  # right leg at -y
    for hip, knee in ((0.1, -0.3), (0.6, -1.2), (1.1, -2.1)):
        pose = rig.compute_pose(hip, knee)
        fk = forward_kinematics(leg, hip, knee)
        ax, ay, az = pose["foot"]["position"]
        assert (ax, az) == pytest.approx(tuple(fk), abs=1e-9) and ay == pytest.approx(rig.y_leg)
        assert pose["target"]["position"] == pytest.approx((fk[0], rig.y_leg, fk[1]))
        # lead screw 1 spans A1-B1, lead screw 2 spans D2-E2: their lengths are the ESCMs'
        assert pose["screw1"]["height"] == pytest.approx(float(hip_e.screw_length_m(hip)), abs=1e-9)
        assert pose["screw2"]["height"] == pytest.approx(float(knee_e.screw_length_m(knee)), abs=1e-9)
        # tail + working part = the sliding bar E2F2 of fixed length
        assert pose["screw2"]["height"] + pose["screw2_tail"]["height"] == \
            pytest.approx(knee_e.lead_screw_m, abs=1e-9)
        assert pose["screw1"]["height"] + pose["screw1_tail"]["height"] == \
            pytest.approx(rig.screw1_total_m, abs=1e-9)
        for name in ("thigh", "shank", "foot"):
            assert np.linalg.norm(pose[name]["wxyz"]) == pytest.approx(1.0)
    # the hip screw shortens as the hip flexes; the knee screw lengthens as the knee extends
    assert rig.compute_pose(1.0, -1.0)["screw1"]["height"] < rig.compute_pose(0.2, -1.0)["screw1"]["height"]
    assert rig.compute_pose(0.5, -0.3)["screw2"]["height"] > rig.compute_pose(0.5, -2.0)["screw2"]["height"]
    # E2 lies on the crus at c2 from the knee, whatever the knee angle
    kp = rig.knee_points_thigh(-1.0)
    e2 = np.array(kp["E2"]) - np.array([leg.thigh_m, 0.0])
    assert np.hypot(*e2) == pytest.approx(knee_e.c2_m)
    assert math.atan2(e2[1], e2[0]) == pytest.approx(-1.0)


def test_left_rig_mirrors_and_motor_device_draws_without_screws():
    import dataclasses

    from app.viewer.leg import LegRig

    leg = leg_from_rest(**ORTHOSIS_LEG)
    left = LegRig(dataclasses.replace(leg, side="left"), leg.device, "/left")
    assert left.y_leg == pytest.approx(0.10) and left.out == 1.0
    llr = leg_from_rest(thigh_mm=420, shank_mm=330, hip_min_deg=10, hip_max_deg=70,
                        knee_min_deg=-110, knee_max_deg=-10, device="llr-ro-2018")
    rig = LegRig(llr, llr.device, "/right")
    pose = rig.compute_pose(0.5, -1.0)
    assert "screw1" not in pose and "screw2" not in pose and "foot" in pose


# -- the real server ---------------------------------------------------------------------


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def viewer_server(tmp_path_factory):
    """The console with the viewer, served by uvicorn on a free loopback port (a thread)."""
    from app.main import create_app
    from app.settings import Settings

    app = create_app(Settings(data_dir=tmp_path_factory.mktemp("viewer-data")))
    with serve_in_thread(app) as base:
        yield app, base


pytestmark_http = pytest.mark.http


@pytestmark_http
def test_viewer_page_is_proxied(viewer_server):
    app, base = viewer_server
    r = httpx.get(base + "/viewer/", timeout=30)
    assert r.status_code == 200
    assert r.headers["content-type"].startswith("text/html")
    assert b"<title>Viser</title>" in r.content
    r2 = httpx.get(base + "/viewer/", headers={"accept-encoding": "identity"}, timeout=30)
    assert r2.content == r.content  # gzip or not, the same page
    r = httpx.get(base + "/viewer", follow_redirects=False)
    assert r.status_code == 307 and r.headers["location"] == "/viewer/"
    assert httpx.get(base + "/viewer/no-such-file.js").status_code == 404
    scene = app.state.scene
    assert scene.started and scene.host == "127.0.0.1" and scene.port != int(base.rsplit(":", 1)[1])


async def _count_pose_frames(url: str, seconds: float, warmup: float = 0.5) -> tuple[int, float]:
    n = 0
    async for data in viser_frames(url, seconds, warmup=warmup):
        n += is_pose_frame(data)
    return n, seconds


@pytestmark_http
def test_websocket_streams_pose_updates_and_controls_work(viewer_server, leg):
    from app.services.playback import start_playback

    app, base = viewer_server
    ws_url = base.replace("http://", "ws://") + "/viewer"
    motion = circle_motion(leg, period_s=2.0)
    st = start_playback(app.state, motion, speed=1.0, loop=True, leg=leg)
    assert st["state"] == "playing"
    try:
        n, secs = asyncio.run(_count_pose_frames(ws_url, 2.0))
        print(f"pose updates through /viewer, 1 client: {n / secs:.1f} per s")
        assert n > 0

        st = httpx.get(base + "/api/playback").json()
        assert st["state"] == "playing" and st["duration_s"] == pytest.approx(3.0) and st["loop"]
        assert st["speed"] == 1.0 and 0 <= st["t_s"] <= 3.0

        r = httpx.post(base + "/api/playback/pause")
        assert r.status_code == 200 and r.json()["state"] in ("pausing", "paused")
        assert app.state.player.wait_for_state("paused", 10.0)
        t_paused = httpx.get(base + "/api/playback").json()["t_s"]
        n_paused, _ = asyncio.run(_count_pose_frames(ws_url, 1.0, warmup=0.5))
        print(f"pose updates while paused: {n_paused}")
        assert n_paused == 0
        assert httpx.get(base + "/api/playback").json()["t_s"] == pytest.approx(t_paused)

        r = httpx.post(base + "/api/playback/seek", json={"t_s": 3.5})
        assert r.status_code == 422
        d = r.json()["detail"][0]
        assert d["field"] == "t_s" and d["value"] == 3.5 and "0..3" in d["allowed"]
        assert httpx.post(base + "/api/playback/seek", json={"t_s": -1}).status_code == 422
        assert httpx.post(base + "/api/playback/seek", json={}).status_code == 422
        r = httpx.post(base + "/api/playback/seek", json={"t_s": 0.5})
        assert r.status_code == 200 and r.json()["state"] == "seeking"  # along the path
        assert app.state.player.wait_for_state("paused", 20.0)
        assert httpx.get(base + "/api/playback").json()["t_s"] == pytest.approx(0.5)
        target_hip = float(motion.joint_state([0.5]).q[0, 0])  # the seek moved the leg there
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline and abs(app.state.scene.current_pose()[0] - target_hip) > 1e-9:
            time.sleep(0.02)
        assert app.state.scene.current_pose()[0] == pytest.approx(target_hip, abs=1e-9)

        r = httpx.post(base + "/api/playback/speed", json={"speed": 0.5})
        assert r.status_code == 200 and r.json()["speed"] == 0.5
        assert httpx.post(base + "/api/playback/speed", json={"speed": 0}).status_code == 422
        r = httpx.post(base + "/api/playback/resume")
        assert r.status_code == 200 and r.json()["state"] == "playing"
        n, secs = asyncio.run(_count_pose_frames(ws_url, 1.0))
        print(f"pose updates after resume: {n / secs:.1f} per s")
        assert n > 0

        r = httpx.post(base + "/api/playback/stop")
        assert r.status_code == 200 and r.json()["state"] in ("stopping", "idle")
        assert app.state.player.wait_for_state("idle", 10.0)
        for action in ("pause", "resume"):
            r = httpx.post(base + f"/api/playback/{action}")
            assert r.status_code == 409
            assert r.json()["detail"][0]["field"] == "state" and r.json()["detail"][0]["value"] == "idle"
        assert httpx.post(base + "/api/playback/seek", json={"t_s": 0}).status_code == 409
    finally:
        app.state.player.stop()
        app.state.player.wait_for_state("idle", 10.0)


@pytestmark_http
def test_websocket_without_viser_protocol_is_refused_by_viser(viewer_server):
    """The proxy passes viser's version check through: no subprotocol, no scene."""
    from websockets.asyncio.client import connect
    from websockets.exceptions import ConnectionClosed

    app, base = viewer_server

    async def run():
        async with connect(base.replace("http://", "ws://") + "/viewer", proxy=None,
                           compression=None) as ws:
            with pytest.raises(ConnectionClosed):
                for _ in range(50):
                    await asyncio.wait_for(ws.recv(), timeout=5)
            return ws.close_code

    assert asyncio.run(run()) in (1002, 1000, 1006, 1011)


def test_viewer_can_be_disabled():
    from fastapi import FastAPI
    from fastapi.testclient import TestClient

    from app.errors import install_error_handlers
    from app.routes.viewer import install_viewer

    class Off:
        enable_viewer = False

    app = FastAPI()
    install_error_handlers(app)
    install_viewer(app, Off())
    assert app.state.scene is None and app.state.player is not None
    with TestClient(app) as c:
        assert c.get("/viewer/").status_code == 503
        st = c.get("/api/playback").json()
        assert st["state"] == "idle" and st["viewer"] is False
        assert c.post("/api/playback/pause").status_code == 409
    with pytest.raises(RuntimeError):
        install_viewer(app, Off())


# -- browser --------------------------------------------------------------------------------

@pytest.mark.browser
@pytest.mark.xdist_group("browser")
@pytestmark_http
def test_browser_renders_the_orthosis(viewer_server, leg, artifacts, browser):
    from app.services.playback import start_playback

    app, base = viewer_server
    start_playback(app.state, circle_motion(leg, period_s=4.0), loop=True, leg=leg)
    scene = app.state.scene
    shot = artifacts / "viewer.png"
    page = browser.new_page(viewport={"width": 1280, "height": 800})
    try:
        logs: list[str] = []
        page.on("console", lambda m: logs.append(m.text))
        page.goto(base + "/viewer/")
        page.wait_for_selector("canvas", timeout=30000)
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and not any("Connected" in m for m in logs):
            page.wait_for_timeout(200)
        assert any("Connected" in m and "/viewer" in m for m in logs), logs[-10:]
        sent = scene.poses_sent
        # the client fades the scene in and loads its lighting; in software WebGL
        # on a busy machine that takes a while: wait until the view has content
        deadline = time.monotonic() + 60
        filled = 0.0
        while True:
            page.wait_for_timeout(1500)
            filled = filled_fraction(page.screenshot(timeout=120_000), MIDDLE)
            if filled > 0.1 or time.monotonic() > deadline:
                break
        page.screenshot(path=str(shot), timeout=120_000)
        assert scene.poses_sent > sent  # playing while the browser watches
        # the share button is off
        assert page.locator("text=Share").count() == 0
    finally:
        page.close()
        app.state.player.stop()
        app.state.player.wait_for_state("idle", 10.0)
    print(f"screenshot {shot}: {filled:.0%} of the view drawn")
    assert filled > 0.1, "the 3D view stayed (nearly) blank"
    assert shot.stat().st_size > 10_000


MIDDLE = (300, 150, 950, 650)  # the middle of a 1280 x 800 view


@pytestmark_http
def test_the_view_shows_the_forms_leg_while_nothing_plays(viewer_server, leg):
    """POST /api/viewer/preview: the leg at rest, no trajectory, the legend of its device;
    a playing exercise keeps the view."""
    from app.services.playback import start_playback

    app, base = viewer_server
    scene = app.state.scene
    other = leg_from_rest(thigh_mm=420, shank_mm=330, hip_min_deg=10, hip_max_deg=70, knee_min_deg=-110,
                          knee_max_deg=-10, device="llr-ro-2018")
    body = {"leg": {"thigh_mm": 420, "shank_mm": 330, "hip_min_deg": 10, "hip_max_deg": 70,
                    "knee_min_deg": -110, "knee_max_deg": -10}, "device": "llr-ro-2018"}
    start_playback(app.state, circle_motion(leg, period_s=4.0), loop=True, leg=leg)
    try:
        r = httpx.post(base + "/api/viewer/preview", json=body, timeout=30).json()
        assert r["shown"] is False and "playing" in r["reason"]
        assert scene.rig().leg.thigh_m == pytest.approx(leg.thigh_m)
    finally:
        app.state.player.stop()
        assert app.state.player.wait_for_state("idle", 10.0)
    r = httpx.post(base + "/api/viewer/preview", json=body, timeout=30).json()
    assert r == {"shown": True, "reason": "shown"}
    assert scene.rig().leg.thigh_m == pytest.approx(other.thigh_m) and scene.rig().device.id == "llr-ro-2018"
    assert scene.current_pose() is None and scene._trajectory is None
    for legend in [e.markdown for e in scene._legends.values() if e.markdown is not None]:
        assert "gold rod" not in legend.content and "motors" in legend.content
    again = httpx.post(base + "/api/viewer/preview", json=body, timeout=30).json()
    assert again == {"shown": True, "reason": "already shown"}
    bad = httpx.post(base + "/api/viewer/preview", json={**body, "device": "no-such"}, timeout=30)
    assert bad.status_code == 422 and bad.json()["detail"][0]["field"] == "device"
