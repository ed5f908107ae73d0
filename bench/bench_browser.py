"""The console in a real browser (Debian's chromium through Playwright) against a real
server process: what a therapist waits for (issue 14's numbers).

    python -m bench browser     (or: python bench/bench_browser.py [--loads N --edits N --validations N])

Measured from outside the page's own code (an init script and ``page.evaluate``; the
page's own stamp ``window.__rc.lastRedrawMs`` is shown beside it), each figure ending at
the next animation frame after the change is in the DOM (the frame that paints it):

1. **First meaningful paint**: from navigation start to the first frame after the
   workspace plot's boundary (``#arc-S1``) is in the document, and chromium's first
   contentful paint, for a first (cold) load and reloads (warm cache), each in a new
   browser context.  Target <= 500 ms.
2. **Leg edit -> redrawn workspace**: the shank length changed by an ``input`` event,
   until the page has redrawn the workspace for it (``window.__rc.redraws`` moves on) and
   a frame passed.  Targets p50 <= 50 ms, p90 <= 100 ms.
3. **Validate -> checklist shown**: a click on Validate until the checklist holds the
   new verdict's items and a frame passed (the server validates over continuous time
   in between).  Target p50 <= 150 ms.

Figures, not assertions.  ``--against /work/main`` measures that checkout too, in the same
run (a server of its own code, the same browser), and prints the p50 ratios.

**Three ways of painting, measured one after the other** (``--raster``, all by default).
This machine has no GPU: chromium emulates one (SwiftShader), on the same two CPUs.
Debian starts chromium with ``--enable-gpu-rasterization`` (``/etc/chromium.d/
default-flags``), which has every page tile rasterised inside that emulated GPU (``debian``);
``cpu`` rasterises the tiles on the CPU (``--disable-gpu-rasterization``) but still
composites the frame, the plots' canvases and WebGL in SwiftShader; ``software`` also
composites on the CPU (``--disable-gpu-compositing``), chromium's own software path, with
only WebGL (viser's 3D view) left in SwiftShader.  In chromium's trace the emulated GPU's
``SkiaOutputSurfaceImplOnGpu::SwapBuffers`` took 50-500 ms per frame in the first two
(work a real GPU does in hardware), so they measure the
emulation as much as the page.  The suite's browser tests start chromium as ``software``
does (tests/conftest.py).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import httpx

try:
    from ._util import live_server, percentile, table
except ImportError:  # run as a script
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    from bench._util import live_server, percentile, table  # type: ignore[no-redef]

ARGS = ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
        "--disable-background-networking", "--disable-component-update", "--disable-sync",
        "--no-first-run"]
VIEWPORT = {"width": 1440, "height": 900}
#: the extra flags of each way of painting (see the module's docstring)
RASTER = {"debian": [], "cpu": ["--disable-gpu-rasterization"],
          "software": ["--disable-gpu-rasterization", "--disable-gpu-compositing"]}


#: records when #arc-S1 first exists (performance.now(), from navigation start) and the
#: frame after it
_PAINT_PROBE = """
(() => {
  window.__bench = {};
  const seen = () => {
    if (window.__bench.arcMs !== undefined || !document.getElementById('arc-S1')) return false;
    window.__bench.arcMs = performance.now();
    requestAnimationFrame(() => { window.__bench.paintMs = performance.now(); });
    return true;
  };
  new MutationObserver((_, obs) => { if (seen()) obs.disconnect(); })
    .observe(document, {childList: true, subtree: true});
})();
"""

_EDIT = """
async (value) => {
  const el = document.getElementById('shank_mm');
  const before = window.__rc.redraws;
  window.__rc.lastRedrawMs = null;
  const t0 = performance.now();
  el.value = String(value);
  el.dispatchEvent(new Event('input', {bubbles: true}));
  while (window.__rc.redraws === before) {
    await new Promise(r => setTimeout(r, 0));
    if (performance.now() - t0 > 30000) return null;
  }
  await new Promise(r => requestAnimationFrame(r));
  return [performance.now() - t0, window.__rc.lastRedrawMs];
}
"""

_VALIDATE = """
async () => {
  const ul = document.getElementById('checklist');
  ul.innerHTML = '';
  const t0 = performance.now();
  document.getElementById('validate').click();
  while (!ul.querySelector('li')) {
    await new Promise(r => setTimeout(r, 0));
    if (performance.now() - t0 > 60000) return null;
  }
  await new Promise(r => requestAnimationFrame(r));
  return performance.now() - t0;
}
"""


def _stats(xs: list[float]) -> list[str]:
    return [str(len(xs)), f"{percentile(xs, 50):.1f}", f"{percentile(xs, 90):.1f}", f"{max(xs):.1f}"]


def _warm(base: str) -> None:
    """One plan and one validation through the server before anything is timed: a tree
    whose kernels are not compiled yet compiles them on first use (minutes under load),
    which would otherwise land in the first Validate."""
    from app.convert import leg_from_rest
    from robot.plans.circles import plan_circles
    from robot.workspace import Workspace

    leg = dict(thigh_mm=350, shank_mm=380, hip_min_deg=0, hip_max_deg=70, knee_min_deg=-130,
               knee_max_deg=-10)
    c = plan_circles(Workspace(leg_from_rest(**leg))).largest
    traj = {"kind": "circle", "center_mm": [c.center_m[0] * 1e3, c.center_m[1] * 1e3],
            "radius_mm": c.radius_m * 1e3 * 0.9, "period_s": 20.0}
    with httpx.Client(base_url=base, timeout=900) as cl:
        cl.post("/api/plans/circles", json={"leg": leg})
        r = cl.post("/api/validate", json={"leg": leg, "trajectory": traj})
        r.raise_for_status()


def _measure(b, base: str, args) -> dict[str, list[float]]:
    """The three figures of the console at ``base`` (each load in a new browser context)."""
    _warm(base)
    paint, fcp = [], []
    for _ in range(args.loads):
        ctx = b.new_context(viewport=VIEWPORT)
        page = ctx.new_page()
        page.add_init_script(_PAINT_PROBE)
        page.goto(base + "/")
        page.wait_for_function("() => window.__bench && window.__bench.paintMs !== undefined",
                               timeout=60000)
        paint.append(page.evaluate("window.__bench.paintMs"))
        fcp.append(page.evaluate(
            "(performance.getEntriesByName('first-contentful-paint')[0] || {}).startTime"
            " || NaN"))
        ctx.close()
    # 2. and 3. on one page
    ctx = b.new_context(viewport=VIEWPORT)
    page = ctx.new_page()
    page.goto(base + "/")
    page.wait_for_selector("#arc-S1", timeout=60000)
    page.wait_for_function("() => window.__rc && window.__rc.redraws > 0", timeout=60000)
    edits, own = [], []
    for i in range(args.edits + 5):
        r = page.evaluate(_EDIT, 320 + (i % 20))
        if r is None:
            raise RuntimeError("the workspace was not redrawn within 30 s of an edit")
        if i >= 5:  # after warm-up
            edits.append(r[0])
            if r[1] is not None:
                own.append(r[1])
    page.wait_for_timeout(300)
    vals = []
    for i in range(args.validations + 2):
        r = page.evaluate(_VALIDATE)
        if r is None:
            raise RuntimeError("no checklist within 60 s of Validate")
        if i >= 2:
            vals.append(r)
    ctx.close()
    return {"paint": paint, "fcp": fcp, "edits": edits, "own": own, "vals": vals}


def _rows(m: dict[str, list[float]]) -> list[list[str]]:
    paint = m["paint"]
    return [["first meaningful paint: cold load (workspace drawn)", "1", f"{paint[0]:.1f}", "",
             f"{paint[0]:.1f}", "<= 500"],
            ["first meaningful paint: reloads (workspace drawn)", *_stats(paint[1:]), "<= 500"],
            ["first contentful paint (chromium), all loads", *_stats(m["fcp"]), ""],
            ["leg edit -> redrawn workspace (next frame)", *_stats(m["edits"]), "p50 <= 50, p90 <= 100"],
            ["  the page's own stamp (window.__rc.lastRedrawMs)", *_stats(m["own"]), ""],
            ["Validate -> checklist shown (next frame)", *_stats(m["vals"]), "p50 <= 150"]]


def _run(p, args, raster: str) -> None:
    """Every figure for one way of painting: this tree, then ``--against``'s, one browser."""
    with tempfile.TemporaryDirectory() as tmp, live_server(Path(tmp)) as base:
        b = p.chromium.launch(executable_path="/usr/bin/chromium", args=ARGS + RASTER[raster])
        try:
            ours = _measure(b, base, args)
            theirs = None
            if args.against is not None:
                with tempfile.TemporaryDirectory() as tmp2, \
                        live_server(Path(tmp2), root=args.against.resolve()) as other:
                    theirs = _measure(b, other, args)
        finally:
            b.close()
    how = f"raster {raster}: {' '.join(RASTER[raster]) or 'as Debian starts chromium'}"
    table(f"Console in chromium (1440x900, real server, {how}): what a therapist waits for, ms",
          ["what", "n", "p50", "p90", "max", "target"], _rows(ours))
    if theirs is not None:
        table(f"The same, the checkout at {args.against} ({how}, same run, same machine)",
              ["what", "n", "p50", "p90", "max", "target"], _rows(theirs))
        r = [[a[0], f"{float(x[2]) / float(a[2]):.2f}"]
             for a, x in zip(_rows(ours), _rows(theirs), strict=True)]
        table(f"p50 of {args.against} / p50 of this tree ({how}; > 1: this tree is faster)",
              ["what", "ratio"], r)


def main(argv: list[str] | None = None) -> int:
    from playwright.sync_api import sync_playwright

    ap = argparse.ArgumentParser()
    ap.add_argument("--loads", type=int, default=8)
    ap.add_argument("--edits", type=int, default=40)
    ap.add_argument("--validations", type=int, default=15)
    ap.add_argument("--raster", choices=[*RASTER, "all"], default="all",
                    help="how page tiles are rasterised (see the module's docstring)")
    ap.add_argument("--against", type=Path, default=None,
                    help="another checkout (e.g. /work/main): measured in the same run, after this one, "
                         "with a server of its own code, and the p50 ratios printed")
    args = ap.parse_args(argv)
    with sync_playwright() as p:
        for raster in (list(RASTER) if args.raster == "all" else [args.raster]):
            _run(p, args, raster)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
