"""The Run view shows the ankle where it shows hip and knee when a run moves it (an ankle
profile), and keeps its chart hidden when the ankle is held at 0; screenshots at three
sizes (artifacts/)."""

from __future__ import annotations

import httpx
import pytest

from tests.browser.test_browser_live import T, open_page  # noqa: F401 - the fixture
from tests.conftest import ORTHOSIS_LEG

pytestmark = [pytest.mark.browser, pytest.mark.xdist_group("browser")]

CIRCLE = {"kind": "circle", "center_mm": [550, -100], "radius_mm": 50, "period_s": 8}
FLEX = {"mode": "flexion", "amplitude_deg": 10.0, "center_deg": 0.0, "cycles": 2}


def test_the_run_view_plots_the_ankle_planned_and_measured_of_a_run_with_a_profile(
        open_page, live_server, artifacts):  # noqa: F811
    httpx.post(live_server + "/api/runs/current/estop", timeout=30)
    r = httpx.post(live_server + "/api/runs", timeout=60,
                   json={"leg": ORTHOSIS_LEG, "device": "orthosis-2014",
                         "trajectory": {**CIRCLE, "ankle": FLEX}})
    assert r.status_code == 201, r.text
    pg = open_page("/")
    pg.wait_for_function("+document.querySelector('#run-plots').dataset.points > 300", timeout=T)
    pg.wait_for_selector("#run-ankle:not([hidden]) path.run-line.measured", timeout=T)
    # planned and measured ankle lines, and the ankle's error beside the hip's and knee's
    assert pg.locator("#run-ankle path.run-line").count() == 2
    assert pg.locator("#run-err path.run-line.ankle").count() == 1
    assert "Ankle" in pg.inner_text("#run-ankle")
    span = pg.evaluate("(() => { const a = window.__run.ankP; return Math.max(...a) - Math.min(...a); })()")
    assert span > 1.0  # the planned ankle swings (-10 deg at rest, rising)
    # the run's 12 s end: the summary has the ankle's row
    pg.wait_for_selector("#run-summary:not([hidden]) table", timeout=T)
    pg.wait_for_function("document.querySelector('#run-summary tbody').rows.length === 3", timeout=T)
    assert "ankle" in pg.inner_text("#run-summary tbody")
    for w, h in ((1440, 900), (1024, 768), (390, 844)):
        pg.set_viewport_size({"width": w, "height": h})
        pg.locator("#run-plots").scroll_into_view_if_needed()
        pg.screenshot(path=str(artifacts / f"run-view-ankle-{w}x{h}.png"))
    httpx.post(live_server + "/api/runs/current/estop", timeout=30)

    # a run that holds the ankle at 0: no ankle chart
    r = httpx.post(live_server + "/api/runs", timeout=60,
                   json={"leg": ORTHOSIS_LEG, "device": "orthosis-2014", "trajectory": CIRCLE})
    assert r.status_code == 201, r.text
    pg.set_viewport_size({"width": 1440, "height": 900})
    pg.wait_for_function("window.__run.runId === %d && window.__run.t.length > 100" % r.json()["id"],
                         timeout=T)
    pg.wait_for_function("document.querySelector('#run-ankle').hidden === true", timeout=T)
    assert pg.locator("#run-err path.run-line.ankle").count() == 0
    httpx.post(live_server + "/api/runs/current/estop", timeout=30)
