"""Screenshots of the console (a drawing that leaves the workspace, a failed validation)
and the records panel (the rename dialog) at a desktop, a tablet and a phone, in English
and Chinese (artifacts/clinic2-<what>-<lang>-<w>x<h>.png), each checked for a page that
does not scroll sideways and a dialog that fits on the screen."""

from __future__ import annotations

import pytest

from tests.browser import test_browser_clinic as clinic
from tests.browser.test_browser_draw import click_mm

T = clinic.T
pytestmark = [pytest.mark.browser, pytest.mark.xdist_group("browser")]


@pytest.mark.parametrize("lang", ["en", "zh"])
@pytest.mark.parametrize("size", clinic.SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
def test_the_drawing_the_failed_check_and_the_rename_dialog_fit_each_screen_in_each_language(
        browser, live_server, artifacts, size, lang):
    w, h = size
    ctx = browser.new_context(viewport={"width": w, "height": h})
    try:
        pg = ctx.new_page()
        errors: list[str] = []
        pg.on("pageerror", lambda e: errors.append(str(e)))
        pg.route("**/viewer/**", lambda route: route.fulfill(status=503, body="off"))
        pg.goto(f"{live_server}/?lang={lang}")
        pg.wait_for_selector("#arc-S1", timeout=T)
        name = f"{lang}-{w}x{h}"

        def no_sideways_scroll():
            assert pg.evaluate("document.documentElement.scrollWidth <= window.innerWidth")

        c = pg.evaluate("window.__rc.state.circles.largest.center_mm")
        pg.click("#mode-draw")
        pg.check("input[name='draw-kind'][value='line']")
        click_mm(pg, c)
        pg.wait_for_timeout(400)
        click_mm(pg, (40, 0))
        pg.wait_for_selector("#ws .live-bad", timeout=T)
        pg.locator("#workspace-panel").scroll_into_view_if_needed()
        pg.screenshot(path=str(artifacts / f"clinic2-drawing-{name}.png"))
        no_sideways_scroll()
        pg.click("#mode-circle")
        pg.fill("#time-value", "1")
        pg.click("#validate")
        pg.wait_for_selector("#plots .fail-caption", timeout=T)
        pg.locator("#verdict").scroll_into_view_if_needed()
        pg.screenshot(path=str(artifacts / f"clinic2-failed-{name}.png"))
        pg.locator("#plots").scroll_into_view_if_needed()
        pg.screenshot(path=str(artifacts / f"clinic2-failed-plots-{name}.png"))
        no_sideways_scroll()
        pg.fill("#patient-code", f"SHOT-{lang}-{w}")
        pg.click("#patient-create")
        pg.wait_for_function("!document.getElementById('patient-rename').disabled", timeout=T)
        pg.click("#patient-rename")
        pg.wait_for_selector("#rc-dialog[open]", timeout=T)
        pg.screenshot(path=str(artifacts / f"clinic2-rename-{name}.png"))
        box = pg.locator("#rc-dialog").bounding_box()
        assert box["x"] >= 0 and box["x"] + box["width"] <= w
        assert box["y"] >= 0 and box["y"] + box["height"] <= h
        assert pg.locator("#rc-dialog-ok").is_visible() and pg.locator("#rc-dialog-cancel").is_visible()
        pg.click("#rc-dialog-cancel")
        assert pg.evaluate("[...window.__i18n.missing]") == []
        assert not errors, errors
    finally:
        ctx.close()
        clinic.halt_all(live_server)
