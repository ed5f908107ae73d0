"""Every page follows what the server plays and can stop it (issue 11, item 4), in a real
browser: runs started from Records, from another tab and from a REST client; a reload
while playing; the run bar's Stop on the console, the mechanism studio and the ankle
trainer; Esc; Stop inside the viewport at three sizes; a refused speed change said beside
the selector, which shows the speed in force.

The 3D views are switched off in these pages (their software WebGL would only slow the
page down on a busy machine; test_viewer and test_browser cover them).  Every wait is for
a condition, with generous timeouts.
"""

from __future__ import annotations

import json
import uuid
from pathlib import Path

import httpx
import pytest

from tests.browser.test_browser import halt_all
from tests.conftest import SIM_LEG

pytestmark = [pytest.mark.browser, pytest.mark.xdist_group("browser")]

T = 60_000  # ms: a condition a loaded 2-core machine reaches in time
PAGES = {"console": "/", "mechanism": "/static/mechanism.html", "ankle": "/static/ankle.html"}
ELLIPSE = {"kind": "ellipse", "center_deg": [0, 0], "radii_deg": [30, 12], "period_s": 40}


@pytest.fixture()
def open_page(browser, live_server):
    """``open_page(path, width=1440, height=900)`` -> a page of the console (3D views off)."""
    made = []

    def go(path: str, width: int = 1440, height: int = 900, ctx=None):
        c = ctx or browser.new_context(viewport={"width": width, "height": height})
        pg = c.new_page()
        errors: list[str] = []
        pg.on("pageerror", lambda e: errors.append(str(e)))
        for pattern in ("**/viewer/**", "**/ankle-viewer/**"):
            pg.route(pattern, lambda route: route.fulfill(status=503, body="off"))
        pg.goto(live_server + path)
        pg.wait_for_selector("#run-bar", timeout=T)
        made.append((c, errors, ctx is None))
        return pg

    halt_all(live_server)
    yield go
    for c, _, own in made:
        if own:
            c.close()
    halt_all(live_server)
    for _, errors, _ in made:
        assert not errors, errors


def circle_body(base: str, period_s: float = 40.0) -> dict:
    c = httpx.post(base + "/api/plans/circles", json={"leg": SIM_LEG, "device": "llr-ro-2018"},
                   timeout=30).json()["largest"]
    return {"leg": SIM_LEG, "device": "llr-ro-2018",
            "trajectory": {"kind": "circle", "center_mm": c["center_mm"], "radius_mm": c["radius_mm"] - 5,
                           "period_s": period_s}}


def play_by_rest(base: str, **extra) -> dict:
    r = httpx.post(base + "/api/playback", json={**circle_body(base), "loop": True, **extra}, timeout=60)
    assert r.status_code == 200, r.text
    return r.json()


def bar_shows(pg, source: str, state: str) -> None:
    pg.wait_for_function(
        f"(() => {{ const r = document.getElementById('rb-{source}');"
        f" return r && !r.hidden && r.dataset.state === '{state}'; }})()", timeout=T)


def time_past(pg, source: str, t_s: float) -> None:
    pg.wait_for_function(f"parseFloat(document.querySelector('#rb-{source} .rb-time').textContent) > {t_s}",
                         timeout=T)


def text_in(pg, selector: str, text: str) -> None:
    pg.wait_for_function(f"document.querySelector({selector!r}).textContent.includes({text!r})", timeout=T)


def play_ankle_by_rest(base: str) -> None:
    r = httpx.post(base + "/api/ankle/playback", json={"trajectory": ELLIPSE, "loop": True}, timeout=60)
    assert r.status_code == 200, r.text


def bar_idle(pg) -> None:
    pg.wait_for_function("document.getElementById('run-bar').classList.contains('idle') && "
                         "document.querySelector('#run-bar .rb-none').offsetParent !== null", timeout=T)


def server_state(base: str, path: str = "/api/playback") -> str:
    return httpx.get(base + path, timeout=30).json()["state"]


# -- who started it ---------------------------------------------------------------------------

def test_a_plan_played_from_records_shows_in_the_run_bar_for_its_patient_and_its_stop_stops(
        open_page, live_server):
    code = "RB-" + uuid.uuid4().hex[:5]
    p = httpx.post(live_server + "/api/patients",
                   json={"code": code, "leg": SIM_LEG, "device": "llr-ro-2018"}, timeout=30).json()
    plan = httpx.post(live_server + f"/api/patients/{p['id']}/plans",
                      json={"name": "slow circle", "trajectory": circle_body(live_server)["trajectory"]},
                      timeout=60).json()
    assert plan["valid"], plan
    pg = open_page("/")
    pg.wait_for_selector("#arc-S1", timeout=T)
    pg.select_option("#patient-select", str(p["id"]))
    pg.wait_for_selector("#plans-list li.ok", timeout=T)
    bar_idle(pg)
    assert pg.inner_text("#run-bar .rb-none") == "Nothing playing"
    pg.click("#plans-list li.ok button:has-text('Play')")
    bar_shows(pg, "leg", "playing")
    what = pg.inner_text("#rb-leg .rb-what")
    # what plays, in the catalogue's words (what.circle), for this patient and plan
    assert code in what and "slow circle" in what and "circle of radius" in what
    time_past(pg, "leg", 0.5)
    assert "/ 60.0 s" in pg.inner_text("#rb-leg .rb-time") and "×1" in pg.inner_text("#rb-leg .rb-speed")
    # the form is locked while it runs, and the page says it is this form's plan or not
    assert pg.is_disabled("#thigh_mm") and pg.is_disabled("#mode-line") and pg.is_disabled("#play")
    assert pg.is_visible("#lock-note")
    pg.click("#rb-stop-leg")
    pg.wait_for_function("['stopping', 'idle'].includes(window.__rc.state.run.state)", timeout=T)
    bar_idle(pg)
    assert server_state(live_server) == "idle"
    assert not pg.is_disabled("#thigh_mm") and not pg.is_visible("#lock-note")
    sessions = httpx.get(live_server + "/api/sessions", params={"patient_id": p["id"]}, timeout=30).json()
    assert len(sessions) == 1 and sessions[0]["stopped_early"] is True


def test_a_run_started_in_another_tab_shows_here_and_survives_a_reload(open_page, live_server, browser):
    ctx = browser.new_context(viewport={"width": 1440, "height": 900})
    try:
        a = open_page("/", ctx=ctx)
        b = open_page("/", ctx=ctx)
        for pg in (a, b):
            pg.wait_for_selector("#arc-S1", timeout=T)
        b.click("#mode-circle")
        b.click("#use-largest")
        b.fill("#time-value", "40")
        b.click("#play")
        bar_shows(b, "leg", "playing")
        bar_shows(a, "leg", "playing")  # the other tab follows the server
        # in b the run is this form's: its leg is drawn at the played pose, no "elsewhere" note
        b.wait_for_function("window.__rc.state.livePose !== null", timeout=T)
        assert "not what this form shows" not in b.inner_text("#lock-text")
        # a has another form (a 20 s period): it says so and does not draw the run's leg
        assert "not what this form shows" in a.inner_text("#lock-text")
        assert a.evaluate("window.__rc.state.livePose") is None
        a.reload()
        a.wait_for_selector("#run-bar", timeout=T)
        bar_shows(a, "leg", "playing")
        time_past(a, "leg", 0.2)
        a.wait_for_function("document.getElementById('thigh_mm').disabled", timeout=T)
        # "show it here" loads the running exercise into this form: now it is this form's
        a.click("#show-run")
        a.wait_for_function("window.__rc.state.livePose !== null", timeout=T)
        a.click("#rb-stop-leg")  # Stop in one tab stops it for both
        bar_idle(a)
        bar_idle(b)
    finally:
        ctx.close()


@pytest.mark.parametrize("name", list(PAGES))
def test_each_page_shows_a_run_started_by_a_rest_client_and_its_stop_stops_it(open_page, live_server, name):
    pg = open_page(PAGES[name])
    bar_idle(pg)
    play_by_rest(live_server)
    bar_shows(pg, "leg", "playing")
    assert "circle of radius" in pg.inner_text("#rb-leg .rb-what")  # what.circle
    pg.click("#rb-pause-leg")
    bar_shows(pg, "leg", "paused")
    assert server_state(live_server) == "paused"
    assert "Resume" in pg.inner_text("#rb-pause-leg")
    pg.click("#rb-pause-leg")  # resume
    bar_shows(pg, "leg", "playing")
    pg.click("#rb-stop-leg")
    bar_idle(pg)
    assert server_state(live_server) == "idle"


def test_the_ankle_trainer_shows_and_stops_the_ankle_player(open_page, live_server):
    pg = open_page("/static/ankle.html")
    play_ankle_by_rest(live_server)
    bar_shows(pg, "ankle", "playing")
    assert "ellipse" in pg.inner_text("#rb-ankle .rb-what")
    pg.click("#rb-stop-ankle")
    bar_idle(pg)
    assert server_state(live_server, "/api/ankle/playback") == "idle"


def test_esc_stops_what_moves_from_anywhere_on_the_page(open_page, live_server):
    pg = open_page("/static/mechanism.html")
    play_by_rest(live_server)
    play_ankle_by_rest(live_server)
    bar_shows(pg, "leg", "playing")
    bar_shows(pg, "ankle", "playing")
    pg.focus("#force_n")  # in a field of the page
    pg.keyboard.press("Escape")
    bar_idle(pg)
    assert server_state(live_server) == "idle"
    assert server_state(live_server, "/api/ankle/playback") == "idle"


# -- Stop is always in view ----------------------------------------------------------------------

@pytest.mark.parametrize("size", [(1440, 900), (1024, 768), (390, 844)], ids=lambda s: f"{s[0]}x{s[1]}")
def test_the_stop_button_is_inside_the_viewport_on_every_page_while_something_plays(
        open_page, live_server, artifacts, size):
    w, h = size
    pages = {name: open_page(path, w, h) for name, path in PAGES.items()}
    console = pages["console"]
    console.wait_for_selector("#arc-S1", timeout=T)
    console.click("#use-largest")
    console.fill("#time-value", "40")
    console.click("#validate")
    console.wait_for_selector("#checklist li[data-check='joint_torque']", timeout=T)  # the checklist shown
    for name, pg in pages.items():
        pg.screenshot(path=str(artifacts / f"live-{name}-{w}x{h}-idle.png"))
    play_by_rest(live_server)
    for name, pg in pages.items():
        bar_shows(pg, "leg", "playing")
        for where in ("top", "bottom"):
            if where == "bottom":
                pg.evaluate("window.scrollTo(0, document.documentElement.scrollHeight)")
                pg.wait_for_function("window.scrollY > 0 || "
                                     "document.documentElement.scrollHeight <= innerHeight", timeout=T)
            box = pg.locator("#rb-stop-leg").bounding_box()
            assert box is not None, (name, where)
            assert 0 <= box["x"] and box["x"] + box["width"] <= w, (name, where, box)
            assert 0 <= box["y"] and box["y"] + box["height"] <= h, (name, where, box)
            assert box["height"] >= 40  # large
            # nothing covers it: the element at its centre is the button (or inside it)
            assert pg.evaluate("""([x, y]) => { const e = document.elementFromPoint(x, y);
                return !!e && !!e.closest('#rb-stop-leg'); }""",
                               [box["x"] + box["width"] / 2, box["y"] + box["height"] / 2]), (name, where)
        pg.screenshot(path=str(artifacts / f"live-{name}-{w}x{h}-playing.png"))
    pages["console"].click("#rb-stop-leg")
    for pg in pages.values():
        bar_idle(pg)


# -- what is in force ------------------------------------------------------------------------------

@pytest.mark.parametrize(("lang", "said"), [
    ("en", "Speed ×2 refused: not safe to play at that speed ("),
    ("zh", "速度 ×2 被拒绝：以该速度播放不安全（")])
def test_a_refused_speed_is_said_from_its_own_reason_in_the_pages_language(
        open_page, live_server, artifacts, lang, said):
    """The 409 of a speed change carries its reason (speed_refused) and the failed checks;
    the page says it from its catalogue in its language, naming those checks, at a wide
    and a phone screen (screenshots: artifacts/speed-refused-<lang>-<w>x<h>.png)."""
    cat = json.loads((Path(__file__).parents[2] / "static" / "i18n" / f"{lang}.json").read_text("utf-8"))
    pg = open_page(f"/?lang={lang}")
    pg.wait_for_selector("#arc-S1", timeout=T)
    pg.click("#use-largest")
    pg.fill("#time-value", "1")
    pg.click("#fastest")  # the shortest safe period: speed x2 must fail
    pg.wait_for_function("window.__rc.state.validation && window.__rc.state.validation.valid === true"
                         " && !document.getElementById('fastest').disabled", timeout=T)
    pg.check("#loop")
    pg.click("#play")
    bar_shows(pg, "leg", "playing")
    for w, h in ((1440, 900), (390, 844)):
        pg.set_viewport_size({"width": w, "height": h})
        pg.wait_for_function("document.getElementById('speed').value === '1'", timeout=T)
        with pg.expect_response(lambda r: r.url.endswith("/api/playback/speed")) as got:
            pg.select_option("#speed", "2")
        assert got.value.status == 409
        [item] = got.value.json()["errors"]
        assert item["reason"] == "speed_refused" and item["params"]["speed"] == 2
        pg.wait_for_function(f"document.getElementById('speed-msg').textContent.includes({said!r})",
                             timeout=T)
        msg = pg.inner_text("#speed-msg")
        failed = item["params"]["failed"]
        assert failed and all(cat[f"check.{n}"] in msg for n in failed), msg
        # not the server's English (item["msg"]: "speed x2 refused: the trajectory fails ...")
        assert "trajectory fails" not in msg and not any(n in msg for n in failed if "_" in n), msg
        pg.locator("#speed-msg").scroll_into_view_if_needed()
        pg.screenshot(path=str(artifacts / f"speed-refused-{lang}-{w}x{h}.png"))
    assert httpx.get(live_server + "/api/playback", timeout=30).json()["speed"] == 1.0


def test_a_refused_speed_change_is_said_and_the_selector_shows_the_speed_in_force(open_page, live_server):
    pg = open_page("/")
    pg.wait_for_selector("#arc-S1", timeout=T)
    pg.click("#use-largest")
    pg.fill("#time-value", "1")
    pg.click("#fastest")  # the shortest safe period: speed x2 must fail
    pg.wait_for_function("document.getElementById('verdict').textContent.includes('Safe to run')", timeout=T)
    pg.check("#loop")
    pg.click("#play")
    bar_shows(pg, "leg", "playing")
    assert pg.input_value("#speed") == "1"
    pg.select_option("#speed", "2")
    pg.wait_for_function("document.getElementById('speed-msg').textContent.includes('refused')", timeout=T)
    msg = pg.inner_text("#speed-msg")
    # said from the catalogue: the speed refused and the checks it fails by their names
    en = json.loads((Path(__file__).parents[2] / "static" / "i18n" / "en.json").read_text("utf-8"))
    names = [v for k, v in en.items() if k.startswith("check.") and k.count(".") == 1]
    assert "Speed ×2 refused" in msg and any(n in msg for n in names), msg
    pg.wait_for_function("document.getElementById('speed').value === '1'", timeout=T)
    assert httpx.get(live_server + "/api/playback", timeout=30).json()["speed"] == 1.0
    assert "×1" in pg.inner_text("#rb-leg .rb-speed")
    # the refusal reached the run bar of this page too (the live channel)
    text_in(pg, "#rb-leg .rb-msg", "refused")
    # a slower speed is taken, and shown in force
    pg.select_option("#speed", "0.5")
    text_in(pg, "#rb-leg .rb-speed", "×0.5")
    assert pg.input_value("#speed") == "0.5"
    # a seek while it plays is refused beside the slider... it is disabled: pause first
    assert pg.is_disabled("#seek")
    pg.click("#pause")
    bar_shows(pg, "leg", "paused")
    assert not pg.is_disabled("#seek")
    pg.click("#stop")
    bar_idle(pg)
