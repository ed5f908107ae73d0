"""One line per failed check (issue 14 item 4), the same in the banner, the checklist and
the plots: the failed joint's stretch is a red band over its time span in the plot of its
quantity, the worst point is ringed, and under the plot stands the checklist's line."""

from __future__ import annotations

import pytest

from tests.browser import test_browser_clinic as clinic

T = clinic.T
open_page = clinic.open_page  # the fixture: a page loaded, its 3D views off
pytestmark = [pytest.mark.browser, pytest.mark.xdist_group("browser")]

PLOT_OF = {"joint_speed": ("plot.speeds", "dps"), "joint_acceleration": ("plot.accels", "dps2")}


def test_a_failed_check_shows_the_same_joint_value_and_limit_in_banner_checklist_and_plot(
        open_page, artifacts):
    pg = open_page("console", 1440, 900)
    pg.fill("#time-value", "1")  # the largest circle in 1 s: far too fast
    pg.click("#validate")
    pg.wait_for_selector("#plots .fail-caption", timeout=T)
    v = pg.evaluate("window.__rc.state.validation")
    banner = pg.inner_text("#verdict")
    s = v["samples"]
    for name, (plot, suffix) in PLOT_OF.items():
        w = clinic.worst_of(v, name)
        line = pg.get_attribute(f"#checklist li[data-check='{name}']", "data-line")
        assert line and line in banner
        plot_div = f"#plots .plot[data-plot='{plot}']"
        cap = pg.locator(f"{plot_div} .fail-caption[data-check='{name}']")
        assert cap.count() == 1 and line in cap.inner_text()
        assert cap.get_attribute("data-joint") == w["joint"]
        assert float(cap.get_attribute("data-value")) == pytest.approx(w["value"], rel=1e-12)
        assert float(cap.get_attribute("data-limit")) == pytest.approx(w["limit"], rel=1e-12)
        # the bands: one per stretch of this check at this joint, found here from the list
        want = sorted((x["start_s"], x["end_s"]) for x in v["violations"]
                      if x["check"] == name and x["joint"] == w["joint"])
        bands = pg.eval_on_selector_all(
            f"{plot_div} .fail-band[data-check='{name}']",
            """els => els.map(e => {
                 const r = e.getBoundingClientRect(), o = e.parentElement.getBoundingClientRect();
                 return { joint: e.dataset.joint, start: +e.dataset.start, end: +e.dataset.end,
                          bg: getComputedStyle(e).backgroundColor, l: r.left - o.left,
                          r: r.right - o.left, ow: o.width,
                          top: r.top - o.top, h: r.height, oh: o.height }; })""")
        assert sorted((b["start"], b["end"]) for b in bands) == want
        assert all(b["joint"] == w["joint"] for b in bands)
        assert all(b["bg"].startswith("rgba(198, 40, 40") for b in bands), bands
        # where they sit: the x scale maps t linearly onto the plotting area's width
        sc = pg.evaluate(f"""(() => {{ const i = [...document.querySelectorAll('#plots .plot')]
            .findIndex(d => d.dataset.plot === '{plot}'); const u = window.__rc.state.plots[i];
            return [u.scales.x.min, u.scales.x.max, u.scales.y.min, u.scales.y.max]; }})()""")
        x0, x1, y0, y1 = sc
        for b in bands:
            assert b["top"] == pytest.approx(0, abs=1) and b["h"] == pytest.approx(b["oh"], abs=1)
            left = (b["start"] - x0) / (x1 - x0) * b["ow"]
            right = (b["end"] - x0) / (x1 - x0) * b["ow"]
            assert b["l"] == pytest.approx(min(left, right - 3), abs=1.5)
            assert b["r"] == pytest.approx(max(right, left + 3), abs=1.5)
        # the worst point, ringed where the joint's own sample is
        mark = pg.eval_on_selector(
            f"{plot_div} .fail-mark[data-check='{name}']",
            """e => { const r = e.getBoundingClientRect(), o = e.parentElement.getBoundingClientRect();
                 return { joint: e.dataset.joint, t: +e.dataset.t, y: +e.dataset.y,
                          cx: (r.left + r.right) / 2 - o.left, cy: (r.top + r.bottom) / 2 - o.top,
                          ow: o.width, oh: o.height, ring: getComputedStyle(e).borderTopColor }; }""")
        near = s[f"{w['joint']}_{suffix}"][w["index"]]  # the sample at the worst
        y = w["value"] if near >= 0 else -w["value"]
        assert mark["joint"] == w["joint"] and mark["t"] == pytest.approx(w["t_s"])
        assert mark["y"] == pytest.approx(y)
        # the worst (found between samples) is at least every sample of that joint
        series = s[f"{w['joint']}_{suffix}"]
        assert max(abs(x) for x in series) <= w["value"] * (1 + 1e-9)
        assert mark["ring"] == "rgb(198, 40, 40)"
        assert mark["cx"] == pytest.approx((w["t_s"] - x0) / (x1 - x0) * mark["ow"] - 2, abs=1.5)
        assert mark["cy"] == pytest.approx((y1 - y) / (y1 - y0) * mark["oh"] - 2, abs=1.5)
    pg.locator("#plots").screenshot(path=str(artifacts / "fails-plots.png"))
