"""Every label of the console's workspace plot lies whole inside the plot (issue 14: "knee
straightest" was cut at the plot's right edge at 1024x768), at a desktop, a tablet and a
phone, in English and in Chinese, for the default patient and for other legs: a long
shank, a narrow hip range, a short thigh with a long shank, a small knee range.

Each label's getBoundingClientRect is measured against the SVG's own box (the part of the
page the plot shows), and the arc and corner labels must not cover one another.
Screenshots: artifacts/ws-labels-<lang>-<w>x<h>-<leg>.png (the default patient
and the narrow hip range).  The 3D view is switched off."""

from __future__ import annotations

import pytest

from tests.browser.test_browser_i18n import open_zh  # noqa: F401 (the pages' opener, reused)

pytestmark = [pytest.mark.browser, pytest.mark.xdist_group("browser")]

T = 60_000  # ms
SIZES = [(1440, 900), (1024, 768), (390, 844)]

# the console's default patient (the seed 001 demonstration), then other legs of its device
# (llr-ro-2018: thigh 400-550, shank 300-450 mm, hip 0..80, knee -120..0 deg), each typed
# over the default patient
LEGS = {
    "default": None,
    "long-shank": {"thigh_mm": 420, "shank_mm": 450},
    "narrow-hip": {"hip_min_deg": 30, "hip_max_deg": 40},
    "short-thigh-long-shank-wide-hip": {"thigh_mm": 400, "shank_mm": 450,
                                        "hip_min_deg": 0, "hip_max_deg": 80},
    "long-thigh-small-knee": {"thigh_mm": 550, "shank_mm": 300, "knee_min_deg": -50, "knee_max_deg": -20},
}

# every <text> of the plot that is drawn, with its box and the SVG's (client pixels)
MEASURE = """() => {
  const svg = document.getElementById('ws');
  const s = svg.getBoundingClientRect();
  const out = [];
  for (const t of svg.querySelectorAll('text')) {
    const r = t.getBoundingClientRect();
    if (r.width === 0 && r.height === 0) continue;  // not drawn (display: none)
    out.push({ text: t.firstChild ? t.firstChild.textContent : '',  // (not its <title>)
               group: t.closest('#ws-labels') ? 'label' : 'grid',
               l: r.left, t: r.top, r: r.right, b: r.bottom });
  }
  return { svg: { l: s.left, t: s.top, r: s.right, b: s.bottom }, labels: out };
}"""


def outside(m: dict, tol: float = 0.5) -> list[str]:
    s = m["svg"]
    return [f"{x['text']!r} [{x['l']:.0f}, {x['r']:.0f}] x [{x['t']:.0f}, {x['b']:.0f}] leaves "
            f"the plot [{s['l']:.0f}, {s['r']:.0f}] x [{s['t']:.0f}, {s['b']:.0f}]"
            for x in m["labels"]
            if x["l"] < s["l"] - tol or x["r"] > s["r"] + tol
            or x["t"] < s["t"] - tol or x["b"] > s["b"] + tol]


def overlapping(m: dict, tol: float = 1.0) -> list[tuple[str, str]]:
    named = [x for x in m["labels"] if x["group"] == "label"]
    return [(a["text"], b["text"]) for i, a in enumerate(named) for b in named[i + 1:]
            if min(a["r"], b["r"]) - max(a["l"], b["l"]) > tol
            and min(a["b"], b["b"]) - max(a["t"], b["t"]) > tol]


@pytest.fixture()
def console(open_zh):  # noqa: F811 (the fixture imported above)
    """The console at a size and in a language, its 3D view off (test_browser_i18n's
    opener: it waits for the plot and checks the page's errors at the end)."""
    return lambda width, height, lang: open_zh("console", width, height, lang)


def show_leg(pg, leg: dict) -> None:
    """Type ``leg`` into the patient form and wait for the plot of that leg."""
    before = pg.evaluate("window.__rc.redraws")
    for field, value in leg.items():
        pg.fill(f"#{field}", str(value))
    want = " && ".join(f"L.{f} === {v}" for f, v in leg.items())
    pg.wait_for_function(f"(() => {{ const L = window.__rc.state.leg; return !!L && {want}; }})()", timeout=T)
    pg.wait_for_function(f"window.__rc.redraws > {before} && "
                         "!document.getElementById('ws').classList.contains('stale')", timeout=T)


@pytest.mark.parametrize("lang", ["en", "zh"])
@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
def test_every_label_of_the_workspace_plot_lies_inside_the_plot(console, artifacts, size, lang):
    pg = console(*size, lang)
    pg.locator("#ws").scroll_into_view_if_needed()
    first = pg.evaluate("window.__rc.state.leg")
    default = {f: first[f] for f in ("thigh_mm", "shank_mm", "hip_min_deg", "hip_max_deg",
                                     "knee_min_deg", "knee_max_deg")}
    bad: dict[str, list] = {}
    for name, change in LEGS.items():
        if change is not None:
            show_leg(pg, {**default, **change})
        m = pg.evaluate(MEASURE)
        shown = {x["text"] for x in m["labels"] if x["group"] == "label"}
        assert len(shown) >= 6, (name, shown)  # the four arcs, the start corner and the hip
        problems = outside(m) + [f"{a!r} covers {b!r}" for a, b in overlapping(m)]
        if problems:
            bad[name] = problems
            pg.locator("#workspace-panel").screenshot(
                path=str(artifacts / f"ws-labels-{lang}-{size[0]}x{size[1]}-{name}-failed.png"))
        if name in ("default", "narrow-hip"):
            pg.locator("#workspace-panel").screenshot(
                path=str(artifacts / f"ws-labels-{lang}-{size[0]}x{size[1]}-{name}.png"))
    assert bad == {}, bad


# the line count of each workspace tool's row label ("Circles", "Radius", "Angle"): its
# height against its own line height
TOOL_LABEL_LINES = """() => [...document.querySelectorAll('.tools label.row > span[data-i18n]')]
  .filter((s) => s.getClientRects().length)
  .map((s) => [s.textContent,
               s.getBoundingClientRect().height / parseFloat(getComputedStyle(s).lineHeight)])"""


@pytest.mark.parametrize("lang", ["en", "zh"])
@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
def test_the_workspace_tools_row_labels_keep_one_line(console, size, lang):
    """At 1024x768 in Chinese "半径" (radius) broke into one character per line beside its
    slider; every tool's row label keeps one line, in both modes that have them."""
    pg = console(*size, lang)
    seen = {}
    for mode in ("circle", "line"):
        pg.click(f"#mode-{mode}")
        pg.wait_for_selector(f"#{mode}-tools:not([hidden])", timeout=T)
        seen.update(dict(pg.evaluate(TOOL_LABEL_LINES)))
    assert len(seen) == 3, seen
    assert all(n < 1.5 for n in seen.values()), seen
