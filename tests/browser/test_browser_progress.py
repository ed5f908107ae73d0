"""The records page's assessments and progress view (static/js/console/progress.js) in a real browser,
against a known stored record (tests/records_data.py): every plotted point is where its
stored value puts it on the plot's axes (read back from the SVG's geometry), and an
assessment entered on the page proposes limits that apply only when accepted with a
reason.  Screenshots at 1440x900, 1024x768 and 390x844 go to artifacts/
(``progress-<w>x<h>.png``)."""

from __future__ import annotations

import pytest

from tests.records_data import seed

pytestmark = [pytest.mark.browser, pytest.mark.xdist_group("browser")]

T = 60_000  # ms
SIZES = [(1440, 900), (1024, 768), (390, 844)]


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    from app.main import create_app
    from app.settings import Settings
    from tests.conftest import serve_in_thread

    app = create_app(Settings(data_dir=tmp_path_factory.mktemp("progress-page"), enable_viewer=False))
    ids = seed(app.state.store)
    with serve_in_thread(app) as base:
        yield base, ids, app
    app.state.store.close()


@pytest.fixture()
def page(browser, server):
    made = []

    def go(width=1440, height=900, lang=None):
        base, ids, _ = server
        ctx = browser.new_context(viewport={"width": width, "height": height})
        pg = ctx.new_page()
        errors: list[str] = []
        pg.on("pageerror", lambda e: errors.append(str(e)))
        pg.goto(base + "/" + (f"?lang={lang}" if lang else ""))
        pid = ids["patient"]
        pg.wait_for_selector(f"#patient-select option[value='{pid}']", state="attached", timeout=T)
        pg.select_option("#patient-select", str(pid))
        pg.wait_for_function(f"document.getElementById('progress-panel').dataset.patient === '{pid}'",
                             timeout=T)
        made.append((ctx, errors))
        return pg

    yield go
    for ctx, errors in made:
        ctx.close()
        assert not errors, errors


# each marker: its series, date, value and the centre of its drawn shape (SVG user units),
# with its plot's axis mapping
POINTS_JS = """(id) => {
  const svg = document.querySelector('#' + id + ' svg');
  if (!svg) return null;
  const d = svg.dataset;
  const axis = {x0: +d.x0, x1: +d.x1, y0: +d.y0, y1: +d.y1, left: +d.left, right: +d.right,
                top: +d.top, bottom: +d.bottom};
  const pts = [...svg.querySelectorAll('.pt')].map(m => {
    const b = m.getBBox();
    return {series: m.dataset.series, date: m.dataset.date, value: +m.dataset.value,
            cx: b.x + b.width / 2, cy: b.y + b.height / 2, shape: m.tagName};
  });
  const caption = document.querySelector('#' + id + ' figcaption').textContent;
  const ticks = [...svg.querySelectorAll('text.tick')].map(t => t.textContent);
  return {axis, pts, caption, ticks};
}"""


def _day_ms(iso: str) -> float:
    from datetime import UTC, datetime

    return datetime.fromisoformat(iso).replace(tzinfo=UTC).timestamp() * 1000


def _check_plot(pg, plot_id, expected: dict[str, list[tuple[str, float]]], unit: str):
    got = pg.evaluate(POINTS_JS, plot_id)
    assert got is not None, plot_id
    assert got["caption"].endswith(f"({unit})"), got["caption"]
    a = got["axis"]
    # the y ticks are numbers spanning the axis
    ticks = [float(t) for t in got["ticks"] if not t[:4].isdigit() or "-" not in t]
    assert min(ticks) == a["y0"] and max(ticks) == a["y1"]
    seen = {}
    for p in got["pts"]:
        seen.setdefault(p["series"], []).append((p["date"], p["value"]))
        # where the stored value must be drawn, from the axis mapping alone
        x = a["left"] + (_day_ms(p["date"]) - a["x0"]) / (a["x1"] - a["x0"]) * (a["right"] - a["left"])
        y = a["bottom"] - (p["value"] - a["y0"]) / (a["y1"] - a["y0"]) * (a["bottom"] - a["top"])
        # marker centres: exact for circles, squares, diamonds; a triangle's box is 0.5 low
        tol = 0.6 if p["shape"] == "polygon" else 0.02
        assert abs(p["cx"] - x) <= tol and abs(p["cy"] - y) <= tol, (plot_id, p, x, y)
        assert a["top"] - 0.01 <= p["cy"] <= a["bottom"] + 0.01
    want = {k: sorted(v) for k, v in expected.items() if v}
    assert {k: sorted(v) for k, v in seen.items()} == want, plot_id   # data-value: the JS number, exactly


def test_every_plotted_point_is_the_stored_value_at_its_date(page, server):
    import httpx

    base, ids, _ = server
    pg = page()
    pr = httpx.get(f"{base}/api/patients/{ids['patient']}/progress", timeout=30).json()
    rd = lambda k: [(r["date"], r["readings"][k]) for r in pr["rom"] if k in r["readings"]]  # noqa: E731
    _check_plot(pg, "plot-rom", {"hip flexion": rd("hip_flexion_deg"), "knee flexion": rd("knee_flexion_deg"),
                                 "knee extension": rd("knee_extension_deg")}, "deg")
    _check_plot(pg, "plot-area", {"workspace area": [(r["date"], r["workspace_area_mm2"] / 100)
                                                     for r in pr["rom"]]}, "cm²")
    ex = lambda m: [(e["date"], e["size_mm"]) for e in pr["exercises"] if e["measure"] == m]  # noqa: E731
    _check_plot(pg, "plot-exercise", {"circle radius": ex("radius"), "line length": ex("length")}, "mm")
    _check_plot(pg, "plot-sessions", {"sessions": [(s["date"], s["count"]) for s in pr["sessions"]]}, "count")
    minutes = [(s["date"], s["duration_s"] / 60) for s in pr["sessions"]]
    _check_plot(pg, "plot-duration", {"duration": minutes}, "min")
    tr = lambda k: [(t["date"], t[k]) for t in pr["tracking"]]  # noqa: E731
    _check_plot(pg, "plot-tracking", {"hip max": tr("hip_max_abs_deg"), "knee max": tr("knee_max_abs_deg"),
                                      "hip RMS": tr("hip_rms_deg"), "knee RMS": tr("knee_rms_deg")}, "deg")
    _check_plot(pg, "plot-fm", {"Fugl-Meyer LE": [(s["date"], s["score"]) for s in pr["scores"]
                                                  if s["kind"] == "fugl-meyer-le"]}, "points of 34")
    _check_plot(pg, "plot-tests", {"Berg balance": [(s["date"], 100 * s["score"] / s["max"])
                                                    for s in pr["scores"] if s["kind"] == "scored-test"]},
                "% of the test's maximum")
    # the numbers are the stored ones (records_data), not only consistent with REST
    assert sorted(v for _, v in rd("knee_flexion_deg")) == [100.0, 115.0]
    assert [n for _, n in [(s["date"], s["count"]) for s in pr["sessions"]]] == [2, 1, 2]


def test_a_rom_entered_on_the_page_proposes_limits_applied_only_when_accepted(page, server, artifacts):
    import httpx

    base, ids, _ = server
    pid = ids["patient"]
    before = httpx.get(f"{base}/api/patients/{pid}", timeout=30).json()
    pg = page()
    # only the chosen kind's fields show
    shown = "(k) => document.getElementById('as-fields-' + k).getBoundingClientRect().height > 0"
    assert [pg.evaluate(shown, k) for k in ("rom", "fugl-meyer-le", "scored-test")] == [True, False, False]
    pg.select_option("#as-kind", "fugl-meyer-le")
    assert [pg.evaluate(shown, k) for k in ("rom", "fugl-meyer-le", "scored-test")] == [False, True, False]
    pg.select_option("#as-kind", "rom")
    pg.fill("#as-date", "2025-04-20")
    pg.select_option("#as-source", "goniometer")
    pg.fill("#as-hip_flexion_deg", "85")      # beyond the orthosis's 70: clipped
    pg.fill("#as-knee_flexion_deg", "118")
    pg.fill("#as-knee_extension_deg", "-12")
    pg.click("#as-add")
    pg.wait_for_selector(".proposal .accept", timeout=T)
    pg.wait_for_selector(".proposal .ws-after", timeout=T)   # the outlines before/after drawn
    assert "0..70 deg" in pg.text_content(".proposal .clipped")
    assert pg.text_content(".proposal td.after[data-joint='knee']").replace("−", "-") == "-118.0 … -12.0°"
    # nothing applied yet
    assert httpx.get(f"{base}/api/patients/{pid}", timeout=30).json()["leg"] == before["leg"]
    for w, h in SIZES:
        pg.set_viewport_size({"width": w, "height": h})
        pg.locator("#progress-panel").scroll_into_view_if_needed()
        pg.wait_for_timeout(200)
        widths = pg.evaluate("[document.documentElement.scrollWidth, window.innerWidth]")
        assert widths[0] <= widths[1], (w, widths)
        pg.screenshot(path=str(artifacts / f"progress-{w}x{h}.png"), full_page=False)
        pg.locator(".proposal").first.screenshot(path=str(artifacts / f"progress-proposal-{w}x{h}.png"))
        pg.locator("#progress-plots").screenshot(path=str(artifacts / f"progress-plots-{w}x{h}.png"))
    pg.set_viewport_size({"width": 1440, "height": 900})
    # accepting without a reason is refused on the page; with one it applies
    pg.click(".proposal .accept")
    assert "reason" in pg.text_content("#assess-msg")
    assert httpx.get(f"{base}/api/patients/{pid}", timeout=30).json()["leg"] == before["leg"]
    pg.fill(".proposal input", "goniometer before session 6")
    pg.click(".proposal .accept")
    pg.wait_for_function("document.getElementById('assess-msg').textContent.includes('applied')", timeout=T)
    after = httpx.get(f"{base}/api/patients/{pid}", timeout=30).json()
    assert {k: after["leg"][k] for k in ("hip_min_deg", "hip_max_deg", "knee_min_deg", "knee_max_deg")} == {
        "hip_min_deg": before["leg"]["hip_min_deg"], "hip_max_deg": 70.0, "knee_min_deg": -118.0,
        "knee_max_deg": -12.0}
    trail = httpx.get(f"{base}/api/patients/{pid}/audit", timeout=30).json()
    assert trail[-1]["action"] == "assessment.accept" and trail[-1]["reason"] == "goniometer before session 6"
    # the form shows the new limits (the patient was reloaded)
    pg.wait_for_function("document.getElementById('knee_min_deg').value === '-118'", timeout=T)


def test_axe_core_finds_no_serious_or_critical_violation_with_the_progress_view_open(page):
    from axe_playwright_python.sync_playwright import Axe

    pg = page()
    pg.wait_for_selector("#plot-rom svg", timeout=T)
    result = Axe().run(pg, context="#progress-panel").response
    bad = [(v["id"], v["impact"], [n["target"] for n in v["nodes"][:3]]) for v in result["violations"]
           if v["impact"] in ("serious", "critical")]
    assert len(result["passes"]) > 5  # axe ran its rules on the panel
    assert bad == [], bad


def test_the_progress_view_in_chinese_shows_no_english_word(page, artifacts):
    """Every visible text, option, tooltip and label of the panel in Chinese, with a ROM
    proposal open; the stored data (a test named "Berg balance", the device id) and proper
    names (Fugl-Meyer, FHIR) are the only Latin words allowed."""
    from tests.browser.test_browser_i18n import ALLOWED, ENGLISH_JS

    panel_js = ENGLISH_JS.replace("document.createTreeWalker(document.body",
                                  "document.createTreeWalker(document.getElementById('progress-panel')") \
        .replace('document.querySelectorAll("[placeholder]',
                 'document.getElementById("progress-panel").querySelectorAll("[placeholder]') \
        .replace('check(document.title, "title");', "")
    allowed = [*ALLOWED, "Fugl-Meyer", "Fugl", "Meyer", "FHIR", "Berg", "balance", "cm²", "min",
               # stored data, not the page's words: the single user's name and the reason an
               # earlier test typed when it accepted a proposal
               "local", "goniometer", "before", "session"]
    for w, h in SIZES:
        pg = page(w, h, lang="zh")
        pg.wait_for_selector("#plot-rom svg", timeout=T)
        assert pg.get_attribute("html", "lang") == "zh-CN"
        assert pg.evaluate("[...window.__i18n.missing]") == []
        found = pg.evaluate(panel_js, allowed)
        assert found == [], found
        assert "关节活动度" in pg.inner_text("#progress-panel")
        pg.locator("#progress-panel").scroll_into_view_if_needed()
        pg.screenshot(path=str(artifacts / f"progress-zh-{w}x{h}.png"))
        assert pg.evaluate("document.documentElement.scrollWidth <= window.innerWidth")
