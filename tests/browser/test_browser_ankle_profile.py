"""The console lets the therapist choose the ankle profile, and says what its checks find."""

from __future__ import annotations

import pytest

from tests.browser.test_browser import halt_all, page  # noqa: F401 (page: the console page fixture, reused)

pytestmark = [pytest.mark.browser, pytest.mark.xdist_group("browser")]


def open_ankle_box(pg) -> None:
    """The ankle box is folded by default (one line, so that Play stays on the first screen
    at 1024x768): open it as a therapist would, by its summary."""
    if not pg.evaluate("document.getElementById('ankle-box').open"):
        pg.click("#ankle-box > summary")


def checks(pg, cls=""):
    return pg.eval_on_selector_all(f"#checklist li{cls}", "els => els.map(e => e.dataset.check)")


def test_a_flexion_past_the_ankle_range_fails_in_words_and_a_level_foot_passes(page, artifacts):  # noqa: F811
    page.set_default_timeout(120_000)  # a loaded machine (software WebGL, several test runs)
    page.set_viewport_size({"width": 1440, "height": 900})
    page.click("#mode-circle")
    page.click("#use-largest")
    page.fill("#time-value", "20")
    assert page.is_hidden("#ankle-flex-rows") and page.is_hidden("#ankle-foot-row")
    open_ankle_box(page)
    page.select_option("#ankle-mode", "flexion")
    assert page.is_visible("#ankle-flex-rows")
    # the demonstration patient's ankle range is -15..30 deg, less the console's 5 deg
    # comfort margin: -10..25 deg; 15 + 20 reaches 35
    page.fill("#ankle-amplitude-deg", "20")
    page.fill("#ankle-center-deg", "15")
    page.fill("#ankle-cycles", "3")
    page.click("#validate")
    page.wait_for_selector("#checklist li[data-check='ankle_range']")
    assert "ankle_range" in checks(page, ".bad")
    assert {"ankle_speed", "ankle_acceleration"} <= set(checks(page, ".ok"))
    line = page.inner_text("#checklist li[data-check='ankle_range']")
    assert "Ankle range" in line and "10.00° past its range (-10.0 to 25.0°) at t = " in line
    assert "Not safe" in page.inner_text("#verdict")
    assert page.locator(".plot[data-plot='plot.ankle']").count() == 1
    assert page.locator(".plot[data-plot='plot.ankle'] .fail-band").count() >= 1
    for w, h in ((1440, 900), (1024, 768), (390, 844)):
        page.set_viewport_size({"width": w, "height": h})
        page.locator("#run-panel").scroll_into_view_if_needed()
        page.screenshot(path=str(artifacts / f"ankle-profile-{w}x{h}.png"))
    page.set_viewport_size({"width": 1440, "height": 900})

    open_ankle_box(page)
    page.select_option("#ankle-mode", "foot_angle")
    assert page.is_visible("#ankle-foot-row") and page.is_hidden("#ankle-flex-rows")
    page.fill("#ankle-foot-deg", "200")
    page.click("#validate")
    assert "between -90 and 90" in page.inner_text("#err-ankle-foot-deg")
    page.fill("#ankle-foot-deg", "0")
    assert page.inner_text("#err-ankle-foot-deg") == ""
    page.click("#validate")
    # a flat foot needs the ankle near -50 deg on this leg (hip + knee about -40 deg):
    # far below the patient's -15 deg
    page.wait_for_selector("#checklist li[data-check='ankle_range'].bad")
    assert "past its range" in page.inner_text("#checklist li[data-check='ankle_range']")

    open_ankle_box(page)
    page.select_option("#ankle-mode", "flexion")
    page.fill("#ankle-amplitude-deg", "10")
    page.fill("#ankle-center-deg", "5")
    page.click("#validate")
    page.wait_for_function("document.querySelector('#verdict').textContent.includes('Safe')")
    assert {"ankle_range", "ankle_speed", "ankle_acceleration"} <= set(checks(page, ".ok"))

    open_ankle_box(page)
    page.select_option("#ankle-mode", "none")
    page.click("#validate")
    page.wait_for_selector("#checklist li[data-check='joint_torque']")
    assert not [c for c in checks(page) if c.startswith("ankle_")]


def test_the_ankle_choice_speaks_chinese(browser, live_server, artifacts):
    ctx = browser.new_context(viewport={"width": 1024, "height": 768})
    pg = ctx.new_page()
    pg.set_default_timeout(120_000)
    try:
        pg.goto(live_server + "/?lang=zh")
        pg.wait_for_selector("#arc-S1", timeout=60_000)
        assert "训练中的踝关节" in pg.inner_text("#ankle-box")
        pg.click("#use-largest")
        pg.fill("#time-value", "20")
        open_ankle_box(pg)
        pg.select_option("#ankle-mode", "flexion")
        pg.fill("#ankle-center-deg", "25")
        pg.click("#validate")
        pg.wait_for_selector("#checklist li[data-check='ankle_range'].bad")
        line = pg.inner_text("#checklist li[data-check='ankle_range']")
        assert "踝关节活动范围" in line and "超出其活动范围" in line
        pg.locator("#run-panel").scroll_into_view_if_needed()
        pg.screenshot(path=str(artifacts / "ankle-profile-zh-1024x768.png"))
    finally:
        ctx.close()
        halt_all(live_server)
