"""The Run view in a real browser (issue 13): start a demonstration run, the live plots
move, a reload and a second tab show the same run, the run bar's Stop stops it, the
summary appears and the session is listed; screenshots at three sizes (artifacts/)."""

from __future__ import annotations

import httpx
import pytest

from tests.browser.test_browser_live import T, open_page  # noqa: F401 - the fixture

pytestmark = [pytest.mark.browser, pytest.mark.xdist_group("browser")]


def points(pg) -> int:
    return int(pg.get_attribute("#run-plots", "data-points") or 0)


def test_a_run_started_from_the_console_plots_live_survives_a_reload_and_stops_from_the_run_bar(
        open_page, live_server, artifacts):  # noqa: F811
    httpx.post(live_server + "/api/runs/current/estop", timeout=30)
    pg = open_page("/")
    pg.wait_for_function("document.querySelectorAll('#run-demo option').length === 4", timeout=T)
    pg.select_option("#run-demo", "seed001-subject-1")
    # the device's links: the simulated orthosis (chosen) and the ROS 2 robot of its file
    pg.wait_for_function("document.querySelectorAll('#run-link option').length === 2", timeout=T)
    assert pg.eval_on_selector_all("#run-link option", "os => os.map(o => o.value)") == ["sim", "ros2"]
    assert pg.input_value("#run-link") == "sim"
    pg.click("#run-demo-start")
    pg.wait_for_function("document.querySelector('#run-status').dataset.state === 'running'", timeout=T)
    pg.wait_for_function("+document.querySelector('#run-plots').dataset.points > 50", timeout=T)
    a = points(pg)
    pg.wait_for_function(f"+document.querySelector('#run-plots').dataset.points > {a + 50}", timeout=T)
    # the run bar shows the run
    pg.wait_for_selector("#rb-run:not([hidden])", timeout=T)
    run_id = httpx.get(live_server + "/api/runs/current", timeout=30).json()["id"]
    # paused (from REST) at once, so that nothing below races the 22 s demonstration on a
    # slow machine (a CI run took longer than that to take the screenshots)
    r = httpx.post(live_server + "/api/runs/current/pause", timeout=30)
    assert r.status_code == 200, r.text
    pg.wait_for_function("document.querySelector('#run-status').dataset.state === 'paused'", timeout=T)
    # the status names the link that drives the motion and its state
    status = pg.inner_text("#run-status")
    assert "device: simulated orthosis (paused)" in status, status
    pg.locator("#device-run-panel").scroll_into_view_if_needed()
    for w, h in ((1440, 900), (1024, 768), (390, 844)):
        pg.set_viewport_size({"width": w, "height": h})
        pg.locator("#device-run-panel").scroll_into_view_if_needed()
        pg.screenshot(path=str(artifacts / f"run-view-{w}x{h}.png"))
    pg.set_viewport_size({"width": 1440, "height": 900})

    # a reload shows the same run, with its trace so far
    pg.reload()
    pg.wait_for_function("document.querySelector('#run-status').dataset.state === 'paused'", timeout=T)
    pg.wait_for_function("+document.querySelector('#run-plots').dataset.points > 100", timeout=T)
    assert pg.evaluate("window.__run.runId") == run_id
    # a second tab too
    other = pg.context.new_page()
    other.goto(live_server + "/")
    other.wait_for_function("window.__run && window.__run.state && window.__run.state.state === 'paused'",
                            timeout=T)
    assert other.evaluate("window.__run.runId") == run_id

    # the run bar's Stop stops it; the summary appears, in both tabs.  The first tab is in
    # the background since the second opened, and a background tab runs no animation
    # frames (the run bar redraws in one): bring it to the front, as a therapist would.
    pg.bring_to_front()
    pg.wait_for_selector("#rb-run:not([hidden])", timeout=T)
    pg.click("#rb-stop-run")
    pg.wait_for_function("document.querySelector('#run-status').dataset.state === 'stopped'", timeout=T)
    pg.wait_for_selector("#run-summary:not([hidden]) table", timeout=T)
    other.wait_for_selector("#run-summary:not([hidden]) table", timeout=T)
    text = pg.inner_text("#run-summary")
    assert "knee" in text and "End-point error" in text
    pg.locator("#device-run-panel").scroll_into_view_if_needed()
    pg.screenshot(path=str(artifacts / "run-view-summary-1440x900.png"))
    st = httpx.get(live_server + "/api/runs/current", timeout=30).json()
    assert st["state"] == "stopped" and st["id"] == run_id
    s = httpx.get(live_server + f"/api/sessions/{st['session_id']}", timeout=30).json()
    assert s["ended"] == "stopped" and s["tracking"]["knee"]["max_abs_deg"] < 2.0
    other.close()
