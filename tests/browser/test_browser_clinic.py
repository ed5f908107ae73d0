"""The console for the clinic (issue 14) in a real browser: the layout at a desktop, a
tablet and a phone, one line per failed check, plain errors, the comfort headroom, and
axe-core on every page.

Screenshots of every page at every size go to artifacts/ (``layout-<page>-<w>x<h>.png``).
The 3D views are switched off (their software WebGL only slows a busy machine down; the
viewer tests cover them)."""

from __future__ import annotations

import pytest

from tests.browser.test_browser import halt_all

pytestmark = [pytest.mark.browser, pytest.mark.xdist_group("browser")]

T = 60_000  # ms
PAGES = {"console": "/", "mechanism": "/static/mechanism.html", "ankle": "/static/ankle.html"}
SIZES = [(1440, 900), (1024, 768), (390, 844)]
READY = {"console": "#arc-S1", "mechanism": "#plot-hip-torque canvas", "ankle": "#kmap"}


@pytest.fixture()
def open_page(browser, live_server):
    """``open_page(name, width, height)`` -> that page, loaded, its 3D views off (with
    ``blank_viewer=True`` the 3D frames stay in the page, showing an empty page: their size
    and place without the software WebGL)."""
    made = []

    def go(name: str, width: int = 1440, height: int = 900, blank_viewer: bool = False):
        ctx = browser.new_context(viewport={"width": width, "height": height})
        pg = ctx.new_page()
        errors: list[str] = []
        pg.on("pageerror", lambda e: errors.append(str(e)))
        for pattern in ("**/viewer/**", "**/ankle-viewer/**"):
            if blank_viewer:
                pg.route(pattern, lambda route: route.fulfill(
                    status=200, content_type="text/html", body="<!doctype html><title>3D</title>"))
            else:
                pg.route(pattern, lambda route: route.fulfill(status=503, body="off"))
        pg.goto(live_server + PAGES[name])
        pg.wait_for_selector(READY[name], timeout=T)
        pg.wait_for_load_state("networkidle")
        made.append((ctx, errors))
        return pg

    yield go
    for ctx, _ in made:
        ctx.close()
    halt_all(live_server)
    for _, errors in made:
        assert not errors, errors


# What does not fit: controls whose shown text is wider than their box (a select cannot
# wrap, so a long option is cut), measured with the control's own font.
CLIPPED_JS = """() => {
  const ctx = document.createElement('canvas').getContext('2d');
  const out = [];
  const sel = 'select, input[type=number], input[type=text], input:not([type])';
  for (const el of document.querySelectorAll(sel)) {
    if (!el.offsetParent) continue;
    const cs = getComputedStyle(el);
    const text = el.tagName === 'SELECT' ? (el.selectedOptions[0] || {}).text || '' : el.value;
    if (!text) continue;
    ctx.font = `${cs.fontStyle} ${cs.fontWeight} ${cs.fontSize} ${cs.fontFamily}`;
    const arrow = el.tagName === 'SELECT' ? 18 : 0;  // the drop-down arrow
    const room = el.clientWidth - parseFloat(cs.paddingLeft) - parseFloat(cs.paddingRight) - arrow;
    const need = ctx.measureText(text).width;
    if (need > room + 0.5)
      out.push(`${el.id || el.name}: "${text}" needs ${need.toFixed(0)} px, has ${room.toFixed(0)}`);
  }
  return out;
}"""


@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
@pytest.mark.parametrize("name", list(PAGES))
def test_no_page_scrolls_sideways_or_clips_a_control_at_desktop_tablet_and_phone_sizes(
        open_page, artifacts, name, size):
    pg = open_page(name, *size)
    widths = pg.evaluate("[document.documentElement.scrollWidth, window.innerWidth]")
    wide = pg.evaluate("""() => [...document.querySelectorAll('body *')]
        .filter(e => !e.closest('svg') && e.getBoundingClientRect().right > window.innerWidth + 1)
        .slice(0, 5).map(e => `${e.tagName.toLowerCase()}#${e.id}.${e.className}`)""")
    pg.screenshot(path=str(artifacts / f"layout-{name}-{size[0]}x{size[1]}.png"))
    assert widths[0] <= widths[1], (widths, wide)
    assert pg.evaluate(CLIPPED_JS) == []
    bar = pg.locator("#run-bar").bounding_box()
    assert bar and bar["y"] >= 0 and bar["y"] + bar["height"] <= size[1]


def inside_viewport(pg, selector: str, height: int) -> bool:
    box = pg.locator(selector).bounding_box()
    return bool(box) and box["y"] >= 0 and box["y"] + box["height"] <= height and box["x"] >= 0


def test_at_1024x768_patient_workspace_validate_play_and_run_bar_are_on_one_screen(open_page, artifacts):
    pg = open_page("console", 1024, 768)
    pg.wait_for_selector("#patient-select", timeout=T)
    assert pg.evaluate("window.scrollY") == 0
    for sel in ("#run-bar", "#patient-select", "#ws", "#mode-circle", "#time-value", "#validate", "#play"):
        assert inside_viewport(pg, sel, 768), sel
    # a failed validation fills the checklist: Play stays on the screen above it
    pg.fill("#time-value", "1")
    pg.click("#validate")
    pg.wait_for_selector("#checklist li.bad", timeout=T)
    pg.screenshot(path=str(artifacts / "layout-console-1024x768-failed.png"))
    for sel in ("#ws", "#validate", "#verdict", "#play", "#stop"):
        assert inside_viewport(pg, sel, 768), sel


BOXES = """(ids) => Object.fromEntries(ids.map((id) => {
  const r = document.getElementById(id).getBoundingClientRect();
  return [id, { top: r.top + scrollY, bottom: r.bottom + scrollY, left: r.left, right: r.right }];
}))"""
PANELS = ["patient-panel", "workspace-panel", "viewer-panel", "run-panel", "device-run-panel"]


@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
def test_on_a_phone_the_3d_view_comes_right_after_the_workspace_and_elsewhere_stays_below(
        open_page, artifacts, size):
    w, h = size
    pg = open_page("console", w, h)
    b = pg.evaluate(BOXES, PANELS)
    ws, view = b["workspace-panel"], b["viewer-panel"]
    if w <= 800:
        # one column: the 3D view directly under the workspace plot, before the exercise
        gap = view["top"] - ws["bottom"]
        assert 0 <= gap <= 16, (gap, b)
        assert view["bottom"] <= b["run-panel"]["top"] and view["bottom"] <= b["device-run-panel"]["top"], b
        assert b["patient-panel"]["bottom"] <= ws["top"], b  # the patient first, as before
        pg.evaluate("document.getElementById('viewer-panel').scrollIntoView({ block: 'start' })")
        pg.screenshot(path=str(artifacts / f"layout-console-3d-{w}x{h}.png"))
    elif w >= 1400:
        # a wide screen: the 3D view beside the workspace, before the run on the device
        assert view["left"] >= ws["right"] and view["top"] < ws["bottom"], b
        assert view["right"] <= b["run-panel"]["left"] and view["bottom"] <= b["device-run-panel"]["top"], b
    else:
        # a tablet or a narrow desktop: as before, the 3D view after the run panel, across the page
        assert view["top"] >= b["device-run-panel"]["bottom"] and view["top"] >= b["run-panel"]["bottom"], b
    assert view["left"] >= 0 and view["right"] <= w, b


@pytest.mark.parametrize("size", [(1440, 900), (1920, 1080)], ids=lambda s: f"{s[0]}x{s[1]}")
def test_on_a_wide_screen_the_3d_view_stands_beside_the_workspace_plot_on_the_first_screen(
        open_page, artifacts, size):
    w, h = size
    pg = open_page("console", w, h, blank_viewer=True)
    pg.wait_for_function("document.getElementById('viewer').src.endsWith('/viewer/')", timeout=T)
    pg.wait_for_selector("#patient-select", timeout=T)
    pg.screenshot(path=str(artifacts / f"layout-console-3d-{w}x{h}.png"))
    assert pg.evaluate("[document.documentElement.scrollWidth, window.innerWidth, scrollY]") == [w, w, 0]
    plot, view = pg.locator("#ws").bounding_box(), pg.locator("#viewer").bounding_box()
    assert plot and view
    # side by side: their heights overlap, their boxes do not, the 3D view to the right
    assert view["y"] < plot["y"] + plot["height"] and plot["y"] < view["y"] + view["height"], (plot, view)
    assert view["x"] >= plot["x"] + plot["width"], (plot, view)
    # both large enough to read, both whole on the first screen
    assert plot["width"] >= 380 and plot["height"] >= 300, plot
    assert view["width"] >= 380 and view["height"] >= 300, view
    for sel in ("#ws", "#viewer"):
        assert inside_viewport(pg, sel, h), sel
    # the patient's form and the exercise's controls stay on the first screen too
    for sel in ("#run-bar", "#patient-select", "#device", "#thigh_mm", "#mode-circle",
                "#time-value", "#fastest", "#validate", "#play"):
        assert inside_viewport(pg, sel, h), sel


def test_the_radius_control_never_shows_a_disabled_slider_at_its_left_end(open_page):
    pg = open_page("console", 1440, 900)
    # the largest circle is one size: no slider, its radius said in words
    assert pg.locator("#circle-radius").is_hidden()
    r = pg.evaluate("window.__rc.state.circles.largest.radius_mm")
    assert f"{r:.1f} mm" in pg.inner_text("#circle-radius-one")
    # a domain of several sizes: the slider, at the largest, showing the largest
    name = pg.evaluate("Object.entries(window.__rc.state.circles.domains).find(([n, l]) => l.length > 1)[0]")
    pg.select_option("#circle-domain", name)
    sl = pg.locator("#circle-radius")
    assert sl.is_visible() and sl.is_enabled()
    assert sl.input_value() == sl.get_attribute("max") != "0"
    biggest = pg.evaluate(f"Math.max(...window.__rc.state.circles.domains['{name}'].map(c => c.radius_mm))")
    assert pg.inner_text("#circle-radius-out") == f"{biggest:.1f} mm"


def worst_of(v: dict, check: str) -> dict:
    """The violation at a check's worst, found here from the list (the largest share of
    its limit), to compare with what the page says."""
    mine = [x for x in v["violations"] if x["check"] == check and x["value"] is not None]
    return max(mine, key=lambda x: x["value"] / x["limit"])


def test_a_failed_check_reads_the_same_in_the_banner_and_the_checklist(open_page):
    pg = open_page("console", 1440, 900)
    pg.fill("#time-value", "1")  # the largest circle in 1 s: far too fast
    pg.click("#validate")
    pg.wait_for_selector("#checklist li.bad", timeout=T)
    v = pg.evaluate("window.__rc.state.validation")
    banner = pg.inner_text("#verdict")
    failed = pg.eval_on_selector_all("#checklist li.bad", "els => els.map(e => [e.dataset.check, "
                                     "e.dataset.line, e.querySelector('.detail').textContent])")
    assert {"joint_speed", "joint_acceleration"} <= {f[0] for f in failed}
    for name, line, detail in failed:
        assert line == detail and line in banner, (line, detail, banner)
        w = worst_of(v, name)
        check = next(c for c in v["checks"] if c["name"] == name)
        # the check's own worst is that violation: one joint, one value, one limit
        assert check["joint"] == w["joint"] and check["worst"] == pytest.approx(w["value"], rel=1e-9)
        d = 0 if name == "joint_acceleration" else 1
        assert line.startswith(w["joint"].capitalize())
        assert f"{w['value']:.{d}f}" in line and f"limit {w['limit']:.0f}" in line
        assert f"t = {w['t_s']:.2f} s" in line
        assert f"{w['value'] - w['limit']:.{d}f}" in line and f"{100 * w['value'] / w['limit']:.0f} %" in line
        # the server's summary tells the same story (REST clients read it)
        assert f"{w['joint']} " in check["summary"] and f"{w['value']:.1f}" in check["summary"]


def test_typed_text_is_never_coerced_and_each_error_says_the_allowed_range(open_page):
    pg = open_page("console", 1440, 900)
    pg.fill("#shank_mm", "3x0")  # a number input would have dropped the x: 30
    pg.wait_for_function("document.getElementById('err-shank_mm').textContent !== ''")
    assert pg.inner_text("#err-shank_mm") == "Shank length must be a number (you typed “3x0”)."
    assert pg.get_attribute("#shank_mm", "aria-invalid") == "true"
    assert pg.evaluate("window.__rc.state.leg.shank_mm") == 330  # the last valid leg, not 30
    assert "stale" in (pg.get_attribute("#ws", "class") or "")
    pg.fill("#shank_mm", "600")
    assert pg.inner_text("#err-shank_mm") == "Shank length must be between 300 and 450 mm (you entered 600)."
    assert "300–450 mm" in pg.inner_text("#range-shank_mm")
    pg.fill("#shank_mm", "330")
    pg.wait_for_function("!(document.getElementById('ws').getAttribute('class') || '').includes('stale')")
    # a period of 0: the real allowed range, said at the field, and nothing is sent
    sent: list[str] = []
    pg.on("request", lambda r: sent.append(r.url) if "/api/validate" in r.url else None)
    pg.fill("#time-value", "0")
    pg.click("#validate")
    assert pg.inner_text("#err-time") == "Period must be between 0.1 and 3600 s (you entered 0)."
    assert "0.1–3600 s" in pg.inner_text("#range-time")
    pg.fill("#time-value", "2O")  # a letter O for a zero
    pg.click("#validate")
    assert pg.inner_text("#err-time") == "Period must be a number (you typed “2O”)."
    pg.fill("#cycles", "1.5")
    pg.click("#validate")
    assert "Cycles must be a whole number between 1 and 1000" in pg.inner_text("#err-cycles")
    assert sent == []


def test_the_servers_refusals_are_shown_as_sentences_by_their_field_never_raw(open_page):
    pg = open_page("console", 1440, 900)
    # the server's own 422s (a period of 0, a patient limit above the schema's bound, a
    # shank outside the device, a minimum above its maximum), turned into sentences
    said = pg.evaluate("""async () => {
      const { plainErrors } = await import('/static/js/lib/messages.js');
      const leg = { ...window.__rc.state.leg, shank_mm: 600, hip_min_deg: 75 };
      const body = { leg, device: 'llr-ro-2018', limits: { knee_max_speed_dps: 20000 },
        trajectory: { kind: 'circle', center_mm: [569, 161], radius_mm: 100, period_s: 0 } };
      const out = [];
      const slower = { ...body, limits: undefined, trajectory: { ...body.trajectory, period_s: 10 } };
      for (const b of [body, slower]) {
        const r = await fetch('/api/validate', { method: 'POST', body: JSON.stringify(b),
                                                 headers: { 'content-type': 'application/json' } });
        out.push([r.status, plainErrors(await r.json())]);
      }
      return out;
    }""")
    assert [s for s, _ in said] == [422, 422]
    sentences = said[0][1] + said[1][1]
    for raw in ("should", "Input", "pattern", "limits.", "trajectory.", "leg."):
        assert not any(raw in s for s in sentences), (raw, sentences)
    assert "Period must be between 0.1 and 3600 s (you entered 0 s)." in sentences
    assert ("Knee speed limit must be more than 0 and at most 10000 deg/s "
            "(you entered 20000 deg/s).") in sentences
    assert any(s.startswith("Shank length must be between 300 and 450 mm") for s in sentences), sentences
    # in the page: a patient code the server refuses, said in words at Records
    pg.wait_for_selector("#patient-code", timeout=T)
    pg.fill("#patient-code", "P 14")
    pg.click("#patient-create")
    pg.wait_for_function("document.getElementById('patient-msg').textContent !== ''")
    msg = pg.inner_text("#patient-msg")
    assert "Patient code may hold only letters, digits" in msg and "“P 14”" in msg
    assert "should match" not in msg and "^[" not in msg


def rom_clearance_deg(v: dict, leg: dict) -> float:
    """The least distance (deg) of the sampled motion to an end of the patient's range of
    motion, from the samples alone (no code shared with the validator)."""
    s = v["samples"]
    return min(min(h - leg["hip_min_deg"], leg["hip_max_deg"] - h, k - leg["knee_min_deg"],
                   leg["knee_max_deg"] - k) for h, k in zip(s["hip_deg"], s["knee_deg"], strict=True))


def test_the_comfort_headroom_keeps_the_largest_circle_off_the_rom_and_fastest_safe_off_the_limits(
        open_page):
    pg = open_page("console", 1440, 900)
    assert pg.input_value("#lim-margin_deg") == "5" and pg.input_value("#comfort-pct") == "80"
    assert "5.0 deg inside each end of the range of motion" in pg.inner_text("#comfort-note")
    leg = pg.evaluate("window.__rc.state.leg")
    pg.fill("#time-value", "20")
    pg.click("#validate")
    pg.wait_for_selector("#checklist li[data-check='workspace']", timeout=T)
    v = pg.evaluate("window.__rc.state.validation")
    assert v["valid"] and rom_clearance_deg(v, leg) >= 5.0 - 1e-6
    ws_line = pg.inner_text("#checklist li[data-check='workspace']")
    assert "5.0 deg or more inside the patient's range of motion (comfort margin 5.0 deg)" in ws_line
    # Fastest safe leaves 20 % of every device speed limit unused, and says how much it uses
    pg.click("#fastest")
    pg.wait_for_function("window.__rc.state.validatedTrajectory.period_s !== 20", timeout=T)
    assert "Safe to run" in pg.inner_text("#verdict")
    v = pg.evaluate("window.__rc.state.validation")
    dev = pg.evaluate("window.__rc.state.device.joints")
    for j in ("hip", "knee"):
        peak = max(abs(x) for x in v["samples"][f"{j}_dps"])
        assert peak <= 0.8 * dev[j]["max_speed_dps"]["value"] * (1 + 1e-6), (j, peak)
    speed = next(c for c in v["checks"] if c["name"] == "joint_speed")
    pct = round(100 * speed["worst"] / dev[speed["joint"]]["max_speed_dps"]["value"])
    line = pg.inner_text("#checklist li[data-check='joint_speed']")
    assert f"uses {pct} % of the {speed['joint']} speed limit" in line and pct <= 80
    # the headroom is adjustable, and 0 is allowed: then the circle may touch the ROM
    pg.click("#limits-box summary")
    pg.fill("#lim-margin_deg", "0")
    pg.fill("#comfort-pct", "100")
    pg.wait_for_function("window.__rc.state.planMargin === 0")
    pg.fill("#time-value", "20")
    pg.click("#validate")
    pg.wait_for_function("window.__rc.state.validation"
                         " && window.__rc.state.validation.limits.margin_deg === 0")
    v = pg.evaluate("window.__rc.state.validation")
    assert v["valid"] and rom_clearance_deg(v, leg) < 1.0  # the largest circle touches the ROM
    assert pg.inner_text("#err-lim-margin_deg") == "" and pg.inner_text("#err-comfort-pct") == ""


@pytest.mark.parametrize("name", list(PAGES))
def test_axe_core_finds_no_serious_or_critical_violation_on_any_page(open_page, name):
    from axe_playwright_python.sync_playwright import Axe

    pg = open_page(name, 1440, 900)
    result = Axe().run(pg).response
    bad = [(v["id"], v["impact"], [n["target"] for n in v["nodes"][:3]]) for v in result["violations"]
           if v["impact"] in ("serious", "critical")]
    assert len(result["passes"]) > 20  # axe ran its rules on this page
    assert bad == [], bad


def test_the_mode_tabs_follow_the_arrow_keys_and_a_skip_link_leads_to_the_workspace(open_page):
    pg = open_page("console", 1440, 900)
    pg.keyboard.press("Tab")
    assert pg.evaluate("document.activeElement.className") == "skip-link"
    assert pg.locator(".skip-link").bounding_box()["y"] >= 0  # shown when focused
    assert pg.get_attribute(".skip-link", "href") == "#workspace-panel"
    pg.focus("#mode-circle")
    pg.keyboard.press("ArrowRight")
    assert pg.evaluate("document.activeElement.id") == "mode-line"
    assert pg.get_attribute("#mode-line", "aria-selected") == "true" and pg.is_visible("#line-tools")
    pg.keyboard.press("ArrowRight")
    assert pg.evaluate("window.__rc.state.mode") == "draw"
    pg.keyboard.press("ArrowRight")  # wraps round
    assert pg.evaluate("document.activeElement.id") == "mode-circle"
    pg.keyboard.press("ArrowLeft")
    assert pg.evaluate("window.__rc.state.mode") == "draw"
    # one tab stop for the three tabs: the chosen one
    assert pg.eval_on_selector_all(".modes button", "bs => bs.map(b => b.tabIndex)") == [-1, -1, 0]
