"""Custom device profiles (POST/DELETE /api/devices: app/routes/devices_custom.py over
app/services/devices.py) and the two pages of the studio: the mechanism studio and the ankle
trainer, in a real browser."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import pytest

from tests.conftest import ORTHOSIS_LEG

ENV = "REHAB_CONSOLE_DEVICES_DIR"
HIP_PSO = {"a1_mm": 188.37070208650871, "b1_mm": 200.0, "r1_mm": 200.0, "beta1_deg": 138.32085878220667}
KNEE_PSO = {"a2_mm": 93.26397437560125, "b2_mm": 77.61555577244692, "beta2_deg": 65.666894859436}
KNEE_UNOPT = {"a2_mm": 80.0, "b2_mm": 60.0, "beta2_deg": 80.0}


@pytest.fixture(scope="module")
def devices_app(tmp_path_factory):
    from app.main import create_app
    from app.settings import Settings
    from robot.devices import reload_devices

    data = tmp_path_factory.mktemp("studio-data")
    settings = Settings(data_dir=data, enable_viewer=False, devices_dir=None)
    app = create_app(settings)
    yield app, data
    reload_devices()


@pytest.fixture(scope="module")
def dclient(devices_app):
    from fastapi.testclient import TestClient

    with TestClient(devices_app[0]) as c:
        yield c


def _detail(resp, status: int) -> dict:
    assert resp.status_code == status, resp.text[:800]
    d = resp.json()["detail"]
    return d[0] if isinstance(d, list) else {"msg": d}


# --------------------------------------------------------------------------------------
# REST: custom devices
# --------------------------------------------------------------------------------------
def test_a_custom_device_is_created_listed_used_and_deleted(dclient, devices_app):
    _, data = devices_app
    body = {"id": "studio-pso", "name": "Orthosis with the PSO designs", "hip_escm": HIP_PSO,
            "knee_escm": KNEE_PSO}
    r = dclient.post("/api/devices", json=body)
    assert r.status_code == 201, r.text
    d = r.json()
    assert d["device"]["id"] == "studio-pso" and d["created"] is True and d["file"] == "studio-pso.json"
    assert d["device"]["actuators"]["hip"]["a1_mm"] == pytest.approx(HIP_PSO["a1_mm"])
    assert d["device"]["actuators"]["knee"]["beta2_deg"] == pytest.approx(KNEE_PSO["beta2_deg"])
    # the rest is the base's: ranges, limits, lead, belt, the knee's c2 and screw
    assert d["device"]["thigh_mm"] == {"min": 305.0, "max": 395.0}
    assert d["device"]["actuators"]["knee"]["screw_length_mm"] == 270
    assert d["mechanism"]["hip"]["lever_min_mm"] == pytest.approx(163.83, abs=0.01)
    assert d["mechanism"]["knee"]["d2_range_mm"] == pytest.approx(52.92, abs=0.01)
    assert d["warnings"] == []
    # the file is a device file like the presets
    path = data / "devices" / "studio-pso.json"
    raw = json.loads(path.read_text())
    from robot.devices import parse_device

    assert parse_device(raw).id == "studio-pso" and raw["custom"] is True and raw["base"] == "orthosis-2014"

    ids = [x["id"] for x in dclient.get("/api/devices").json()]
    assert {"orthosis-2014", "llr-ro-2018", "studio-pso"} <= set(ids)
    custom = dclient.get("/api/devices/custom").json()
    assert [c["id"] for c in custom] == ["studio-pso"]
    assert custom[0]["knee_escm"]["a2_mm"] == pytest.approx(KNEE_PSO["a2_mm"])

    # the console uses it
    w = dclient.post("/api/workspace", json={"leg": ORTHOSIS_LEG, "device": "studio-pso"})
    assert w.status_code == 200 and w.json()["device"] == "studio-pso"
    traj = {"kind": "line", "start_mm": [420, -400], "end_mm": [480, -440], "duration_s": 6}
    v_custom = dclient.post("/api/validate", json={"leg": ORTHOSIS_LEG, "device": "studio-pso",
                                                   "trajectory": traj, "sample_hz": 20}).json()
    v_preset = dclient.post("/api/validate", json={"leg": ORTHOSIS_LEG, "device": "orthosis-2014",
                                                   "trajectory": traj, "sample_hz": 20}).json()
    assert v_custom["samples"]["hip_deg"] == pytest.approx(v_preset["samples"]["hip_deg"])
    # the hip screw follows the new hip design
    assert v_custom["samples"]["hip_screw_mm"][0] != pytest.approx(v_preset["samples"]["hip_screw_mm"][0])

    r = dclient.delete("/api/devices/studio-pso")
    assert r.status_code == 200 and r.json()["deleted"] == "studio-pso"
    assert not path.exists()
    assert "studio-pso" not in [x["id"] for x in dclient.get("/api/devices").json()]
    assert _detail(dclient.post("/api/workspace", json={"leg": ORTHOSIS_LEG, "device": "studio-pso"}),
                   422)["field"] == "device"


def test_an_existing_id_is_a_409_unless_overwrite(dclient):
    body = {"id": "studio-twice", "knee_escm": KNEE_PSO}
    assert dclient.post("/api/devices", json=body).status_code == 201
    d = _detail(dclient.post("/api/devices", json=body), 409)
    assert d["field"] == "id" and "overwrite" in d["allowed"]
    r = dclient.post("/api/devices", json={**body, "knee_escm": KNEE_UNOPT, "overwrite": True})
    assert r.status_code == 200 and r.json()["created"] is False
    # the unoptimised knee misses the d2 and screw limits: saved, and said so, in English
    # and as codes with their numbers (the same ones, one item per sentence)
    w, items = r.json()["warnings"], r.json()["warning_items"]
    assert any("d2 min" in x for x in w) and any("screw" in x for x in w)
    assert [i["message"] for i in items] == w
    assert {i["code"] for i in items} == {"knee_stroke_short"}
    missed = {i["params"]["limit"]: i["params"]["missed_mm"] for i in items}
    assert "d2_min" in missed and any(k.startswith("screw") for k in missed)
    margins = r.json()["mechanism"]["knee"]["margins_mm"]
    assert all(missed[k] == pytest.approx(-margins[k]) and missed[k] > 0 for k in missed)
    for i in items:
        assert f"{i['params']['missed_mm']:.2f} mm" in i["message"]
        assert (i["params"]["knee_min_deg"], i["params"]["knee_max_deg"]) == (-130, -10)
    dev = [x for x in dclient.get("/api/devices").json() if x["id"] == "studio-twice"][0]
    assert dev["actuators"]["knee"]["a2_mm"] == 80.0
    assert dclient.delete("/api/devices/studio-twice").status_code == 200


@pytest.mark.parametrize("body, field", [
    ({"id": "orthosis-2014"}, "id"),
    ({"id": "llr-ro-2018", "name": "mine"}, "id"),
    ({"id": "../escape"}, "id"),
    ({"id": ".hidden"}, "id"),
    ({"id": "x" * 65}, "id"),
    ({"id": "ok", "base": "no-such-device"}, "base"),
    ({"id": "ok", "base": "llr-ro-2018", "knee_escm": KNEE_PSO}, "base"),
    ({"id": "ok", "hip_escm": {**HIP_PSO, "beta1_deg": 100}}, "hip_escm.beta1_deg"),
    ({"id": "ok", "hip_escm": {"a1_mm": 10, "b1_mm": 10, "r1_mm": 300, "beta1_deg": 180}}, "hip_escm"),
    ({"id": "ok", "hip_escm": {**HIP_PSO, "a1_mm": -1}}, "hip_escm.a1_mm"),
    ({"id": "ok", "hip_escm": {"a1_mm": 150}}, "hip_escm.b1_mm"),
    ({"id": "ok", "knee_escm": {"a2_mm": 10, "b2_mm": 10, "beta2_deg": 170}}, "knee_escm"),
    ({"id": "ok", "knee_escm": {**KNEE_PSO, "thigh_mm": 50}}, "knee_escm.a2_mm"),
    ({"id": "ok", "knee_escm": {**KNEE_PSO, "d2_min_mm": 90, "d2_max_mm": 80}}, "knee_escm.d2_min_mm"),
    ({"id": "ok", "knee_escm": {**KNEE_PSO, "beta2_deg": "66"}}, "knee_escm.beta2_deg"),
    ({"id": "ok", "colour": "red"}, "colour"),
    ({"id": "ok", "overwrite": "yes"}, "overwrite"),
    ({"name": "no id"}, "id"),
])
def test_malformed_input_is_a_422_naming_the_field(dclient, devices_app, body, field):
    d = _detail(dclient.post("/api/devices", json=body), 422)
    assert d["field"] == field, d
    assert not (devices_app[1] / "devices" / "ok.json").exists()


def test_presets_cannot_be_deleted_and_unknown_ids_are_404(dclient):
    d = _detail(dclient.delete("/api/devices/orthosis-2014"), 422)
    assert d["field"] == "device_id" and "preset" in d["msg"]
    assert dclient.delete("/api/devices/never-made").status_code == 404
    assert dclient.delete("/api/devices/..").status_code in (404, 422)
    assert "orthosis-2014" in [x["id"] for x in dclient.get("/api/devices").json()]


def test_a_device_patient_records_use_is_kept_unless_forced(dclient):
    assert dclient.post("/api/devices", json={"id": "studio-used", "hip_escm": HIP_PSO}).status_code == 201
    p = dclient.post("/api/patients", json={"code": "STUDIO-1", "leg": ORTHOSIS_LEG,
                                            "device": "studio-used"})
    assert p.status_code == 201, p.text
    d = _detail(dclient.delete("/api/devices/studio-used"), 409)
    assert "STUDIO-1" in d["msg"] and "force" in d["allowed"]
    # the refusal carries what a page needs to say it in its own language
    assert d["reason"] == "in_use" and d["params"] == {
        "what": "device", "id": "studio-used", "patients": 1, "codes": ["STUDIO-1"]}
    r = dclient.delete("/api/devices/studio-used?force=true")
    assert r.status_code == 200 and r.json()["patients_using"] == ["STUDIO-1"]
    # what the page says before a forced delete: the records keep naming the device, and
    # their exercises are refused until another device is chosen
    pid = p.json()["id"]
    assert dclient.get(f"/api/patients/{pid}").json()["device"] == "studio-used"
    traj = {"kind": "line", "start_mm": [300, -500], "end_mm": [350, -500], "duration_s": 10}
    r = dclient.post(f"/api/patients/{pid}/plans", json={"name": "x", "trajectory": traj})
    assert r.status_code == 422 and "studio-used" in r.text, r.text
    dclient.delete(f"/api/patients/{pid}")


def test_two_apps_in_one_process_each_see_their_own_devices(tmp_path):
    """The device folder is per app (a context variable set for each request), not a
    process-wide environment variable: a device saved in one app does not exist in the
    other, before or after, and the environment is left alone."""
    from fastapi.testclient import TestClient

    from app.main import create_app
    from app.settings import Settings

    env_before = os.environ.get(ENV)
    apps = [create_app(Settings(data_dir=tmp_path / name, devices_dir=tmp_path / name / "dev",
                                enable_viewer=False)) for name in ("a", "b")]
    assert os.environ.get(ENV) == env_before
    with TestClient(apps[0]) as a, TestClient(apps[1]) as b:
        assert a.post("/api/devices", json={"id": "only-in-a"}).status_code == 201
        assert b.post("/api/devices", json={"id": "only-in-b"}).status_code == 201
        for c, mine, theirs in ((a, "only-in-a", "only-in-b"), (b, "only-in-b", "only-in-a")):
            ids = [d["id"] for d in c.get("/api/devices").json()]
            assert mine in ids and theirs not in ids
            assert [d["id"] for d in c.get("/api/devices/custom").json()] == [mine]
            body = {"leg": ORTHOSIS_LEG}
            assert c.post("/api/workspace", json={**body, "device": mine}).status_code == 200
            r = c.post("/api/workspace", json={**body, "device": theirs})
            assert r.status_code == 422 and r.json()["detail"][0]["field"] == "device"
        assert b.delete("/api/devices/only-in-a").status_code == 404
        assert a.delete("/api/devices/only-in-a").status_code == 200
    assert os.environ.get(ENV) == env_before


def test_the_player_thread_resolves_devices_in_the_context_that_started_it(tmp_path):
    """Frames are drawn in the playback thread: it sees the device folder of the request
    that called play() (the scene looks devices up by id)."""
    import threading

    from app.viewer.player import Player
    from robot.devices import get_device, reload_devices, use_devices_dir
    from tests.app.test_viewer import _line

    folder = tmp_path / "dev"
    folder.mkdir()
    raw = json.loads((Path(__file__).resolve().parents[2] / "robot" / "data" / "devices"
                      / "orthosis-2014.json").read_text(encoding="utf-8"))
    raw["id"] = "thread-device"
    (folder / "thread-device.json").write_text(json.dumps(raw), encoding="utf-8")
    seen: list[str] = []
    got = threading.Event()

    def on_frame(frame):
        try:
            seen.append(get_device("thread-device").id)
        except Exception as e:  # the failure this test is about
            seen.append(type(e).__name__)
        got.set()

    player = Player(on_frame)
    try:
        reload_devices()
        with use_devices_dir(folder):
            player.play(_line())
        assert got.wait(10)
        player.stop()
    finally:
        player.close()
        reload_devices()
    assert seen and seen[0] == "thread-device", seen


# --------------------------------------------------------------------------------------
# the pages in a browser
# --------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def pages_server(live_server):
    """The real console (``python -m app serve``) with the studio's pages."""
    return live_server


@pytest.fixture()
def open_page(browser, pages_server):
    opened = []

    def go(path: str, *, without_3d: bool = False):
        ctx = browser.new_context(viewport={"width": 1500, "height": 1000})
        pg = ctx.new_page()
        if without_3d:  # software WebGL in the same renderer slows the page's own drawing
            pg.route("**/ankle-viewer/**", lambda route: route.fulfill(status=503, body="off"))
        errors: list[str] = []
        pg.on("pageerror", lambda e: errors.append(str(e)))
        # refusals (409, 422) are part of the tests; the browser logs each as a failed load
        pg.on("console", lambda m: errors.append(m.text)
              if m.type == "error" and not m.text.startswith("Failed to load resource") else None)
        pg.goto(pages_server + path)
        opened.append((ctx, errors))
        return pg, errors

    yield go
    for ctx, errors in opened:
        ctx.close()
        assert not errors, errors


@pytest.mark.browser
@pytest.mark.xdist_group("browser")
def test_the_mechanism_studio_plots_optimises_and_saves_a_device(open_page, pages_server, artifacts):
    pg, _ = open_page("/static/mechanism.html")
    pg.wait_for_function("window.__mech && window.__mech.ready && window.__mech.state.refreshes >= 1",
                         timeout=20_000)
    # the published figures, for the orthosis-2014 design (seed 000 Fig. 3 and 5)
    assert pg.inner_text("#hip-torque-min").startswith("163.55")
    assert "57.73" in pg.inner_text("#hip-summary")  # the unoptimised minimum
    d2 = pg.inner_text("#knee-d2-range")
    assert "26.08" in d2 and "79.56" in d2
    assert "-73.7" in pg.inner_text("#knee-summary") and "193.45" in pg.inner_text("#knee-summary")
    assert pg.locator("#mech-plots .uplot").count() == 4
    assert pg.locator("#range-hip-a1_mm").inner_text().startswith("PSO range 150–200")

    # editing a field redraws (the unoptimised design stays overlaid)
    pg.fill("#hip-a1_mm", "200")
    pg.fill("#hip-b1_mm", "200")
    pg.wait_for_function("document.getElementById('hip-torque-min')?.textContent.startsWith('57.7')")

    # more work than one request may run: said at the field, nothing is sent
    pg.fill("#pso-particles", "200")
    pg.fill("#pso-iterations", "5000")
    pg.click("#opt-hip")
    assert "at most 1250 iterations with 200 particles" in pg.inner_text("#err-opt")
    assert pg.is_hidden("#opt-progress") or pg.get_attribute("#opt-progress", "aria-busy") is None
    # a long PSO run (the most allowed) shows its progress, then the convergence and margins
    pg.fill("#pso-iterations", "1250")
    state = pg.evaluate("""() => { document.getElementById('opt-hip').click();
        const b = document.getElementById('opt-progress');
        return [b.hidden, b.getAttribute('aria-busy'), document.getElementById('opt-hip').disabled,
                document.getElementById('opt-progress-text').textContent]; }""")
    assert state[0] is False and state[1] == "true" and state[2] is True
    assert "200 particles × 1250 iterations" in state[3]
    pg.wait_for_function("document.getElementById('opt-bar').value > 0.02", timeout=60_000)
    pg.wait_for_selector("#opt-verdict", timeout=90_000)
    assert pg.get_attribute("#opt-progress", "aria-busy") is None
    assert pg.evaluate("document.getElementById('opt-bar').value") == 1.0
    assert "feasible" in pg.inner_text("#opt-verdict")
    assert float(pg.inner_text("#opt-objective").split()[0]) >= 163.55
    assert pg.locator("#conv-plot .uplot").count() == 1
    assert pg.locator("#opt-margins tr.ok").count() >= 1
    assert float(pg.input_value("#hip-beta1_deg")) != 150  # the design went into the form
    pg.wait_for_function(
        "!(document.getElementById('hip-torque-min')?.textContent ?? '57.7').startsWith('57.7')")

    pg.fill("#pso-particles", "20")
    pg.fill("#pso-iterations", "1000")
    pg.click("#opt-knee")
    pg.wait_for_function("document.getElementById('opt-verdict').textContent.includes('knee')",
                         timeout=90_000)
    assert float(pg.inner_text("#opt-objective").split()[0]) <= 53.48

    # save both designs as a custom device
    pg.fill("#save-id", "studio-browser")
    pg.fill("#save-name", "PSO designs from the studio")
    pg.click("#save-device")
    pg.wait_for_selector("#saved-id")
    assert pg.inner_text("#saved-id") == "studio-browser"
    pg.wait_for_selector('#custom-list li[data-id="studio-browser"]')
    devices = pg.request.get(pages_server + "/api/devices").json()
    dev = [d for d in devices if d["id"] == "studio-browser"][0]
    assert dev["actuators"]["hip"]["beta1_deg"] == pytest.approx(float(pg.input_value("#hip-beta1_deg")),
                                                                 abs=1e-3)
    w = pg.request.post(pages_server + "/api/workspace",
                        data={"leg": ORTHOSIS_LEG, "device": "studio-browser"})
    assert w.status == 200
    # the same id again: refused until "replace" is ticked
    pg.click("#save-device")
    pg.wait_for_function("document.getElementById('err-save').textContent.includes('exists')")
    pg.screenshot(path=str(artifacts / "mechanism.png"), full_page=True)
    pg.check("#save-overwrite")
    pg.click("#save-device")
    pg.wait_for_function("document.getElementById('err-save').textContent === '' && "
                         "!!document.getElementById('saved-id')")
    pg.on("dialog", lambda d: d.accept())
    pg.click('#custom-list li[data-id="studio-browser"] button.danger')
    pg.wait_for_selector('#custom-list li[data-id="studio-browser"]', state="detached")
    assert "studio-browser" not in [d["id"] for d in pg.request.get(pages_server + "/api/devices").json()]


@pytest.mark.browser
@pytest.mark.xdist_group("browser")
def test_the_studio_says_a_saved_devices_warnings_and_a_refused_delete_in_chinese(
        open_page, pages_server, artifacts):
    """The unoptimised knee misses its d2 and screw limits: saved, and said from the
    catalogue with the server's numbers; deleting a device a patient record uses asks first,
    saying which records and what happens, in the page's language."""
    pg, _ = open_page("/static/mechanism.html?lang=zh")
    pg.wait_for_function("window.__mech && window.__mech.ready && window.__mech.state.refreshes >= 1",
                         timeout=20_000)
    for k, v in KNEE_UNOPT.items():
        pg.fill(f"#knee-{k}", str(v))
    pg.fill("#save-id", "studio-zh")
    pg.check("#save-overwrite")
    with pg.expect_response(lambda r: r.url.endswith("/api/devices") and r.request.method == "POST") as got:
        pg.click("#save-device")
    items = got.value.json()["warning_items"]
    pg.wait_for_selector("#saved-id")
    said = pg.inner_text("#save-result")
    assert len(items) >= 2 and said.count("⚠") == len(items), said
    for i in items:  # each warning with its own number, in Chinese, no English sentence left
        assert f"{i['params']['missed_mm']:.2f} mm" in said
    assert "丝杠行程检查" in said and "d2 最小值" in said and "missed" not in said, said
    p = pg.request.post(pages_server + "/api/patients",
                        data={"code": "STUDIO-ZH", "leg": ORTHOSIS_LEG, "device": "studio-zh"})
    assert p.status == 201, p.text()
    try:
        pg.click('#custom-list li[data-id="studio-zh"] button.danger')
        pg.wait_for_selector("#rc-dialog[open]")
        text = pg.inner_text("#rc-dialog-text")
        assert "设备 studio-zh 正被 1 份患者记录使用：STUDIO-ZH" in text and "仍指向该设备" in text, text
        pg.screenshot(path=str(artifacts / "mechanism-delete-in-use-zh.png"))
        pg.click("#rc-dialog-cancel")
        assert "studio-zh" in [d["id"] for d in pg.request.get(pages_server + "/api/devices").json()]
        pg.click('#custom-list li[data-id="studio-zh"] button.danger')
        pg.wait_for_selector("#rc-dialog[open]")
        pg.click("#rc-dialog-ok")
        pg.wait_for_selector('#custom-list li[data-id="studio-zh"]', state="detached")
    finally:
        pg.request.delete(pages_server + f"/api/patients/{p.json()['id']}")
        pg.request.delete(pages_server + "/api/devices/studio-zh?force=true")


@pytest.mark.browser
@pytest.mark.xdist_group("browser")
def test_the_ankle_trainer_maps_k_validates_and_animates(open_page, artifacts):
    pg, _ = open_page("/static/ankle.html", without_3d=True)
    pg.wait_for_function("window.__ankle && window.__ankle.state.validations >= 1", timeout=30_000)
    assert pg.inner_text("#verdict").startswith("✓ Valid")
    assert float(pg.inner_text("#kbar")) == pytest.approx(0.7295, abs=5e-4)  # vs Table 2's 0.7283
    assert "0.7283" in pg.inner_text("#mean-index")
    # the map is a picture: coloured pixels inside the plot, a colour bar at the side
    colours = pg.evaluate("""() => { const c = document.getElementById('kmap'), x = c.getContext('2d');
        const r = window.devicePixelRatio || 1, w = c.width / r, h = c.height / r;
        const at = (px, py) => Array.from(x.getImageData(Math.round(px * r), Math.round(py * r), 1, 1).data);
        return { centre: at(56 + (w - 148) * 0.3, 14 + (h - 60) * 0.5), top: at(56 + (w - 148) * 0.3, 20),
                 bar: at(w - 92 + 30, 14 + (h - 60) * 0.1) }; }""")
    for px in colours.values():
        assert px[3] >= 250 and not (px[0] > 240 and px[1] > 240 and px[2] > 240), colours
    assert colours["centre"] != colours["top"]  # k varies with psi
    assert pg.locator("#view-side polygon.plate").count() == 1
    assert pg.locator("#view-front line.limb").count() == 8
    assert pg.locator("#ankle-plots .uplot").count() == 4  # k, angles, joints, the lift r(t)
    for name in ("rom", "ik", "k_min"):
        assert pg.get_attribute(f"#check-{name}", "class") == "ok"

    # the animation plays
    # (a long period: it also plays in the 3D view, and software WebGL there slows this
    # page down, so a short exercise could end before the pause)
    n = pg.evaluate("window.__ankle.state.validations")
    pg.fill("#el-period", "40")
    pg.wait_for_function(f"window.__ankle.state.validations > {n}")
    samples = pg.evaluate("window.__ankle.state.result.samples.t_s.length")
    pg.click("#play")
    pg.wait_for_function("window.__ankle.state.frame > 20", timeout=60_000)
    pg.click("#play")  # pause: the platform slows down to rest, the projections with it
    pg.wait_for_function("window.__ankle.state.run && window.__ankle.state.run.state === 'paused'",
                         timeout=60_000)
    frame = pg.evaluate("window.__ankle.state.frame")
    assert 0 < frame < samples - 1 and pg.input_value("#seek") == str(frame)
    pg.fill("#el-period", "4")

    # too fast: a 1 s period needs 94 deg/s of theta, above the 60 deg/s default
    n = pg.evaluate("window.__ankle.state.validations")
    pg.fill("#el-period", "1")
    pg.wait_for_function(f"window.__ankle.state.validations > {n} && "
                         "document.getElementById('verdict').textContent.includes('Not valid')")
    assert pg.get_attribute("#check-speed", "class") == "bad"
    assert pg.get_attribute("#check-rom", "class") == "ok"
    assert "moves the plate too fast" in pg.inner_text("#violations")
    n = pg.evaluate("window.__ankle.state.validations")
    pg.fill("#max_speed_dps", "200")
    pg.fill("#max_accel_dps2", "2000")
    pg.wait_for_function(f"window.__ankle.state.validations > {n} && "
                         "document.getElementById('verdict').textContent.startsWith('✓ Valid')")
    # an invalid input drops the verdict (it was of the last valid inputs)
    n = pg.evaluate("window.__ankle.state.validations")
    pg.fill("#rom-theta_min_deg", "50")
    pg.wait_for_function("document.getElementById('err-rom-theta_min_deg').textContent !== ''")
    assert pg.inner_text("#verdict").strip() == ""
    pg.fill("#rom-theta_min_deg", "-40")
    pg.fill("#max_speed_dps", "60")
    pg.fill("#max_accel_dps2", "300")
    pg.fill("#el-period", "4")

    # beyond the ROM (waiting for that verdict: the fills above may still be validating, and
    # one of them -- period 1 s at 60 deg/s -- is "Not valid" too, for its speed)
    n = pg.evaluate("window.__ankle.state.validations")
    pg.fill("#el-at", "45")
    pg.wait_for_function(f"window.__ankle.state.validations > {n} && "
                         "document.getElementById('verdict').textContent.includes('Not valid') && "
                         "document.getElementById('check-rom').className === 'bad'")
    assert pg.get_attribute("#check-rom", "class") == "bad"
    assert "leaves the patient's ROM" in pg.inner_text("#violations")

    # a wider ROM and a line through an unreachable pose and low k
    for f, v in {"rom-theta_min_deg": -60, "rom-theta_max_deg": 80, "rom-psi_min_deg": -40,
                 "rom-psi_max_deg": 45}.items():
        pg.fill(f"#{f}", str(v))
    pg.check('input[name="kind"][value="line"]')
    for f, v in {"ln-st": -50, "ln-sp": -10, "ln-et": 75, "ln-ep": 40}.items():
        pg.fill(f"#{f}", str(v))
    pg.fill("#k_min", "0.55")
    pg.wait_for_function("document.getElementById('violations').textContent.includes('unreachable')",
                         timeout=60_000)
    assert pg.get_attribute("#check-ik", "class") == "bad"
    assert pg.get_attribute("#check-k_min", "class") == "bad"
    assert pg.get_attribute("#check-rom", "class") == "ok"
    assert "the four limbs cannot assemble at the lift r" in pg.inner_text("#violations")
    # the map widened to the ROM
    assert pg.get_attribute("#map-sub", "data-source") == "/api/ankle/trainer-map"
    assert "widened to the ROM" in pg.inner_text("#map-sub")
    pg.click("#violations li.k_min button")
    assert "transmission index k" in pg.inner_text("#pose") and "below 0.55" in pg.inner_text("#pose")
    pg.wait_for_timeout(300)
    pg.screenshot(path=str(artifacts / "ankle.png"), full_page=True)

    # drawing on the map
    pg.fill("#rom-theta_min_deg", "-40")
    pg.fill("#rom-theta_max_deg", "40")
    pg.fill("#rom-psi_min_deg", "-20")
    pg.fill("#rom-psi_max_deg", "20")
    pg.check('input[name="kind"][value="freeform"]')
    pg.wait_for_function("window.__ankle.state.box.theta[1] === 40 && window.__ankle.state.box.psi[1] === 20"
                         " && window.__ankle.state.map.source === '/api/ankle/map'")
    # the map in the middle of the view (the sticky run bar covers the top of the view)
    pg.evaluate("document.getElementById('kmap').scrollIntoView({block: 'center'})")
    box = pg.locator("#kmap").bounding_box()
    w, h = box["width"], box["height"]
    for fx, fy in ((0.3, 0.4), (0.6, 0.35), (0.55, 0.65)):
        pg.mouse.click(box["x"] + 56 + (w - 148) * fx, box["y"] + 14 + (h - 60) * fy)
    assert pg.inner_text("#ff-count") == "3 waypoints"
    pg.wait_for_function("document.getElementById('verdict').textContent.startsWith('✓ Valid')",
                         timeout=60_000)
    assert pg.evaluate("window.__ankle.state.result.trajectory.kind") == "freeform"
    pg.screenshot(path=str(artifacts / "ankle-drawn.png"), full_page=True)


@pytest.mark.browser
@pytest.mark.xdist_group("browser")
def test_the_ankle_trainer_plays_the_platform_in_3d(open_page, pages_server, artifacts):
    """Play on a valid exercise streams the platform to the embedded 3D view
    (/ankle-viewer/, its own viser scene); an invalid exercise is not played in 3D."""
    import httpx

    from tests.conftest import filled_fraction

    pg, _ = open_page("/static/ankle.html")
    pg.wait_for_function("window.__ankle && window.__ankle.state.validations >= 1", timeout=30_000)
    n = pg.evaluate("window.__ankle.state.validations")
    pg.fill("#el-period", "200")  # long enough to still be playing while we look (and pause)
    pg.wait_for_function(f"window.__ankle.state.validations > {n}", timeout=60_000)
    assert pg.inner_text("#verdict").startswith("✓ Valid")
    pg.wait_for_function("document.getElementById('ankle-viewer').src.endsWith('/ankle-viewer/')",
                         timeout=30_000)

    def state() -> dict:
        return httpx.get(pages_server + "/api/ankle/playback", timeout=30).json()

    def leg_state() -> tuple:
        st = httpx.get(pages_server + "/api/playback", timeout=30).json()
        return st["state"], st["duration_s"]

    leg_before = leg_state()  # the server is shared: other tests may have played a leg plan
    pg.click("#play")
    deadline = time.monotonic() + 30
    while state()["state"] != "playing" and time.monotonic() < deadline:
        time.sleep(0.1)
    st = state()
    assert st["state"] == "playing" and st["viewer"] is True and st["duration_s"] > 200
    if leg_before[0] != "playing":  # the leg's player is another player: untouched
        assert leg_state() == leg_before

    # a viewer client (as the iframe loads it) gets the pose stream through /ankle-viewer
    viewer = pg.context.new_page()
    got = {"n": 0, "urls": set()}

    def on_ws(ws):
        got["urls"].add(ws.url)
        ws.on("framereceived", lambda _: got.__setitem__("n", got["n"] + 1))

    viewer.on("websocket", on_ws)
    # viser's page for the scene the play started (its server starts on first use): a page
    # that opened no websocket within 30 s is loaded again, at most three times (a loaded CI
    # machine once gave a page that never connected)
    for _ in range(3):
        r = viewer.goto(pages_server + "/ankle-viewer/")
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and got["n"] < 40:
            viewer.wait_for_timeout(250)
        if got["urls"]:
            break
        print(f"\nankle viewer page answered {r.status if r else None} and opened no websocket: again")
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and got["n"] < 40:
        viewer.wait_for_timeout(250)
    print(f"\nankle viewer websocket frames: {got['n']} ({sorted(got['urls'])})")
    assert any(u.rstrip("/").endswith("/ankle-viewer") for u in got["urls"]) and got["n"] >= 40
    viewer.close()

    # the embedded view draws the machine
    frame = pg.locator("#ankle-viewer")
    frame.scroll_into_view_if_needed()
    deadline = time.monotonic() + 90
    filled = 0.0
    while True:
        pg.wait_for_timeout(1500)
        box = frame.bounding_box()
        shot = pg.screenshot(timeout=120_000)
        b = (int(box["x"] + box["width"] * 0.2), int(box["y"] + box["height"] * 0.15),
             int(box["x"] + box["width"] * 0.7), int(box["y"] + box["height"] * 0.85))
        filled = filled_fraction(shot, b)
        if filled > 0.05 or time.monotonic() > deadline:
            break
    pg.screenshot(path=str(artifacts / "ankle-3d.png"), timeout=120_000)
    print(f"ankle 3D view: {filled:.0%} of its middle drawn")
    assert filled > 0.05, "the ankle 3D view stayed (nearly) blank"

    pg.click("#play")  # pause: the 3D view pauses too
    deadline = time.monotonic() + 15
    while state()["state"] != "paused" and time.monotonic() < deadline:
        time.sleep(0.1)
    assert state()["state"] == "paused"

    # an invalid exercise: the new validation stops the 3D playback and Play does not start it
    n = pg.evaluate("window.__ankle.state.validations")
    pg.fill("#el-at", "45")
    pg.wait_for_function(f"window.__ankle.state.validations > {n} && "
                         "document.getElementById('verdict').textContent.includes('Not valid')")
    deadline = time.monotonic() + 15
    while state()["state"] != "idle" and time.monotonic() < deadline:
        time.sleep(0.1)
    pg.click("#play")
    pg.wait_for_function("window.__ankle.state.frame > 5", timeout=60_000)
    pg.click("#play")
    assert state()["state"] == "idle"
    assert "warn" in (pg.get_attribute("#play-note", "class") or "")


@pytest.mark.browser
@pytest.mark.xdist_group("browser")
def test_the_ankle_page_shows_the_r_reading_and_fig_7s_six_curves(open_page, artifacts):
    pg, _ = open_page("/static/ankle.html", without_3d=True)
    pg.wait_for_function("document.querySelectorAll('#fig7-plots .uplot').length === 6",
                         timeout=60_000)
    assert float(pg.inner_text("#kbar")) == pytest.approx(0.7295, abs=5e-4)
    assert "middle of the lift range" in pg.inner_text("#mean-index")
    heads = {i: pg.inner_text(f"#fig7-{i} h3") for i in range(1, 7)}
    assert "falls" in heads[4] and "holds" in heads[4]
    assert pg.get_attribute("#fig7-4 h3", "class") == "ok"
    assert "little effect" in heads[2] and "little effect" in heads[6]
    assert "not" in pg.inner_text("#fig7-note") or "holds for" in pg.inner_text("#fig7-note")
    # the readings: averaged over the lift range, then at a chosen lift
    pg.select_option("#r-reading", "average")
    pg.wait_for_function("document.getElementById('mean-index').textContent.includes('averaged')",
                         timeout=60_000)
    assert float(pg.inner_text("#kbar")) == pytest.approx(0.7137, abs=5e-4)
    pg.fill("#lift-r", "4")
    pg.select_option("#r-reading", "fixed")
    pg.wait_for_function("document.getElementById('mean-index').textContent.includes('r = 4.000')",
                         timeout=60_000)
    assert float(pg.inner_text("#kbar")) == pytest.approx(0.7359, abs=5e-4)
    for w, h in ((1440, 900), (1024, 768), (390, 844)):
        pg.set_viewport_size({"width": w, "height": h})
        pg.wait_for_timeout(400)
        pg.screenshot(path=str(artifacts / f"ankle-fig7-{w}.png"), full_page=True)
