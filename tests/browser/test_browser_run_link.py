"""The Run view's ROS 2 link settings in a real browser (issue 15, item 4): ROS 2 chosen
shows the device file's settings with their ranges; a changed domain id goes to
``POST /api/runs`` as the link override (no robot on that domain: the page says so); a
bad domain id is refused beside its field without a request; the server's refusal of a
setting is shown beside its field; the choice and the settings survive a reload;
screenshots at three sizes in both languages (artifacts/)."""

from __future__ import annotations

import json

import httpx
import pytest

from tests.browser.test_browser_live import T, open_page  # noqa: F401 - the fixture

pytestmark = [pytest.mark.browser, pytest.mark.xdist_group("browser")]


def runs_posted(pg) -> list[dict]:
    """Record every POST /api/runs body the page sends (the request still goes out)."""
    bodies: list[dict] = []

    def handle(route):
        if route.request.method == "POST":
            bodies.append(json.loads(route.request.post_data or "null"))
        route.continue_()

    pg.route("**/api/runs", handle)
    return bodies


def page_device(pg) -> str:
    """The device of the console's form, once the Run view has loaded its links."""
    pg.wait_for_function("document.querySelector('#run-link').dataset.ready", timeout=T)
    dev = pg.evaluate("window.__rc.state.device.id")
    assert pg.get_attribute("#run-link", "data-ready") == dev
    return dev


def choose_ros2(pg):
    pg.wait_for_function("document.querySelectorAll('#run-demo option').length === 4", timeout=T)
    page_device(pg)
    pg.select_option("#run-link", "ros2")
    pg.wait_for_selector("#run-ros2:not([hidden])", timeout=T)


def test_the_run_view_sends_a_changed_domain_id_as_the_ros2_override_and_says_no_robot_answered(
        open_page, live_server):  # noqa: F811
    httpx.post(live_server + "/api/runs/current/estop", timeout=30)
    pg = open_page("/")
    pg.evaluate("localStorage.clear()")
    pg.reload()
    bodies = runs_posted(pg)
    choose_ros2(pg)
    dev = httpx.get(live_server + f"/api/devices/{page_device(pg)}/links", timeout=30).json()
    ros2 = next(x for x in dev["links"] if x["kind"] == "ros2")
    # the device file's settings, each with what it allows beside it
    assert pg.input_value("#rl-domain_id") == str(ros2["settings"]["domain_id"])
    assert pg.input_value("#rl-controller") == ros2["settings"]["controller"]
    assert pg.input_value("#rl-joint-knee") == ros2["settings"]["joint_names"]["knee"]
    assert pg.input_value("#rl-feedback_timeout_s") == str(ros2["settings"]["feedback_timeout_s"])
    assert pg.inner_text("#rl-range-domain_id") == "0..232"
    assert "at most the device's 0.1 s" in pg.inner_text("#rl-range-feedback_timeout_s")

    # a domain id past 232: refused beside its field, nothing sent
    pg.fill("#rl-domain_id", "300")
    pg.click("#run-demo-start")
    pg.wait_for_function("document.querySelector('#rl-err-domain_id').textContent !== ''", timeout=T)
    assert "between 0 and 232" in pg.inner_text("#rl-err-domain_id")
    assert pg.get_attribute("#rl-domain_id", "aria-invalid") == "true"
    # a timeout looser than the device file's: refused too (a run may only tighten it)
    pg.fill("#rl-domain_id", "7")
    pg.fill("#rl-feedback_timeout_s", "0.5")
    pg.click("#run-demo-start")
    pg.wait_for_function("document.querySelector('#rl-err-feedback_timeout_s').textContent !== ''", timeout=T)
    assert "may only be lowered" in pg.inner_text("#rl-err-feedback_timeout_s")
    assert pg.inner_text("#rl-err-domain_id") == ""
    assert bodies == []

    # domain 7 (where `rehab-console sim-robot --domain 7` would be) and a tighter timeout
    pg.fill("#rl-feedback_timeout_s", "0.08")
    pg.click("#run-demo-start")
    pg.wait_for_function("document.querySelector('#run-msg').textContent !== ''", timeout=T)
    assert len(bodies) == 1
    assert bodies[0]["link"] == {"kind": "ros2", "domain_id": 7, "feedback_timeout_s": 0.08}
    # nothing listens on domain 7 here: the page says which robot did not answer
    msg = pg.inner_text("#run-msg")
    assert "No ROS 2 robot answered on domain 7" in msg, msg
    assert pg.inner_text("#run-status") != "" and pg.get_attribute("#run-status", "data-state") != "running"

    # the choice and the settings survive a reload (remembered for this device)
    pg.reload()
    pg.wait_for_function("document.querySelector('#run-link').dataset.ready", timeout=T)
    assert pg.input_value("#run-link") == "ros2"
    assert pg.is_visible("#run-ros2")
    assert pg.input_value("#rl-domain_id") == "7"
    assert pg.input_value("#rl-feedback_timeout_s") == "0.08"
    # and back to the device file's with one click, then to the simulated orthosis
    pg.click("#rl-reset")
    assert pg.input_value("#rl-domain_id") == str(ros2["settings"]["domain_id"])
    pg.select_option("#run-link", "sim")
    assert not pg.is_visible("#run-ros2")
    pg.reload()
    pg.wait_for_function("document.querySelector('#run-link').dataset.ready", timeout=T)
    assert pg.input_value("#run-link") == "sim"


def test_the_servers_refusal_of_a_link_setting_is_shown_beside_its_field(open_page, live_server):  # noqa: F811
    # the server's own 422 for a link setting (asked here, the page's checks bypassed), then
    # given to the page as the answer to its run: it lands beside the field it names
    r = httpx.post(live_server + "/api/runs", json={"demo": "seed001-subject-1",
                                                    "link": {"kind": "ros2", "watchdog_timeout_s": 0.06}},
                   timeout=30)
    assert r.status_code == 422, r.text
    fields = [d["field"] for d in r.json()["detail"]]
    assert fields == ["link.heartbeat_period_s"] or fields == ["link.stream_period_s"], fields
    pg = open_page("/")
    pg.evaluate("localStorage.clear()")
    pg.reload()
    pg.route("**/api/runs", lambda route: route.fulfill(status=422, content_type="application/json",
                                                        body=r.text)
             if route.request.method == "POST" else route.continue_())
    choose_ros2(pg)
    pg.fill("#rl-domain_id", "9")  # passes the page's checks
    pg.click("#run-demo-start")
    pg.wait_for_function("document.querySelector('#rl-err-watchdog_timeout_s').textContent !== ''", timeout=T)
    text = pg.inner_text("#rl-err-watchdog_timeout_s")
    assert "Watchdog timeout (robot)" in text, text
    assert "Correct the ROS 2 link settings" in pg.inner_text("#run-msg")


def test_the_page_refuses_a_watchdog_timeout_the_heartbeat_and_stream_do_not_fit_in(
        open_page, live_server):  # noqa: F811
    # the same combination the server refuses (above), caught before sending
    pg = open_page("/")
    pg.evaluate("localStorage.clear()")
    pg.reload()
    bodies = runs_posted(pg)
    choose_ros2(pg)
    pg.fill("#rl-watchdog_timeout_s", "0.06")
    pg.click("#run-demo-start")
    pg.wait_for_function("document.querySelector('#rl-err-watchdog_timeout_s').textContent !== ''", timeout=T)
    assert "between 0.4 and 0.5 s" in pg.inner_text("#rl-err-watchdog_timeout_s")
    assert pg.inner_text("#rl-range-watchdog_timeout_s").startswith("0.4..0.5 s")
    # the horizon's range follows the watchdog timeout typed: 0.2 + 0.45 + 0.5 s at least
    pg.fill("#rl-watchdog_timeout_s", "0.45")
    pg.dispatch_event("#rl-watchdog_timeout_s", "change")
    assert pg.inner_text("#rl-range-stream_horizon_s").startswith("1.15..1.5 s")
    pg.fill("#rl-stream_horizon_s", "1.1")
    pg.click("#run-demo-start")
    pg.wait_for_function("document.querySelector('#rl-err-stream_horizon_s').textContent !== ''", timeout=T)
    assert "between 1.15 and 1.5 s" in pg.inner_text("#rl-err-stream_horizon_s")
    assert pg.inner_text("#rl-err-watchdog_timeout_s") == ""
    assert bodies == []


@pytest.mark.parametrize("lang", ["en", "zh"])
def test_the_ros2_link_settings_are_screenshot_at_three_sizes(open_page, live_server, artifacts, lang):  # noqa: F811
    pg = open_page(f"/?lang={lang}")
    pg.evaluate("localStorage.clear()")
    pg.reload()
    choose_ros2(pg)
    pg.fill("#rl-domain_id", "300")
    pg.dispatch_event("#rl-domain_id", "change")
    pg.wait_for_function("document.querySelector('#rl-err-domain_id').textContent !== ''", timeout=T)
    if lang == "zh":
        assert "0" in pg.inner_text("#rl-err-domain_id") and "232" in pg.inner_text("#rl-err-domain_id")
        assert pg.inner_text("#run-ros2 legend").startswith("ROS 2 连接设置")
    for w, h in ((1440, 900), (1024, 768), (390, 844)):
        pg.set_viewport_size({"width": w, "height": h})
        pg.locator("#run-ros2").scroll_into_view_if_needed()
        assert pg.evaluate("document.documentElement.scrollWidth") <= w + 1
        pg.screenshot(path=str(artifacts / f"run-link-ros2-{lang}-{w}x{h}.png"))
