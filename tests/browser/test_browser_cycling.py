"""Seed 000's cycling demonstration in a real browser (issue 17 item 1): loaded from the
demo picker into the console, its leg tracks the pedal, it validates, the plots "Over time"
show it, and the panel of Figs. 11-12 draws its four plots with the numbers of
GET /api/demos/seed000-cycling/figures; the pedal field and its 422 in the form; screenshots
at three sizes in both languages (artifacts/)."""

from __future__ import annotations

import httpx
import pytest

from tests.browser.test_browser_live import T, open_page  # noqa: F401 - the fixture

pytestmark = [pytest.mark.browser, pytest.mark.xdist_group("browser")]


def load_cycling(pg):
    pg.wait_for_function("document.querySelectorAll('#run-demo option').length === 4", timeout=T)
    pg.wait_for_function("window.__demo && window.__demo.demos.length === 4", timeout=T)
    pg.select_option("#run-demo", "seed000-cycling")
    pg.click("#run-demo-load")
    pg.wait_for_function("window.__demo.plots.length === 4", timeout=T)
    pg.wait_for_function("window.__rc.state.validation && window.__rc.state.validation.valid === true",
                         timeout=T)


def test_the_cycling_demo_loads_validates_and_shows_figs_11_and_12(open_page, live_server, artifacts):  # noqa: F811
    figs = httpx.get(live_server + "/api/demos/seed000-cycling/figures", timeout=30).json()
    pg = open_page("/")
    load_cycling(pg)
    # the form holds the published leg with the pedal as the tracked point
    assert pg.input_value("#device") == "orthosis-2014"
    assert pg.input_value("#thigh_mm") == "385" and pg.input_value("#shank_mm") == "385"
    assert pg.input_value("#end_point") == "pedal" and pg.input_value("#pedal_offset_mm") == "70"
    assert pg.is_visible("#pedal-field")
    leg = pg.evaluate("window.__rc.state.leg")
    assert leg["end_point"] == "pedal" and leg["pedal_offset_mm"] == 70
    # the exercise validated is the demonstration's own circle (its start, direction, ramps)
    traj = pg.evaluate("window.__rc.state.validatedTrajectory")
    assert traj["center_mm"] == [650, 60] and traj["radius_mm"] == 140 and traj["cycles"] == 2
    assert traj["direction"] == "cw" and traj["start_angle_deg"] == 180 and traj["ramp_s"] == 1
    # "Over time" (the validator's) shows the angles and the lead screws
    titles = pg.eval_on_selector_all("#plots .plot", "ds => ds.map(d => d.dataset.plot)")
    assert "plot.angles" in titles and "plot.screws" in titles and "plot.screw_speeds" in titles
    # Figs. 11-12: four plots, drawn (a canvas each), of the figures' 801 samples
    assert pg.is_visible("#figs-panel")
    assert pg.eval_on_selector_all("#figs .plot", "ds => ds.map(d => d.dataset.plot)") == [
        "figs.angles", "figs.screws", "figs.rates", "figs.screw_speeds"]
    assert pg.eval_on_selector_all("#figs .plot canvas", "cs => cs.filter(c => c.width > 100).length") == 4
    n = pg.evaluate("window.__demo.plots.map(p => p.data[0].length)")
    assert n == [len(figs["t_s"])] * 4
    hip = pg.evaluate("window.__demo.plots[0].data[1]")
    assert max(hip) == pytest.approx(figs["ranges"]["hip_deg"][1], abs=1e-9)
    ranges = pg.inner_text("#figs-ranges")
    assert "24.3" in ranges and "69.3" in ranges and "-105.3" in ranges
    # the knee screw's limits are the device's, as the figures give them
    lo, hi = figs["limits"]["knee_screw_mm"]
    assert f"(limits {lo:g}…{hi:g})" in ranges, ranges
    assert "144.8" in pg.inner_text("#figs-note")
    for w, h in ((1440, 900), (1024, 768), (390, 844)):
        pg.set_viewport_size({"width": w, "height": h})
        pg.locator("#figs-panel").scroll_into_view_if_needed()
        pg.screenshot(path=str(artifacts / f"cycling-figs-{w}x{h}.png"))
        pg.locator("#end_point").scroll_into_view_if_needed()
        pg.screenshot(path=str(artifacts / f"cycling-form-{w}x{h}.png"))
    # another demonstration loads over it: the ankle again, its own circle, no figures
    pg.set_viewport_size({"width": 1440, "height": 900})
    pg.select_option("#run-demo", "seed001-subject-1")
    pg.click("#run-demo-load")
    pg.wait_for_function("window.__demo.plots.length === 0 && window.__rc.state.leg.thigh_mm === 440"
                         " && window.__rc.state.validatedTrajectory.radius_mm === 110", timeout=T)
    assert pg.evaluate("window.__rc.state.validation.valid") is True
    assert pg.input_value("#end_point") == "ankle" and not pg.is_visible("#pedal-field")
    assert not pg.is_visible("#figs-panel")


def test_in_chinese_the_cycling_demo_and_its_figures_are_in_chinese(open_page, artifacts):  # noqa: F811
    pg = open_page("/?lang=zh")
    load_cycling(pg)
    assert "蹬车" in pg.inner_text("#h-figs")
    assert "种子文献 000" in pg.eval_on_selector("#run-demo", "s => s.options[s.selectedIndex].textContent")
    assert "踏板" in pg.inner_text("#patient-panel")
    for w, h in ((1440, 900), (1024, 768), (390, 844)):
        pg.set_viewport_size({"width": w, "height": h})
        pg.locator("#figs-panel").scroll_into_view_if_needed()
        pg.screenshot(path=str(artifacts / f"cycling-figs-zh-{w}x{h}.png"))
        pg.locator("#end_point").scroll_into_view_if_needed()
        pg.screenshot(path=str(artifacts / f"cycling-form-zh-{w}x{h}.png"))


def test_a_pedal_offset_outside_the_ankle_height_range_is_refused_in_the_form(open_page):  # noqa: F811
    pg = open_page("/")
    pg.wait_for_function("window.__rc.state.ws !== null", timeout=T)
    pg.select_option("#device", "orthosis-2014")
    for field, value in (("thigh_mm", "385"), ("shank_mm", "385"), ("hip_min_deg", "0"),
                         ("hip_max_deg", "70"), ("knee_min_deg", "-130"), ("knee_max_deg", "-10")):
        pg.fill(f"#{field}", value)
    assert not pg.is_visible("#pedal-field")
    pg.select_option("#end_point", "pedal")
    assert pg.is_visible("#pedal-field")
    assert "60" in pg.inner_text("#range-pedal_offset_mm") and "90" in pg.inner_text("#range-pedal_offset_mm")
    pg.fill("#pedal_offset_mm", "95")
    pg.wait_for_function("document.querySelector('#err-pedal_offset_mm').textContent.length > 0", timeout=T)
    assert "90" in pg.inner_text("#err-pedal_offset_mm")
    pg.fill("#pedal_offset_mm", "70")
    pg.wait_for_function("document.querySelector('#err-pedal_offset_mm').textContent === ''", timeout=T)
    # the workspace is the pedal's: the outer arc's radius is that of the 455 mm crus
    pg.wait_for_function("window.__rc.state.leg && window.__rc.state.leg.pedal_offset_mm === 70", timeout=T)
    pg.wait_for_function("window.__rc.state.ws.arcs.find(a => a.name === 'S1').radius_mm > 835", timeout=T)
    # llr-ro-2018 gives no ankle height: the pedal cannot be chosen there
    pg.select_option("#device", "llr-ro-2018")
    assert pg.input_value("#end_point") == "ankle"
    assert pg.eval_on_selector("#end_point option[value=pedal]", "o => o.disabled") is True
