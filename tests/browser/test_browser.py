"""The therapist page in a real browser (Debian's chromium driven by Playwright)."""

from __future__ import annotations

import time

import pytest

pytestmark = [pytest.mark.browser, pytest.mark.xdist_group("browser")]


@pytest.fixture()
def page(browser, live_server, request):
    """The console at 1500x1000.  Its 3D view is switched off (GET /viewer/ answers 503, so
    the page shows its "no 3D view" note) unless the test is marked ``viewer3d``: at this
    width the view stands beside the workspace, and with viser loading and rendering in
    SwiftShader in every test, 14 tests of this file took 125 s here instead of 29 s."""
    ctx = browser.new_context(viewport={"width": 1500, "height": 1000}, accept_downloads=True)
    pg = ctx.new_page()
    errors: list[str] = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    if request.node.get_closest_marker("viewer3d") is None:
        pg.route("**/viewer/**", lambda route: route.fulfill(status=503, body="off"))
    pg.goto(live_server + "/")
    pg.wait_for_selector("#arc-S1", timeout=60_000)
    yield pg
    ctx.close()
    halt_all(live_server)  # the next test starts with nothing moving (a stop decelerates first)
    assert not errors, errors


def halt_all(base: str) -> None:
    import httpx

    for path in ("/api/playback", "/api/ankle/playback"):
        httpx.post(base + path + "/stop", timeout=30)
        deadline = time.monotonic() + 60
        while httpx.get(base + path, timeout=30).json()["state"] not in ("idle", "finished"):
            assert time.monotonic() < deadline, f"{path} did not come to rest"
            time.sleep(0.1)


def set_field(pg, field: str, value) -> None:
    pg.fill(f"#{field}", str(value))


def test_the_page_opens_on_a_demonstration_patient_with_its_workspace(page, artifacts):
    for name in ("S1", "S2", "S3", "S4"):
        assert page.locator(f"#arc-{name}").count() == 1
    assert page.locator("#corner-K").count() == 1
    assert page.locator("#largest-circle").count() == 1
    assert "Workspace" in page.inner_text("#status")
    page.screenshot(path=str(artifacts / "page-demo.png"), full_page=True)


def _open_console(browser, base: str, fail_first: str | None = None, hold_app_js: bool = False):
    """Open the console in a new context.  ``fail_first``: that path's first POST is
    answered 503.  ``hold_app_js``: /static/js/console/main.js is answered only once the first
    workspace's three POSTs have left (or after 20 s).  Returns the POSTs sent (in order)
    once the first workspace is drawn, the POSTs sent while main.js was held, the failed
    request, the largest circle's radius drawn, and the page's errors."""
    ctx = browser.new_context(viewport={"width": 1500, "height": 1000})
    pg = ctx.new_page()
    errors: list[str] = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    sent: list[str] = []
    pg.on("request", lambda r: r.method == "POST" and sent.append(r.url.split("/api/", 1)[-1]))
    failed: list[str] = []
    if fail_first:
        def fail(r):
            if r.request.method == "POST" and not failed:
                failed.append(r.request.url)
                return r.fulfill(status=503, body="{}", content_type="application/json")
            return r.continue_()
        pg.route("**/api/" + fail_first, fail)
    held: list = []
    if hold_app_js:
        pg.route("**/static/js/console/main.js", lambda r: held.append(r))
    try:
        pg.goto(base + "/", wait_until="commit")
        before_app = None
        if hold_app_js:
            deadline = time.monotonic() + 20
            three = {"workspace", "plans/circles", "plans/lines"}
            while time.monotonic() < deadline and not (held and three <= set(sent)):
                pg.wait_for_timeout(50)
            before_app = list(sent)
            assert held, "main.js was never asked for"
            held[0].continue_()
        pg.wait_for_function("() => window.__rc && window.__rc.redraws > 0", timeout=60_000)
        radius = pg.evaluate("window.__rc.state.circles.largest.radius_mm")
        return list(sent), before_app, failed, radius, errors
    finally:
        ctx.close()


def test_the_first_workspace_is_asked_for_once_before_the_page_s_scripts_run(browser, live_server):
    """static/js/console/start.js sends the first workspace's three POSTs before the page's
    own scripts have run (here main.js is held back until they have left); the first
    refresh takes those answers (no second request), and the circles it draws are the ones
    the server plans for the demonstration leg inside the page's comfort margin (5 deg)."""
    import httpx
    sent, before_app, _, radius, errors = _open_console(browser, live_server, hold_app_js=True)
    assert not errors, errors
    assert sorted(before_app) == ["plans/circles", "plans/lines", "workspace"], before_app
    first = [x for x in sent if x in ("workspace", "plans/circles", "plans/lines")]
    assert first.count("workspace") == 1 and first.count("plans/circles") == 1, sent
    from app.pages import COMFORT_MARGIN_DEG, DEMO_LEG

    m = COMFORT_MARGIN_DEG
    leg = {k: v for k, v in DEMO_LEG.items() if k != "device"}
    leg.update(hip_min_deg=leg["hip_min_deg"] + m, hip_max_deg=leg["hip_max_deg"] - m,
               knee_min_deg=leg["knee_min_deg"] + m, knee_max_deg=leg["knee_max_deg"] - m)
    want = httpx.post(live_server + "/api/plans/circles", json={"leg": leg, "device": DEMO_LEG["device"]},
                      timeout=60).json()["largest"]["radius_mm"]
    assert radius == want


def test_the_form_opens_on_the_python_demo_leg_and_comfort_defaults(page):
    """The leg, device and comfort headroom the console opens with are app/pages.py's (the
    page reads them from the block the server writes into index.html)."""
    from app.pages import COMFORT_MARGIN_DEG, COMFORT_PCT, DEMO_LEG

    got = page.evaluate("""() => Object.fromEntries(["device", "thigh_mm", "shank_mm", "hip_min_deg",
      "hip_max_deg", "knee_min_deg", "knee_max_deg", "ankle_min_deg", "ankle_max_deg", "body_mass_kg",
      "side", "posture", "lim-margin_deg", "comfort-pct"]
      .map((id) => [id, document.getElementById(id).value]))""")
    want = {k: str(v) for k, v in DEMO_LEG.items()}
    want.update({"lim-margin_deg": str(COMFORT_MARGIN_DEG), "comfort-pct": str(COMFORT_PCT)})
    assert got == want


def test_a_failed_early_request_is_asked_again_and_the_workspace_is_drawn(browser, live_server):
    """The early POST of the circles answered 503: the first refresh asks again through
    the page's own api() and draws the workspace with its circles."""
    sent, _, failed, radius, errors = _open_console(browser, live_server, fail_first="plans/circles")
    assert not errors, errors
    assert len(failed) == 1
    assert sent.count("plans/circles") >= 2, sent
    assert radius > 0


def test_entering_a_leg_redraws_the_workspace_and_flags_bad_values_inline(page):
    page.select_option("#device", "orthosis-2014")
    for f, v in {"thigh_mm": 350, "shank_mm": 380, "hip_min_deg": 0, "hip_max_deg": 70,
                 "knee_min_deg": -130, "knee_max_deg": -10, "ankle_min_deg": -30,
                 "ankle_max_deg": 30}.items():
        set_field(page, f, v)
    page.wait_for_function("window.__rc.state.leg && window.__rc.state.leg.thigh_mm === 350")
    outline = page.get_attribute("#ws-outline", "points")
    assert outline and len(outline.split()) > 50
    set_field(page, "thigh_mm", 500)  # outside 305..395
    err = page.inner_text("#err-thigh_mm")
    assert "305" in err and "395" in err
    assert page.get_attribute("#thigh_mm", "aria-invalid") == "true"
    set_field(page, "thigh_mm", 360)
    page.wait_for_function("document.getElementById('err-thigh_mm').textContent === ''")


def test_the_redraw_after_a_change_is_timed_in_the_browser(page):
    times = []
    for v in (330, 331, 332, 333, 334, 335):
        page.evaluate("window.__rc.lastRedrawMs = null")
        set_field(page, "shank_mm", v)
        page.wait_for_function("window.__rc.lastRedrawMs !== null")
        times.append(page.evaluate("window.__rc.lastRedrawMs"))
    print(f"\nredraw after a leg change (ms): {[round(t, 1) for t in times]}")
    assert all(t > 0 for t in times)


def test_largest_circle_then_validate_shows_a_green_checklist(page, artifacts):
    page.click("#mode-circle")
    page.click("#use-largest")
    page.fill("#time-value", "20")
    page.click("#validate")
    page.wait_for_selector("#checklist li[data-check='joint_torque']")
    names = page.eval_on_selector_all("#checklist li", "els => els.map(e => e.dataset.check)")
    assert {"workspace", "joint_speed", "joint_acceleration", "actuator_stroke", "joint_torque"} <= set(names)
    assert "Safe to run" in page.inner_text("#verdict")
    assert page.locator(".plot").count() >= 3
    page.screenshot(path=str(artifacts / "page-validated.png"), full_page=True)


def test_a_free_curve_of_five_clicks_and_a_double_click_is_smoothed_and_validated(page, artifacts):
    page.click("#mode-draw")
    box = page.locator("#ws").bounding_box()
    # five points inside the demo workspace (mm), mapped to the screen through the SVG
    pts_mm = [(500, 0), (560, 80), (640, 60), (660, -40), (560, -80)]

    def on_screen(pt):  # mapped again before each click: the view grows to hold the drawing
        return page.evaluate("""([x, y]) => {
            const svg = document.getElementById('ws');
            const p = svg.createSVGPoint(); p.x = x; p.y = -y;
            const q = p.matrixTransform(svg.getScreenCTM()); return [q.x, q.y];
        }""", list(pt))

    assert box is not None
    for i, pt in enumerate(pts_mm):
        page.mouse.click(*on_screen(pt))
        page.wait_for_function(f"window.__rc.state.draw.points.length === {i + 1}")
        page.wait_for_timeout(400)  # not a double-click
    page.mouse.dblclick(*on_screen(pts_mm[-1]))
    page.wait_for_function("window.__rc.state.draw.finished === true")
    page.wait_for_function("window.__rc.state.draw.smooth && window.__rc.state.draw.smooth.length > 10")
    assert len(page.evaluate("window.__rc.state.draw.points")) == 5
    page.fill("#time-value", "20")
    page.click("#validate")
    page.wait_for_selector("#checklist li[data-check='workspace']")
    assert page.locator("#traj-path").count() == 1
    page.screenshot(path=str(artifacts / "page-drawn.png"), full_page=True)


def test_a_too_fast_circle_fails_names_the_check_and_draws_red_stretches(page):
    page.click("#mode-circle")
    page.click("#use-largest")
    page.fill("#time-value", "1")
    page.click("#validate")
    page.wait_for_selector("#checklist li.bad")
    assert "Not safe" in page.inner_text("#verdict")
    failed = page.eval_on_selector_all("#checklist li.bad", "els => els.map(e => e.dataset.check)")
    assert "joint_speed" in failed
    assert page.locator(".traj-bad").count() >= 1
    assert "✗" in page.inner_text("#checklist li.bad")


def test_fastest_safe_fills_in_a_period_that_validates(page):
    page.click("#mode-circle")
    page.click("#use-largest")
    page.fill("#time-value", "1")
    page.click("#fastest")
    page.wait_for_function("document.getElementById('verdict').textContent.includes('Safe to run')",
                           timeout=30_000)
    assert float(page.input_value("#time-value")) > 1


def test_export_gives_csv_and_json_of_the_validated_trajectory(page, tmp_path):
    page.click("#use-largest")
    page.fill("#time-value", "20")
    page.click("#validate")
    page.wait_for_selector("#checklist li")
    with page.expect_download() as d:
        page.click("#export-csv")
    path = tmp_path / "t.csv"
    d.value.save_as(path)
    text = path.read_text().splitlines()
    head = [ln for ln in text if ln.startswith("# ")]  # the header: patient, device, leg, limits, verdict
    assert [ln.split(":")[0] for ln in head[:5]] == [
        "# patient_code", "# device", "# leg", "# limits", "# trajectory"]
    lines = text[len(head):]
    assert lines[0].startswith("t_s,x_mm,y_mm,hip_deg,knee_deg,hip_dps,knee_dps")
    assert len(lines) > 1000
    with page.expect_download() as d:
        page.click("#export-json")
    import json

    p2 = tmp_path / "t.json"
    d.value.save_as(p2)
    doc = json.loads(p2.read_text())
    assert doc["validation"]["valid"] is True and doc["trajectory"]["kind"] == "circle"


def test_the_page_works_from_the_keyboard(page):
    page.click("#mode-draw")
    page.focus("#ws")
    for key in ["Space", "ArrowRight", "ArrowRight", "ArrowRight", "ArrowUp", "Space",
                "ArrowRight", "ArrowDown", "ArrowDown", "Space", "Enter"]:
        page.keyboard.press(key)
        time.sleep(0.05)
    assert len(page.evaluate("window.__rc.state.draw.points")) == 3
    page.keyboard.press("Backspace")
    assert len(page.evaluate("window.__rc.state.draw.points")) == 2
    # the mode buttons and validate are real buttons reachable by Tab
    page.focus("#validate")
    page.keyboard.press("Enter")
    page.wait_for_selector("#checklist li")


@pytest.mark.viewer3d
def test_play_streams_the_orthosis_through_the_viewer_proxy(page, artifacts, live_server):
    page.click("#mode-circle")
    page.click("#use-largest")
    # 180 s of playback: still playing when we pause, however slow the machine (at 60 s a
    # loaded CI machine had finished it by the time the screenshot below was taken)
    page.fill("#time-value", "120")
    page.click("#validate")
    page.wait_for_selector("#checklist li")
    page.click("#play")
    page.wait_for_function("!document.getElementById('pause').disabled", timeout=45_000)
    assert page.get_attribute("#viewer", "src") == "/viewer/"
    # a viewer client, as the embedded iframe loads it, connects through the FastAPI
    # origin at /viewer and receives pose updates while the plan plays
    viewer = page.context.new_page()
    frames = {"n": 0, "urls": set()}

    def on_ws(ws):
        frames["urls"].add(ws.url)
        ws.on("framereceived", lambda _: frames.__setitem__("n", frames["n"] + 1))

    viewer.on("websocket", on_ws)
    viewer.goto(live_server + "/viewer/")
    deadline = time.time() + 90
    while time.time() < deadline and not any(u.rstrip("/").endswith("/viewer") for u in frames["urls"]):
        viewer.wait_for_timeout(200)
    assert any(u.rstrip("/").endswith("/viewer") for u in frames["urls"]), frames["urls"]
    viewer.wait_for_timeout(3000)  # the initial scene
    n0 = frames["n"]
    viewer.wait_for_timeout(1500)
    got = frames["n"] - n0
    print(f"\nviewer websocket frames in 1.5 s of playback: {got}")
    assert got > 10
    viewer.close()
    page.locator("#viewer").scroll_into_view_if_needed()
    page.wait_for_timeout(9000)  # let the software renderer draw (its lighting fades in)
    page.screenshot(path=str(artifacts / "page-playing.png"), timeout=120_000)
    page.click("#pause")
    page.wait_for_function("document.getElementById('pause').textContent.includes('Resume')", timeout=45_000)
    page.click("#stop")
    page.wait_for_function("document.getElementById('run-bar').classList.contains('idle')", timeout=45_000)


def test_an_invalid_trajectory_is_refused_and_the_page_says_why(page):
    page.click("#mode-circle")
    page.click("#use-largest")
    page.fill("#time-value", "0.8")
    page.click("#play")
    page.wait_for_function("document.getElementById('play-msg').textContent.length > 0", timeout=60_000)
    msg = page.inner_text("#play-msg")
    # the failed checks by their names (from the catalogue), then their worst lines
    assert "Not played" in msg and "Joint speed" in msg, msg
    state = page.evaluate("fetch('/api/playback').then(r => r.json())")
    assert state["state"] != "playing"


def test_a_patient_is_created_a_plan_saved_played_and_recorded(page, artifacts):
    import uuid

    code = "P-" + uuid.uuid4().hex[:6]
    page.fill("#patient-code", code)
    page.click("#patient-create")
    page.wait_for_function(f"document.getElementById('patient-select').selectedOptions[0].text.startsWith('{code}')")
    page.click("#mode-circle")
    page.click("#use-largest")
    page.fill("#time-value", "6")
    page.click("#validate")
    page.wait_for_selector("#checklist li")
    page.click("#save-plan")  # an in-page dialog asks for the name
    page.wait_for_selector("#rc-dialog[open]")
    page.fill("#rc-dialog-input", "largest circle, 3 s")
    page.click("#rc-dialog-ok")
    page.wait_for_selector("#plans-list li.ok")
    assert "largest circle, 3 s" in page.inner_text("#plans-list")
    page.click("#plans-list li.ok button:has-text('Play')")
    page.wait_for_function("document.getElementById('sessions-list').textContent.includes('largest circle')",
                           timeout=20_000)
    # the form was locked while the plan ran; stopped (or at its end), it comes back
    page.wait_for_function("window.__rc.locks >= 1", timeout=20_000)
    page.evaluate("document.getElementById('rb-stop-leg').click()")  # (hidden if it has ended)
    page.wait_for_function("!document.getElementById('thigh_mm').disabled", timeout=45_000)
    # a changed profile marks the plan stale and its Play is refused in the page
    page.fill("#thigh_mm", "430")
    page.wait_for_function("window.__rc.state.leg && window.__rc.state.leg.thigh_mm === 430")
    page.click("#patient-update")
    page.wait_for_selector("#plans-list li.warn")
    assert page.locator("#plans-list li.warn button:has-text('Play')").is_disabled()
    page.screenshot(path=str(artifacts / "page-records.png"), full_page=True)
    # a plan is validated against the saved profile: saving from a form that differs asks
    page.fill("#thigh_mm", "440")
    page.wait_for_function("window.__rc.state.leg && window.__rc.state.leg.thigh_mm === 440")
    page.click("#validate")
    page.wait_for_selector("#checklist li")
    page.click("#save-plan")
    page.wait_for_selector("#rc-dialog[open]")
    asked = page.inner_text("#rc-dialog-text")
    page.click("#rc-dialog-cancel")
    page.wait_for_function("document.getElementById('patient-msg').textContent.includes('Plan not saved')")
    assert "saved profile" in asked and "440" in asked and "430" in asked, asked
    assert page.locator("#plans-list li").count() == 1


def test_the_longest_line_is_chosen_on_load_and_validates(page):
    """Largest line right after the page opens: the longest line is selected (the answer
    holds it twice, as two JSON objects) and validates."""
    page.click("#mode-line")
    info = page.inner_text("#line-info")
    longest = page.evaluate("window.__rc.state.lines.longest")
    assert not info.startswith("No line fits") and f"{longest['length_mm']:.1f} mm" in info
    assert page.evaluate("window.__rc.state.lineIndex") == page.evaluate(
        "(L => L.lines.findIndex(l => l.angle_deg === L.longest.angle_deg))(window.__rc.state.lines)")
    page.fill("#time-value", "20")
    page.click("#validate")
    page.wait_for_selector("#checklist li")
    assert "Safe to run" in page.inner_text("#verdict") or "✓" in page.inner_text("#verdict")


def test_an_invalid_field_drops_the_verdict_and_nothing_plays(page):
    """A verdict belongs to the leg it was computed for: once a field is invalid the
    verdict goes, the drawing is greyed, and Validate and Play refuse."""
    page.click("#mode-circle")
    page.click("#use-largest")
    page.fill("#time-value", "20")
    page.click("#validate")
    page.wait_for_selector("#checklist li")
    assert page.inner_text("#verdict").strip()
    set_field(page, "thigh_mm", 0)
    page.wait_for_function("document.getElementById('err-thigh_mm').textContent !== ''")
    assert page.inner_text("#verdict").strip() == ""
    assert page.locator("#checklist li").count() == 0
    assert "stale" in (page.get_attribute("#ws", "class") or "")
    assert page.is_disabled("#save-plan")
    state = page.evaluate("fetch('/api/playback').then(r => r.json()).then(j => j.state)")
    page.click("#play")
    page.wait_for_function("document.getElementById('play-msg').textContent.includes('Fix the fields')")
    assert page.evaluate("fetch('/api/playback').then(r => r.json()).then(j => j.state)") == state
    page.click("#validate")
    assert "Fix the fields" in page.inner_text("#status")
    set_field(page, "thigh_mm", 420)
    page.wait_for_function("!(document.getElementById('ws').getAttribute('class') || '').includes('stale')")


def test_a_tightened_patient_limit_is_used_by_the_checklist_and_named_when_too_loose(page):
    """Patient limits: a tighter hip speed fails a trajectory the device allows; a value
    looser than the device's is refused at its field."""
    page.click("#mode-circle")
    page.click("#use-largest")
    page.fill("#time-value", "8")
    page.click("#validate")
    page.wait_for_selector("#checklist li")
    assert page.evaluate("window.__rc.state.validation.valid") is True
    peak = page.evaluate("window.__rc.state.validation.checks.find(c => c.name === 'joint_speed').worst")
    page.click("#limits-box summary")
    page.fill("#lim-hip_max_speed_dps", str(round(peak * 0.5, 1)))
    page.fill("#lim-knee_max_speed_dps", str(round(peak * 0.5, 1)))
    page.click("#validate")
    page.wait_for_function("window.__rc.state.validation && window.__rc.state.validation.valid === false")
    assert "limit(s) tightened" in page.inner_text("#limits-note")
    sent = page.evaluate("window.__rc.state.validatedLimits")
    assert sent["hip_max_speed_dps"] == round(peak * 0.5, 1)
    lim = page.evaluate("window.__rc.state.validation.limits")
    assert lim["hip_max_speed_dps"] == pytest.approx(round(peak * 0.5, 1))
    page.fill("#lim-hip_max_speed_dps", "5000")  # far past the device's
    page.fill("#lim-knee_max_speed_dps", "")
    page.click("#validate")
    page.wait_for_function("document.getElementById('err-lim-hip_max_speed_dps').textContent !== ''")
    assert "60" in page.inner_text("#err-lim-hip_max_speed_dps")  # names the device's value
    page.fill("#lim-hip_max_speed_dps", "-3")
    page.click("#validate")
    assert "positive number" in page.inner_text("#err-lim-hip_max_speed_dps")
    page.fill("#lim-hip_max_speed_dps", "")
