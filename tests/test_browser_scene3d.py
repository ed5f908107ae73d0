"""The console's 3D view in the page's language, in real Chromium (issue 14 item 8): the
console asks for the leg's viser panel in its language (GET /viewer/?lang=), and viser's
page in the frame shows the panel's texts from that language's catalogue and none of the
other's.  Screenshots: artifacts/scene3d-<lang>-<w>x<h>.png."""

from __future__ import annotations

import pytest

from app.i18n import text

from .test_browser import halt_all

pytestmark = [pytest.mark.browser, pytest.mark.xdist_group("browser")]

T = 90_000
SIZES = [(1440, 900), (1024, 768), (390, 844)]
# what viser's panel shows without a click: its title, the two folders, the button, the
# checkbox and the legend
SHOWN = ("scene3d.title", "scene3d.view", "scene3d.side", "scene3d.both", "scene3d.legend")


def _plain(md: str) -> str:
    return md.replace("**", "")


@pytest.mark.parametrize("lang", ["en", "zh"])
def test_the_console_shows_its_3d_panel_in_the_pages_language(browser, live_server, artifacts, lang):
    other = "zh" if lang == "en" else "en"
    ctx = browser.new_context(viewport={"width": 1440, "height": 900})
    try:
        pg = ctx.new_page()
        errors: list[str] = []
        pg.on("pageerror", lambda e: errors.append(str(e)))
        asked: list[str] = []
        pg.on("request", lambda r: "/viewer/" in r.url and asked.append(r.url.split("/viewer", 1)[1]))
        pg.goto(f"{live_server}/?lang={lang}")
        pg.wait_for_selector("#arc-S1", timeout=T)
        pg.locator("#viewer").scroll_into_view_if_needed()
        pg.wait_for_function("document.getElementById('viewer').src.endsWith('/viewer/')", timeout=T)
        frame = pg.frame_locator("#viewer")
        # the legend's items every device has (the console's device may drive its joints by motors)
        legend_first = _plain(text(lang, "scene3d.legend.patient")).split("：" if lang == "zh" else ":")[0]
        for key in SHOWN:
            frame.get_by_text(text(lang, key), exact=True).first.wait_for(state="visible", timeout=T)
        frame.get_by_text(legend_first).first.wait_for(state="visible", timeout=T)
        assert f"/?lang={lang}" in asked, asked  # the page asked for its language
        shown = frame.locator("body").inner_text(timeout=T)
        for key in SHOWN + ("scene3d.legend.patient", "scene3d.legend.lines", "scene3d.legend.ghost"):
            assert _plain(text(lang, key)) in shown, (key, shown)
        for key in ("scene3d.side", "scene3d.both", "scene3d.legend.patient"):
            assert _plain(text(other, key)) not in shown, (key, shown)
        # the legend of the form's device: lead screws, or motors at the joints
        escm = pg.evaluate("window.__rc.state.device.actuators.kind") == "escm"
        has, lacks = ("screws", "motors") if escm else ("motors", "screws")
        legend = frame.get_by_text(_plain(text(lang, f"scene3d.legend.{has}")))
        legend.first.wait_for(state="visible", timeout=T)
        shown = frame.locator("body").inner_text(timeout=T)
        assert _plain(text(lang, f"scene3d.legend.{lacks}")) not in shown, shown
        for w, h in SIZES:
            pg.set_viewport_size({"width": w, "height": h})
            # (no wait for the frame to be "stable": a busy software renderer can keep it moving)
            pg.evaluate("document.getElementById('viewer').scrollIntoView({ block: 'center' })")
            pg.wait_for_timeout(4000)  # the software renderer and viser's layout settle
            pg.screenshot(path=str(artifacts / f"scene3d-{lang}-{w}x{h}.png"), timeout=120_000)
        # switching the language in the page's header switches the panel too
        pg.set_viewport_size({"width": 1440, "height": 900})
        with pg.expect_navigation(timeout=T):
            pg.select_option("#lang-select", other)
        pg.wait_for_selector("#arc-S1", timeout=T)
        pg.evaluate("document.getElementById('viewer').scrollIntoView({ block: 'center' })")
        frame = pg.frame_locator("#viewer")
        for key in ("scene3d.side", "scene3d.both", "scene3d.legend"):
            frame.get_by_text(text(other, key), exact=True).first.wait_for(state="visible", timeout=T)
        shown = frame.locator("body").inner_text(timeout=T)
        assert text(lang, "scene3d.side") not in shown and text(lang, "scene3d.both") not in shown, shown
        assert not errors, errors
    finally:
        ctx.close()
        halt_all(live_server)
