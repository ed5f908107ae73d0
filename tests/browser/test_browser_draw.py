"""Drawing that tells the truth live (issue 14 item 6), in a real browser: every tool shows
the stretch outside the workspace in red with a red exit marker before Validate; the
controls shown are the chosen tool's; a double-click finishes without a waypoint there; a
click on a finished line, curve or circle changes nothing and says so; the view keeps the
leg and the drawing in sight.

The oracle for "outside" is the leg's own two-link inverse kinematics written here (no
code shared with robot/): a point is inside when its knee and hip angles lie in the range
of motion."""

from __future__ import annotations

import math

import pytest

from tests.browser import test_browser_clinic as clinic

T = clinic.T
open_page = clinic.open_page  # the fixture: a page loaded, its 3D views off

pytestmark = [pytest.mark.browser, pytest.mark.xdist_group("browser")]

RED = "rgb(198, 40, 40)"  # --bad

# mm (y up) -> client px on the workspace SVG, through its own transform
TO_PX = """([x, y]) => { const svg = document.getElementById('ws'); const pt = svg.createSVGPoint();
  pt.x = x; pt.y = -y; const q = pt.matrixTransform(svg.getScreenCTM()); return [q.x, q.y]; }"""


def rom_excess_deg(p: tuple[float, float], leg: dict) -> float:
    """How far (deg) the point is past the range of motion; inf where no leg reaches it."""
    x, y = p
    a, b = leg["thigh_mm"], leg["shank_mm"]
    c = (x * x + y * y - a * a - b * b) / (2 * a * b)
    if abs(c) > 1:
        return math.inf
    knee = -math.degrees(math.acos(c))  # knee flexion is negative
    kr = math.radians(knee)
    hip = math.degrees(math.atan2(y, x) - math.atan2(b * math.sin(kr), a + b * math.cos(kr)))
    return max(leg["hip_min_deg"] - hip, hip - leg["hip_max_deg"],
               leg["knee_min_deg"] - knee, knee - leg["knee_max_deg"])


def click_mm(pg, p):
    x, y = pg.evaluate(TO_PX, list(p))
    pg.mouse.click(x, y)


def choose_tool(pg, kind: str):
    pg.click("#mode-draw")
    pg.check(f"input[name='draw-kind'][value='{kind}']")


def red_stretches(pg) -> list[dict]:
    pg.wait_for_function("document.querySelectorAll('#ws .live-bad').length > 0", timeout=T)
    return pg.eval_on_selector_all("#ws .live-bad", """els => els.map(e => ({
        stroke: getComputedStyle(e).stroke,
        points: e.getAttribute('points').split(' ').map(s => s.split(',').map(Number)) }))""")


@pytest.mark.parametrize("kind", ["free", "circle", "line"])
def test_an_outside_stretch_is_red_with_a_red_exit_marker_before_validate_for_every_tool(
        open_page, artifacts, kind):
    pg = open_page("console", 1440, 900)
    leg = pg.evaluate("window.__rc.state.leg")
    c = pg.evaluate("window.__rc.state.circles.largest.center_mm")
    out = (40.0, 0.0)  # 40 mm from the hip: nearer than |thigh - shank|, so no leg reaches it
    assert rom_excess_deg(out, leg) == math.inf and rom_excess_deg(c, leg) < 0
    choose_tool(pg, kind)
    if kind == "free":
        click_mm(pg, c)
        pg.wait_for_timeout(400)  # not a double-click
        click_mm(pg, ((c[0] + out[0]) / 2, (c[1] + out[1]) / 2 + 40))
        pg.wait_for_timeout(400)
        click_mm(pg, out)
    else:  # a circle through the outside point; a line to it
        click_mm(pg, c)
        pg.wait_for_timeout(400)
        click_mm(pg, out)
    if kind == "free":  # the smoothed curve of all three waypoints, checked
        pg.wait_for_function("window.__rc.state.draw.smoothFor === 3", timeout=T)
    red_stretches(pg)  # they are drawn; now read them and the markers at one instant
    bad, markers = pg.evaluate("""() => [
        [...document.querySelectorAll('#ws .live-bad')].map(e => ({ stroke: getComputedStyle(e).stroke,
            points: e.getAttribute('points').split(' ').map(s => s.split(',').map(Number)) })),
        [...document.querySelectorAll('#ws .exit-marker')].map(e => getComputedStyle(e).fill)]""")
    assert pg.evaluate("window.__rc.state.validation") is None  # before Validate
    assert bad and all(b["stroke"] == RED for b in bad), bad
    assert markers and all(m == RED for m in markers), markers
    assert len(markers) == len(bad)
    # the inside part stays the trajectory's green, the red part is outside by the oracle
    assert pg.eval_on_selector("#traj-path", "e => getComputedStyle(e).stroke") != RED
    pts = [p for b in bad for p in b["points"][1:]]  # each run starts at the last inside sample
    excess = [rom_excess_deg(tuple(p), leg) for p in pts]
    assert min(excess) > -0.5, min(excess)  # every red sample is outside (to the sampling)
    assert max(excess) == math.inf
    assert "outside" in pg.inner_text("#draw-info") or "leaves" in pg.inner_text("#draw-info")
    pg.screenshot(path=str(artifacts / f"draw-outside-{kind}.png"))
    # moved wholly inside, nothing is red any more
    if kind != "free":
        pg.click("#draw-clear")
        r = pg.evaluate("window.__rc.state.circles.largest.radius_mm")
        click_mm(pg, c)
        pg.wait_for_timeout(400)
        click_mm(pg, (c[0] + 0.5 * r, c[1]))
        pg.wait_for_function("window.__rc.state.draw.live !== null", timeout=T)
        assert pg.locator("#ws .live-bad").count() == 0 and pg.locator("#ws .exit-marker").count() == 0
        assert "stays inside" in pg.inner_text("#draw-info")


def test_finish_fit_and_closed_show_only_for_the_free_curve(open_page):
    pg = open_page("console", 1440, 900)
    choose_tool(pg, "free")
    for sel in ("#draw-finish", "#draw-fit", "#draw-closed"):
        assert pg.is_visible(sel), sel
    for kind in ("circle", "line"):
        choose_tool(pg, kind)
        for sel in ("#draw-finish", "#draw-fit", "#draw-closed"):
            assert pg.is_hidden(sel), (kind, sel)
        assert pg.is_visible("#draw-undo") and pg.is_visible("#draw-clear")


def test_a_double_click_finishes_the_curve_without_a_waypoint_and_a_later_click_adds_none(open_page):
    pg = open_page("console", 1440, 900)
    c = pg.evaluate("window.__rc.state.circles.largest.center_mm")
    choose_tool(pg, "free")
    pts = [(c[0] - 60, c[1]), (c[0], c[1] + 40), (c[0] + 60, c[1])]
    for p in pts:
        click_mm(pg, p)
        pg.wait_for_timeout(450)
    x, y = pg.evaluate(TO_PX, [c[0] + 20, c[1] - 50])
    pg.mouse.dblclick(x, y)
    pg.wait_for_function("window.__rc.state.draw.finished")
    assert pg.evaluate("window.__rc.state.draw.points.length") == 3
    pg.wait_for_timeout(450)
    click_mm(pg, (c[0], c[1] - 30))  # a click on the finished curve: nothing added, and it says so
    assert pg.evaluate("window.__rc.state.draw.points.length") == 3
    assert "a click adds nothing" in pg.inner_text("#draw-info")


def test_a_third_click_on_a_line_keeps_the_line_and_says_what_to_do(open_page):
    pg = open_page("console", 1440, 900)
    c = pg.evaluate("window.__rc.state.circles.largest.center_mm")
    choose_tool(pg, "line")
    click_mm(pg, (c[0] - 50, c[1]))
    pg.wait_for_timeout(450)
    click_mm(pg, (c[0] + 50, c[1]))
    line = pg.evaluate("window.__rc.state.draw.line")
    pg.wait_for_timeout(450)
    click_mm(pg, (c[0], c[1] + 60))
    assert pg.evaluate("window.__rc.state.draw.line") == line
    assert "does not start another" in pg.inner_text("#draw-info")
    # the same for a drawn circle
    choose_tool(pg, "circle")
    click_mm(pg, c)
    pg.wait_for_timeout(450)
    click_mm(pg, (c[0] + 30, c[1]))
    circle = pg.evaluate("window.__rc.state.draw.circle")
    pg.wait_for_timeout(450)
    click_mm(pg, (c[0] - 80, c[1] + 10))
    assert pg.evaluate("window.__rc.state.draw.circle") == circle
    assert "does not start another" in pg.inner_text("#draw-info")


VIEWBOX = "document.getElementById('ws').getAttribute('viewBox').split(' ').map(Number)"


def in_view(box, p) -> bool:
    x0, ymin, w, h = box  # the SVG's y is down: the data's y is -svg y
    return x0 <= p[0] <= x0 + w and ymin <= -p[1] <= ymin + h


def test_the_view_pans_and_zooms_to_keep_the_leg_and_the_drawing_in_sight(open_page):
    pg = open_page("console", 1440, 900)
    leg = pg.evaluate("window.__rc.state.leg")
    box = pg.evaluate(VIEWBOX)
    for hip in (leg["hip_min_deg"], leg["hip_max_deg"]):  # the knee wherever the hip may go
        knee = (leg["thigh_mm"] * math.cos(math.radians(hip)), leg["thigh_mm"] * math.sin(math.radians(hip)))
        assert in_view(box, knee), (hip, knee, box)
    # a waypoint placed with the keyboard far beyond the view: the view grows to hold it
    choose_tool(pg, "free")
    far = [box[0] + box[2] + 200, -box[1] + 100]
    assert not in_view(box, far)
    pg.evaluate(f"window.__rc.state.draw.cursor = {far}")
    pg.focus("#ws")
    pg.keyboard.press("Space")
    pg.wait_for_function("window.__rc.state.draw.points.length === 1")
    grown = pg.evaluate(VIEWBOX)
    assert in_view(grown, far) and grown[2] > box[2]
    cursor = pg.evaluate("window.__rc.state.draw.cursor")
    assert in_view(grown, cursor)
