"""The ankle page's lift control (issue 17 item 5): a constant r or a sweep, the absolute
size a1, r(t) plotted between eq. 9's limits, the lift's failures said from the
validator's codes in the page's language.  Screenshots: artifacts/ankle-lift-<lang>-<w>x<h>.png."""

from __future__ import annotations

import pytest

from tests.browser.test_browser import halt_all

pytestmark = [pytest.mark.browser, pytest.mark.xdist_group("browser")]

T = 60_000
SIZES = [(1440, 900), (1024, 768), (390, 844)]


@pytest.fixture()
def open_ankle(browser, live_server):
    made = []

    def go(lang: str = "en", width: int = 1440, height: int = 900):
        ctx = browser.new_context(viewport={"width": width, "height": height})
        pg = ctx.new_page()
        errors: list[str] = []
        pg.on("pageerror", lambda e: errors.append(str(e)))
        pg.route("**/ankle-viewer/**", lambda route: route.fulfill(status=503, body="off"))
        pg.goto(live_server + f"/static/ankle.html?lang={lang}")
        pg.wait_for_function("window.__ankle && window.__ankle.state.validations >= 1", timeout=T)
        made.append((ctx, errors))
        return pg

    yield go
    for ctx, _ in made:
        ctx.close()
    halt_all(live_server)
    for _, errors in made:
        assert not errors, errors


def settled(pg, n: int) -> None:
    pg.wait_for_function(f"window.__ankle.ready && window.__ankle.state.validations > {n}", timeout=T)


def test_the_lift_control_sends_a_sweep_plots_r_and_names_the_lift_failures(open_ankle, artifacts):
    pg = open_ankle()
    res = pg.evaluate("window.__ankle.state.result")
    assert res["size"]["assumed"] is True and res["a1_mm"] == 70  # the page always says a1
    assert "lift" not in res  # a constant lift is today's r
    assert pg.is_hidden("#lift-sweep") and pg.is_visible("#lift-constant")
    n = pg.evaluate("window.__ankle.state.validations")
    pg.check('input[name="lift-kind"][value="sweep"]')
    settled(pg, n)
    assert pg.is_visible("#lift-sweep") and pg.is_hidden("#lift-constant")
    body = pg.evaluate("window.__ankle.state.body")
    assert body["lift"] == {"kind": "sweep", "r_from": 4.2, "r_to": 5.6, "back": True}
    assert "r" not in body and body["max_lift_speed_mm_s"] == 100
    res = pg.evaluate("window.__ankle.state.result")
    assert res["valid"] and res["lift"]["kind"] == "sweep"
    assert min(res["samples"]["r"]) == pytest.approx(4.2) and max(res["samples"]["r"]) == pytest.approx(5.6)
    for name in ("lift", "lift_speed", "lift_acceleration"):
        assert pg.get_attribute(f"#check-{name}", "class") == "ok"
    assert "4.20 → 5.60" in pg.inner_text("#verdict")
    assert pg.inner_text("#lift-from-mm") == "= 294 mm"
    # r(t) plotted between eq. 9's limits (mm): the fourth plot
    assert pg.locator("#ankle-plots .uplot").count() == 4
    assert "eq. 9" in pg.inner_text("#ankle-plots .plot:nth-child(4) h3")
    # a moving lift is not played in 3D: the page says so and steps through the projections
    pg.click("#play")
    pg.wait_for_function("window.__ankle.state.frame > 3", timeout=T)
    assert "constant lift only" in pg.inner_text("#play-note")
    pg.click("#play")  # stops the stepping
    pg.wait_for_function("!window.__ankle.state.playing", timeout=T)
    for w, h in SIZES:
        pg.set_viewport_size({"width": w, "height": h})
        pg.wait_for_timeout(400)
        pg.screenshot(path=str(artifacts / f"ankle-lift-en-{w}x{h}.png"), full_page=True)
    pg.set_viewport_size({"width": 1440, "height": 900})
    # below eq. 9's range: the lift check fails, its stretch said from the code and params
    n = pg.evaluate("window.__ankle.state.validations")
    pg.fill("#lift-from", "3.5")
    settled(pg, n)
    assert pg.get_attribute("#check-lift", "class") == "bad"
    text = pg.inner_text("#violations li.lift")
    assert "leaves eq. 9's range" in text and "r = 3.500 a1 = 245 mm" in text
    # a bigger a1 doubles the lift's speed in mm/s: over the limit a request may set
    n = pg.evaluate("window.__ankle.state.validations")
    pg.fill("#lift-from", "4.0")
    settled(pg, n)
    n = pg.evaluate("window.__ankle.state.validations")
    pg.fill("#max_lift_speed_mm_s", "40")
    settled(pg, n)
    assert pg.get_attribute("#check-lift_speed", "class") == "bad"
    assert "lift moves too fast" in pg.inner_text("#violations li.lift_speed")
    # a limit above the console's is refused beside its field
    pg.fill("#max_lift_speed_mm_s", "150")
    pg.wait_for_function("document.getElementById('err-max_lift_speed_mm_s').textContent !== ''", timeout=T)
    assert "100" in pg.inner_text("#err-max_lift_speed_mm_s")
    assert pg.inner_text("#verdict") == ""


def test_the_lift_control_in_chinese(open_ankle, artifacts):
    from tests.browser.test_browser_i18n import ALLOWED, ENGLISH_JS

    pg = open_ankle("zh")
    n = pg.evaluate("window.__ankle.state.validations")
    pg.check('input[name="lift-kind"][value="sweep"]')
    settled(pg, n)
    n = pg.evaluate("window.__ankle.state.validations")
    pg.fill("#lift-from", "3.5")
    settled(pg, n)
    assert "升降超出式 9 的范围" in pg.inner_text("#violations li.lift")
    assert pg.evaluate("[...window.__i18n.missing]") == []
    found = [w for w in pg.evaluate(ENGLISH_JS, ALLOWED) if "#fig7" not in w]
    assert found == [], found
    for w, h in SIZES:
        pg.set_viewport_size({"width": w, "height": h})
        pg.wait_for_timeout(400)
        pg.screenshot(path=str(artifacts / f"ankle-lift-zh-{w}x{h}.png"), full_page=True)
