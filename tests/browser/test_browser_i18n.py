"""The pages in Chinese (issue 14 item 8): switched in the header, remembered over a reload,
<html lang> set, and no English word left in any visible text, placeholder, title or
aria-label (units, numbers, codes, device ids and a short list of proper names allowed);
axe-core in Chinese too.  Screenshots: artifacts/i18n-<page>-<lang>-<w>x<h>.png."""

# ruff: noqa: E501 (the page-side walk is JavaScript)
from __future__ import annotations

import pytest

from tests.browser.test_browser import halt_all

pytestmark = [pytest.mark.browser, pytest.mark.xdist_group("browser")]

T = 60_000
PAGES = {"console": ("/", "#arc-S1"), "login": ("/static/login.html", "#login-form"),
         "ankle": ("/static/ankle.html", "#kmap"), "mechanism": ("/static/mechanism.html", "#plot-hip-torque canvas")}
SIZES = [(1440, 900), (1024, 768), (390, 844)]

# what may stay in Latin letters in Chinese: units, file formats, keys, and proper names
ALLOWED = ["mm", "cm", "deg", "kg", "Hz", "N", "m", "s", "t", "x", "y", "r", "CSV", "JSON", "PDF", "Esc",
           "Enter", "Ctrl", "Backspace", "English", "LLR-Ro", "LLR", "Ro", "ROS", "ESCM", "d_LS2", "RMS",
           # the validator's check names, shown to engineers in the checks' tooltips
           "workspace", "singularity", "continuity",
           # the mechanisms' engineering symbols (issue 14: the studio and the trainer keep them):
           # the ankle trainer's limb types, seed 003's rotation matrices, the optimiser's name
           "RRR", "P-S-S", "Rx", "Ry", "PSO"]

# every English word a user can see or hear: text nodes of visible elements, the options of
# visible selects, and placeholder / title / aria-label / alt of visible elements
ENGLISH_JS = """(allowed) => {
  const ok = new Set(allowed);
  const out = [];
  const seen = (el) => el && (el.checkVisibility ? el.checkVisibility({ checkVisibilityCSS: true }) : !!el.offsetParent);
  const check = (text, where) => {
    for (const tok of String(text).split(/[^A-Za-z0-9_'’-]+/)) {
      const w = tok.replace(/^[-'’]+|[-'’]+$/g, "");
      if (!/^[A-Za-z][A-Za-z'’-]*[A-Za-z]$/.test(w)) continue;  // numbers, ids (S1, O12, joint_speed), single letters
      if (ok.has(w)) continue;
      out.push(`${where}: ${w} in “${String(text).trim().slice(0, 80)}”`);
    }
  };
  const name = (el) => el.id ? "#" + el.id : el.tagName.toLowerCase() + (el.className && typeof el.className === "string" ? "." + el.className.split(" ")[0] : "");
  const walk = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT);
  for (let n; (n = walk.nextNode());) {
    const el = n.parentElement;
    if (!el || ["SCRIPT", "STYLE", "NOSCRIPT"].includes(el.tagName) || !n.textContent.trim()) continue;
    if (el.tagName === "OPTION" || el.closest("option")) {
      const sel = el.closest("select");
      if (seen(sel) && !el.closest("option").hidden) check(n.textContent, name(sel) + " option");
      continue;
    }
    if (el.closest("svg title") ? seen(el.closest("svg")) : seen(el)) check(n.textContent, name(el));
  }
  for (const el of document.querySelectorAll("[placeholder], [title], [aria-label], [alt]")) {
    if (!seen(el) || el.tagName === "IFRAME" && false) continue;
    for (const a of ["placeholder", "title", "aria-label", "alt"]) if (el.getAttribute(a)) check(el.getAttribute(a), `${name(el)}[${a}]`);
  }
  check(document.title, "title");
  return out;
}"""


@pytest.fixture()
def open_zh(browser, live_server):
    made = []

    def go(name: str, width: int = 1440, height: int = 900, lang: str | None = "zh"):
        ctx = browser.new_context(viewport={"width": width, "height": height})
        pg = ctx.new_page()
        errors: list[str] = []
        pg.on("pageerror", lambda e: errors.append(str(e)))
        for pattern in ("**/viewer/**", "**/ankle-viewer/**"):
            pg.route(pattern, lambda route: route.fulfill(status=503, body="off"))
        path, ready = PAGES[name]
        pg.goto(live_server + path + (f"?lang={lang}" if lang else ""))
        pg.wait_for_selector(ready, timeout=T)
        pg.wait_for_load_state("networkidle")
        made.append((ctx, errors))
        return pg

    yield go
    for ctx, _ in made:
        ctx.close()
    halt_all(live_server)
    for _, errors in made:
        assert not errors, errors


def english_words(pg) -> list[str]:
    assert pg.evaluate("[...window.__i18n.missing]") == []  # no key asked for that no catalogue holds
    found = pg.evaluate(ENGLISH_JS, ALLOWED)
    print("\n".join(found))
    return found


def test_the_english_word_finder_finds_an_english_word(open_zh):
    # the walk below is only as good as this: an English sentence, an English tooltip and an
    # English option are each found; ids, units and numbers are not
    pg = open_zh("console")
    pg.evaluate("""() => { const p = document.createElement('p'); p.id = 'probe';
      p.textContent = '膝关节 S1 O12 joint_speed 12.5 mm deg/s²'; p.title = 'knee fully bent';
      document.querySelector('main').prepend(p); }""")
    found = english_words(pg)
    assert [w for w in found if w.startswith("#probe")] == ["#probe[title]: knee in “knee fully bent”",
                                                          "#probe[title]: fully in “knee fully bent”",
                                                          "#probe[title]: bent in “knee fully bent”"]
    pg.evaluate("document.getElementById('probe').textContent = 'Stop now'")
    assert any(w.startswith("#probe: Stop") for w in english_words(pg))


def test_the_console_in_chinese_shows_no_english_word_before_and_after_validating(open_zh, artifacts):
    pg = open_zh("console")
    assert pg.get_attribute("html", "lang") == "zh-CN"
    assert pg.input_value("#lang-select") == "zh"
    assert english_words(pg) == []
    pg.click("#validate")
    pg.wait_for_selector("#checklist li", timeout=T)
    assert "安全" in pg.inner_text("#verdict")
    assert english_words(pg) == []
    # a failing exercise: the banner and the checklist in Chinese too
    pg.fill("#time-value", "1")
    pg.click("#validate")
    pg.wait_for_selector("#checklist li.bad", timeout=T)
    assert "不安全" in pg.inner_text("#verdict")
    assert english_words(pg) == []
    # the other two modes
    pg.click("#mode-line")
    assert english_words(pg) == []
    pg.click("#mode-draw")
    assert english_words(pg) == []
    # a bad field: the sentence beside it
    pg.fill("#shank_mm", "3x0")
    pg.wait_for_function("document.getElementById('err-shank_mm').textContent !== ''", timeout=T)
    assert pg.inner_text("#err-shank_mm") == "小腿长度必须是数字（您输入的是“3x0”）。"
    assert english_words(pg) == []


def test_the_language_is_switched_in_the_header_and_survives_a_reload(open_zh):
    pg = open_zh("console", lang=None)
    assert pg.get_attribute("html", "lang") == "en"
    assert pg.inner_text("#h-patient") == "Patient"
    with pg.expect_navigation():
        pg.select_option("#lang-select", "zh")
    pg.wait_for_selector("#arc-S1", timeout=T)
    assert pg.inner_text("#h-patient") == "患者" and pg.get_attribute("html", "lang") == "zh-CN"
    pg.goto(pg.url.split("?")[0])  # no ?lang: the remembered choice
    pg.wait_for_selector("#arc-S1", timeout=T)
    assert pg.inner_text("#h-patient") == "患者"
    assert pg.evaluate("localStorage.getItem('rehab-lang')") == "zh"
    pg.goto(pg.url.split("?")[0] + "?lang=en")  # the address wins, and is remembered
    pg.wait_for_selector("#arc-S1", timeout=T)
    assert pg.inner_text("#h-patient") == "Patient" and pg.evaluate("localStorage.getItem('rehab-lang')") == "en"


def test_numbers_and_dates_are_formatted_for_the_language(open_zh):
    pg = open_zh("console")
    got = pg.evaluate("""async () => { const m = await import('/static/js/lib/i18n.js');
      return [m.fmt(1234.5, 1), m.fmt(NaN), m.fmtDate('2026-03-04T10:00:00Z')]; }""")
    assert got[0] == "1234.5" and got[1] == "–"
    assert "2026" in got[2] and "3" in got[2] and "月" in got[2]


def test_the_sign_in_page_in_chinese_shows_no_english_word(open_zh):
    pg = open_zh("login")
    assert pg.get_attribute("html", "lang") == "zh-CN"
    assert english_words(pg) == []


@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
@pytest.mark.parametrize("lang", ["en", "zh"])
@pytest.mark.parametrize("name", list(PAGES))
def test_screenshots_of_each_translated_page_in_both_languages(open_zh, artifacts, name, lang, size):
    pg = open_zh(name, *size, lang=lang)
    assert pg.evaluate("document.documentElement.scrollWidth") <= size[0]  # no sideways scroll
    pg.screenshot(path=str(artifacts / f"i18n-{name}-{lang}-{size[0]}x{size[1]}.png"), full_page=False)


@pytest.mark.parametrize("name", list(PAGES))
def test_axe_core_finds_no_serious_or_critical_violation_in_chinese(open_zh, name):
    from axe_playwright_python.sync_playwright import Axe

    pg = open_zh(name)
    result = Axe().run(pg).response
    bad = [(v["id"], v["impact"], [n["target"] for n in v["nodes"][:3]]) for v in result["violations"]
           if v["impact"] in ("serious", "critical")]
    assert len(result["passes"]) > 10
    assert bad == [], bad


def ankle_settled(pg, n: int) -> None:
    """Wait for the ankle page's validation number n+1 (the page validates on every input)."""
    pg.wait_for_function(f"window.__ankle.ready && window.__ankle.state.validations > {n}", timeout=T)


def test_the_ankle_trainer_in_chinese_shows_no_english_word_after_checking_failing_and_fig_7(open_zh, artifacts):
    pg = open_zh("ankle")
    pg.wait_for_function("document.querySelectorAll('#fig7-plots .uplot').length === 6", timeout=T)
    pg.wait_for_function("document.getElementById('verdict').textContent !== ''", timeout=T)
    assert pg.get_attribute("html", "lang") == "zh-CN"
    assert "合格" in pg.inner_text("#verdict") and "平均传动指标" in pg.inner_text("#mean-index")
    assert pg.locator("#ankle-plots .uplot").count() == 4  # k, angles, joints, the lift r(t)
    assert english_words(pg) == []
    # a failing exercise: the verdict, the checklist, the failing stretches and one sample's reason
    n = pg.evaluate("window.__ankle.state.validations")
    pg.fill("#el-period", "1")
    ankle_settled(pg, n)
    pg.wait_for_selector("#violations li.speed", timeout=T)
    assert "不合格" in pg.inner_text("#verdict") and "踏板转得过快" not in pg.inner_text("#verdict")
    assert "转得过快" in pg.inner_text("#violations li.speed")
    pg.click("#violations li.speed button")
    assert "踏板转得过快" in pg.inner_text("#pose")
    assert english_words(pg) == []
    pg.screenshot(path=str(artifacts / "i18n-ankle-zh-failing.png"), full_page=True)
    # a line, a drawn curve (its waypoint count and the "at least two" line), a bad field
    pg.check('input[name="kind"][value="line"]')
    assert english_words(pg) == []
    pg.check('input[name="kind"][value="freeform"]')
    pg.wait_for_function("document.getElementById('err-traj').textContent !== ''", timeout=T)
    assert pg.inner_text("#ff-count") == "0 个路径点"
    assert english_words(pg) == []
    pg.check('input[name="kind"][value="ellipse"]')
    pg.fill("#rom-theta_min_deg", "50")
    pg.wait_for_function("document.getElementById('err-rom-theta_min_deg').textContent !== ''", timeout=T)
    assert pg.inner_text("#err-rom-theta_min_deg") == "θ 最小必须小于θ 最大（50 不小于 40 deg）。"
    assert pg.inner_text("#verdict") == ""  # no verdict of the inputs before
    assert english_words(pg) == []


def test_the_mechanism_studio_in_chinese_shows_no_english_word_after_optimising_and_undoing(open_zh, artifacts):
    pg = open_zh("mechanism")
    pg.wait_for_function("window.__mech.ready && document.querySelectorAll('#mech-plots .uplot').length === 4", timeout=T)
    assert "最小力矩" in pg.inner_text("#hip-summary") and "未优化" in pg.inner_text("#knee-summary")
    assert english_words(pg) == []
    before = pg.input_value("#hip-a1_mm")
    pg.fill("#pso-particles", "10")
    pg.fill("#pso-iterations", "30")
    pg.click("#opt-hip")
    pg.wait_for_selector("#opt-verdict", timeout=T)
    pg.wait_for_selector("#conv-plot .uplot", timeout=T)
    pg.wait_for_function("!document.getElementById('opt-hip').disabled", timeout=T)
    assert "髋关节" in pg.inner_text("#opt-verdict") and "约束裕量" in pg.inner_text("#opt-margins")
    assert pg.input_value("#hip-a1_mm") != before  # the PSO's design is in the form
    assert english_words(pg) == []
    pg.screenshot(path=str(artifacts / "i18n-mechanism-zh-optimised.png"), full_page=True)
    # Undo puts the design from before the optimisation back
    assert pg.is_visible("#opt-undo")
    pg.click("#opt-undo")
    assert pg.input_value("#hip-a1_mm") == before and pg.is_hidden("#opt-undo")
    # a value below the PSO's range is said beside its field, in Chinese; a bad PSO setting too
    pg.fill("#hip-a1_mm", "120")
    pg.wait_for_function("document.getElementById('err-hip-a1_mm').textContent !== ''", timeout=T)
    assert "超出 PSO 范围 150–200" in pg.inner_text("#err-hip-a1_mm")
    pg.fill("#pso-iterations", "0")
    pg.click("#opt-knee")
    assert "迭代次数" in pg.inner_text("#err-opt")
    assert english_words(pg) == []


@pytest.mark.parametrize("lang", ["en", "zh"])
@pytest.mark.parametrize("name", ["ankle", "mechanism"])
def test_axe_core_finds_no_serious_or_critical_violation_on_the_trainer_and_studio_in_both_languages(open_zh, name, lang):
    from axe_playwright_python.sync_playwright import Axe

    pg = open_zh(name, lang=lang)
    if name == "ankle":  # with the map, the checklist, the plots and Fig. 7 drawn
        pg.wait_for_function("document.querySelectorAll('#fig7-plots .uplot').length === 6", timeout=T)
        n = pg.evaluate("window.__ankle.state.validations")
        pg.fill("#el-period", "1")  # and a failing exercise's stretches
        ankle_settled(pg, n)
        pg.wait_for_selector("#violations li button", timeout=T)
    else:
        pg.wait_for_function("document.querySelectorAll('#mech-plots .uplot').length === 4", timeout=T)
    result = Axe().run(pg).response
    bad = [(v["id"], v["impact"], [n["target"] for n in v["nodes"][:3]]) for v in result["violations"]
           if v["impact"] in ("serious", "critical")]
    assert len(result["passes"]) > 10
    assert bad == [], bad


def test_the_ankle_page_asks_for_its_3d_panel_in_its_language(browser, live_server):
    # once the 3D view opens, the page asks the scene for its panel in the page's language
    # (GET /ankle-viewer/?lang=zh; tests/app/test_ankle_viewer.py shows the scene rebuilding it);
    # the frame's own address stays bare (viser's websocket is opened at it)
    ctx = browser.new_context(viewport={"width": 1440, "height": 900})
    try:
        pg = ctx.new_page()
        asked: list[str] = []

        def fake_viewer(route):
            asked.append(route.request.url.split("/ankle-viewer", 1)[1])
            route.fulfill(status=200, body="<!doctype html><title>3D</title>", content_type="text/html")

        pg.route("**/ankle-viewer/**", fake_viewer)
        pg.route("**/viewer/**", lambda route: route.fulfill(status=503, body="off"))
        pg.goto(live_server + "/static/ankle.html?lang=zh")
        pg.wait_for_selector("#kmap", timeout=T)
        pg.wait_for_function("document.getElementById('ankle-viewer').src.endsWith('/ankle-viewer/')", timeout=T)
        pg.wait_for_timeout(500)
        assert "/?lang=zh" in asked and asked.count("/") >= 1, asked
        assert pg.get_attribute("#ankle-viewer", "title") == "踝关节训练器三维视图"
    finally:
        ctx.close()
        halt_all(live_server)


def test_a_server_refusal_a_failed_workspace_check_and_a_posture_note_show_no_english_word(open_zh, artifacts):
    # issue 12 item 6 / issue 14 items 5 and 8: what the server says (a 422, the violation
    # lines, the workspace notes) is said from the catalogue by its code, not in English
    from tests.browser.test_browser_draw import choose_tool, click_mm

    pg = open_zh("console")
    # a 422 from the server: a radius out of range, as the page's own api() turns it into words
    said = pg.evaluate("""async () => { const { api } = await import('/static/js/lib/api.js');
      const leg = window.__rc.state.leg;
      try { await api('/api/validate', { leg, trajectory: { kind: 'circle', center_mm: [300, -400],
            radius_mm: 5000, period_s: 5 } }); return null; }
      catch (e) { const p = document.createElement('p'); p.id = 'probe'; p.textContent = e.message;
                  document.querySelector('main').prepend(p); return [e.status, e.message]; } }""")
    assert said is not None and said[0] == 422
    assert said[1] == "半径必须大于 0 且不超过 2000 mm（您输入的是 5000 mm）。"
    assert english_words(pg) == []
    pg.evaluate("document.getElementById('probe').remove()")

    # a drawn line that leaves the workspace: banner, checklist and first failure line
    c = pg.evaluate("window.__rc.state.circles.largest.center_mm")
    choose_tool(pg, "line")
    click_mm(pg, c)
    pg.wait_for_timeout(400)
    click_mm(pg, (40.0, 0.0))  # nearer the hip than |thigh - shank|: no leg reaches it
    pg.click("#validate")
    pg.wait_for_selector("#checklist li.bad[data-check='workspace']", timeout=T)
    v = pg.evaluate("window.__rc.state.validation")
    ws = [x for x in v["violations"] if x["check"] == "workspace"]
    assert ws and all(x["code"] in ("unreachable", "above_max", "below_min") for x in ws), ws
    line = pg.inner_text("#checklist li.bad[data-check='workspace'] .detail")
    assert line and "reach" not in line and "t = " in line, line
    assert "不安全" in pg.inner_text("#verdict") and line in pg.inner_text("#verdict")
    assert english_words(pg) == []
    pg.screenshot(path=str(artifacts / "i18n-zh-workspace-failure.png"))

    # a posture that caps hip flexion: the note under the leg
    pg.select_option("#device", "llr-ro-2018")
    pg.wait_for_function("window.__rc.state.device && window.__rc.state.device.id === 'llr-ro-2018'", timeout=T)
    for f, x in (("thigh_mm", 420), ("shank_mm", 330), ("hip_min_deg", 0), ("hip_max_deg", 80),
                 ("knee_min_deg", -110), ("knee_max_deg", -10)):
        pg.fill(f"#{f}", str(x))
    pg.select_option("#posture", "sitting")
    pg.wait_for_function("document.getElementById('posture-note').classList.contains('warn')", timeout=T)
    note = pg.inner_text("#posture-note")
    assert "70°" in note and "80" in note and "髋关节" in note, note
    assert english_words(pg) == []
    pg.screenshot(path=str(artifacts / "i18n-zh-posture-note.png"))
