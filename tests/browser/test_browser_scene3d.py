"""The console's 3D view in the page's language, in real Chromium (issue 14 item 8): the
console asks for the leg's viser panel in its language (GET /viewer/?lang=), and viser's
page in the frame shows the panel's texts from that language's catalogue and none of the
other's.  Screenshots: artifacts/scene3d-<lang>-<w>x<h>.png."""

from __future__ import annotations

import re

import pytest

from app.i18n import text
from app.viewer.base import COMPACT_MAX_PX
from tests.browser.test_browser import halt_all

pytestmark = [pytest.mark.browser, pytest.mark.xdist_group("browser")]

T = 90_000
SIZES = [(1440, 900), (1024, 768), (390, 844)]
# what viser's panel shows without a click: its title, the two folders, the button, the
# checkbox and the legend
SHOWN = ("scene3d.title", "scene3d.view", "scene3d.side", "scene3d.both", "scene3d.legend")


def _plain(md: str) -> str:
    return md.replace("*", "")  # (bold and italic marks)


@pytest.mark.parametrize("lang", ["en", "zh"])
def test_the_console_shows_its_3d_panel_in_the_pages_language(browser, live_server, artifacts, lang):
    other = "zh" if lang == "en" else "en"
    # 1280x800: the 3D view across the page, a wide canvas, its legend open (from 1400 px the
    # view stands beside the workspace, a ~400 px canvas, and its legend starts folded)
    ctx = browser.new_context(viewport={"width": 1280, "height": 800})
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


# the panel's box over the 3D canvas, measured in viser's page: the smallest ancestor of the
# panel's title that is still smaller than the canvas (the panel), as a share of the canvas
PANEL_SHARE = """(title) => {
  const canvas = document.querySelector("canvas");
  const el = [...document.querySelectorAll("body *")]
    .find((e) => e.childElementCount === 0 && e.textContent.trim() === title);
  if (!canvas || !el) return null;
  const c = canvas.getBoundingClientRect();
  let panel = el;
  for (let p = el.parentElement; p && p !== document.body; p = p.parentElement) {
    const r = p.getBoundingClientRect();
    if (r.width >= 0.98 * c.width && r.height >= 0.98 * c.height) break;
    panel = p;
  }
  const r = panel.getBoundingClientRect();
  const w = Math.max(0, Math.min(r.right, c.right) - Math.max(r.left, c.left));
  const h = Math.max(0, Math.min(r.bottom, c.bottom) - Math.max(r.top, c.top));
  return w * h / (c.width * c.height);
}"""
PHONE_SHARE_MAX = 0.30  # at 390x844 the console's frame is 355x520 px: the folded panel is ~1/4 of it


def _viewer_frame(pg):
    pg.wait_for_function("document.getElementById('viewer') && "
                         "document.getElementById('viewer').src.endsWith('/viewer/')", timeout=T)
    pg.evaluate("document.getElementById('viewer').scrollIntoView({ block: 'center' })")
    return pg.wait_for_selector("#viewer", timeout=T).content_frame()


@pytest.mark.parametrize("lang", ["en", "zh"])
def test_on_a_phone_the_3d_panel_starts_with_its_legend_folded_leaving_the_orthosis_in_view(
        browser, live_server, artifacts, lang):
    shares: dict = {}
    try:
        # 1280x800: the view across the page; 1440x900: beside the workspace (a ~400 px
        # canvas, folded like a phone's); 390x844: a phone
        for w, h in ((1280, 800), (1440, 900), (390, 844)):
            ctx = browser.new_context(viewport={"width": w, "height": h})
            try:
                pg = ctx.new_page()
                pg.goto(f"{live_server}/?lang={lang}")
                pg.wait_for_selector("#arc-S1", timeout=T)
                frame = _viewer_frame(pg)
                title, item = text(lang, "scene3d.title"), _plain(text(lang, "scene3d.legend.patient"))
                legend = frame.get_by_text(text(lang, "scene3d.legend"), exact=True)
                legend.first.wait_for(state="visible", timeout=T)
                narrow = pg.evaluate("document.getElementById('viewer').clientWidth") < COMPACT_MAX_PX
                assert narrow == (w != 1280), w
                if narrow:
                    # the server folds the legend once the narrow canvas's size reaches it
                    frame.get_by_text(item).first.wait_for(state="hidden", timeout=T)
                    # the View folder stays open: the side view is one tap away
                    frame.get_by_text(text(lang, "scene3d.side"), exact=True).first.wait_for(state="visible",
                                                                                              timeout=T)
                else:
                    frame.get_by_text(item).first.wait_for(state="visible", timeout=T)
                pg.wait_for_timeout(1500)  # viser's panel animation settles
                shares[w] = frame.evaluate(PANEL_SHARE, title)
                pg.evaluate("document.getElementById('viewer').scrollIntoView({ block: 'center' })")
                pg.screenshot(path=str(artifacts / f"scene3d-fold-{lang}-{w}x{h}.png"), timeout=120_000)
                if w < 640:  # one tap opens the legend (and the same measure sees the panel grow)
                    legend.first.click(timeout=T)
                    frame.get_by_text(item).first.wait_for(state="visible", timeout=T)
                    pg.wait_for_timeout(1500)
                    shares["opened"] = frame.evaluate(PANEL_SHARE, title)
            finally:
                ctx.close()
        assert shares[390] is not None and shares[390] < PHONE_SHARE_MAX, shares
        assert shares[1440] is not None and shares[1440] < PHONE_SHARE_MAX, shares
        assert shares["opened"] > PHONE_SHARE_MAX, shares  # as it was before: the legend open
    finally:
        halt_all(live_server)


ENGLISH_WORD = re.compile(r"[A-Za-z]{2,}")


def _no_english(s: str) -> bool:
    """No English word left once the units (mm, s, deg signs) are taken out."""
    return not ENGLISH_WORD.search(re.sub(r"\bmm\b", "", s))


def test_the_fastest_reason_and_what_plays_are_said_in_chinese_on_the_chinese_page(browser, live_server,
                                                                                   artifacts):
    ctx = browser.new_context(viewport={"width": 1440, "height": 900})
    try:
        pg = ctx.new_page()
        errors: list[str] = []
        pg.on("pageerror", lambda e: errors.append(str(e)))
        pg.route("**/viewer/**", lambda route: route.fulfill(status=503, body="off"))  # (no 3D needed)
        pg.goto(f"{live_server}/?lang=zh")
        pg.wait_for_selector("#arc-S1", timeout=T)
        pg.click("#mode-circle")
        pg.click("#use-largest")
        pg.fill("#time-value", "1")
        # the page says the reason, then validates the answer (whose verdict replaces it): keep
        # every text the status line shows
        pg.evaluate("window.__said = []; new MutationObserver(() => window.__said.push("
                    "document.getElementById('status').textContent)).observe("
                    "document.getElementById('status'), { childList: true, characterData: true, "
                    "subtree: true })")
        pg.click("#fastest")
        head = text("zh", "fastest.shortest").split("{")[0]   # "通过全部检查的最短"
        pg.wait_for_function(f"window.__said.some((s) => s.includes({head!r}))", timeout=T)
        said = pg.evaluate(f"window.__said.find((s) => s.includes({head!r}))")
        assert text("zh", "fastest.field.period_s") in said and " s" in said, said
        assert _no_english(said), said
        pg.wait_for_function("document.getElementById('play') && !document.getElementById('play').disabled",
                             timeout=T)
        pg.click("#play")
        pg.wait_for_function("[...document.querySelectorAll('.rb-what')].some((e) => e.offsetParent && "
                             "e.textContent.startsWith('圆'))", timeout=T)
        what = pg.evaluate("[...document.querySelectorAll('.rb-what')]"
                           ".find((e) => e.offsetParent).textContent")
        assert "半径" in what and "每圈" in what and _no_english(what), what
        pg.screenshot(path=str(artifacts / "scene3d-zh-fastest-playing.png"), timeout=120_000)
        assert not errors, errors
    finally:
        ctx.close()
        halt_all(live_server)
