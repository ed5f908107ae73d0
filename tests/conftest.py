"""Shared fixtures: an in-process client, a real uvicorn server on a free port, legs."""

from __future__ import annotations

import contextlib
import math
import os
import re
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest
from hypothesis import HealthCheck
from hypothesis import settings as hypothesis_settings
from hypothesis.database import DirectoryBasedExampleDatabase

ROOT = Path(__file__).resolve().parent.parent

# -- hypothesis: a fixed profile in CI, random exploration locally ---------------------------
# HYPOTHESIS_PROFILE=ci (.ci/run sets it): the same examples on every run (derandomized,
# no example database), each failure printed with the blob that reproduces it.  "dev" (the
# default): new random examples each run, failures replayed from .hypothesis/.  In both, no
# per-example deadline and no "too slow" health check: they time the machine, which is
# shared and loaded in CI, and would make the suite flicker.  A test's own @settings
# (max_examples, ...) still applies on top of the profile.
hypothesis_settings.register_profile(
    "ci", derandomize=True, database=None, max_examples=100, deadline=None, print_blob=True,
    suppress_health_check=[HealthCheck.too_slow])
# "dev" names derandomize and its database: hypothesis's own default turns derandomized
# when it sees a CI variable, and a profile inherits that default (seen in CI: "dev" drew
# the same examples twice).
hypothesis_settings.register_profile(
    "dev", derandomize=False, database=DirectoryBasedExampleDatabase(".hypothesis/examples"),
    max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
HYPOTHESIS_PROFILE = os.environ.get("HYPOTHESIS_PROFILE", "dev")
if HYPOTHESIS_PROFILE not in ("ci", "dev"):
    raise pytest.UsageError(f"HYPOTHESIS_PROFILE={HYPOTHESIS_PROFILE!r}: use 'ci' or 'dev'")
hypothesis_settings.load_profile(HYPOTHESIS_PROFILE)
@pytest.hookimpl(tryfirst=True)  # before xdist's loadgroup hook adds "@group" to the ids
def pytest_collection_modifyitems(items):
    """Every test has a node id of its own.

    schemathesis's items (``test_api[GET /api/health]``, one per operation) all came with
    the node id ``tests/contract/test_schemathesis.py::test_api`` (schemathesis 4.32 under pytest 9).
    ``--dist loadgroup`` keys its work queue by node id, so under ``make test`` only the
    first operation ran and the other 96 were silently left out (CI's count: 1529 of 1625
    collected).  Each gets its name back here; any other duplicate id stops the run."""
    for item in items:
        if type(item).__name__ == "SchemathesisFunction" and item.nodeid.rsplit("::", 1)[-1] != item.name:
            nodeid = f"{item.parent.nodeid}::{item.name}"
            if hasattr(item, "_id"):  # pytest 9: a structured id
                from _pytest.nodeid import coerce_node_id

                item._id = coerce_node_id(nodeid)
            else:
                item._nodeid = nodeid
    seen: set[str] = set()
    duplicates = sorted({i.nodeid for i in items if i.nodeid in seen or seen.add(i.nodeid)})
    if duplicates:
        raise pytest.UsageError(f"tests share a node id (xdist would run only one): {duplicates[:5]}")


#: Debian's chromium, driven by Playwright; swiftshader gives viser the WebGL it needs.
#: The page itself is painted and composited on the CPU (--disable-gpu-rasterization undoes
#: Debian's --enable-gpu-rasterization from /etc/chromium.d/default-flags;
#: --disable-gpu-compositing), chromium's own software paths: in SwiftShader, the emulated
#: GPU, one frame's swap took 50-500 ms on two CPUs (bench/bench_browser.py measures the
#: three ways side by side).  WebGL (viser's 3D view) still renders in SwiftShader.
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
CHROMIUM_ARGS = ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                 "--disable-gpu-rasterization", "--disable-gpu-compositing",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync",
                 "--no-first-run"]
ARTIFACTS = Path(os.environ.get("REHAB_ARTIFACTS", ROOT / "artifacts"))

SIM_LEG = {  # seed 001 simulation: thigh 420, calf 330, hip 10..70, knee -110..-10
    "thigh_mm": 420.0, "shank_mm": 330.0,
    "hip_min_deg": 10.0, "hip_max_deg": 70.0,
    "knee_min_deg": -110.0, "knee_max_deg": -10.0,
}
ORTHOSIS_LEG = {
    "thigh_mm": 350.0, "shank_mm": 380.0,
    "hip_min_deg": 0.0, "hip_max_deg": 70.0,
    "knee_min_deg": -130.0, "knee_max_deg": -10.0,
}
#: the same legs in SI, as :func:`robot.make_leg` takes them
SIM_LEG_SI = {"thigh_m": 0.42, "shank_m": 0.33, "hip_min_rad": math.radians(10.0),
              "hip_max_rad": math.radians(70.0), "knee_min_rad": math.radians(-110.0),
              "knee_max_rad": math.radians(-10.0)}
ORTHOSIS_LEG_SI = {"thigh_m": 0.35, "shank_m": 0.38, "hip_min_rad": 0.0,
                   "hip_max_rad": math.radians(70.0), "knee_min_rad": math.radians(-130.0),
                   "knee_max_rad": math.radians(-10.0)}


@pytest.fixture(scope="session")
def artifacts() -> Path:
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    return ARTIFACTS


@pytest.fixture(scope="session")
def app(tmp_path_factory):
    from app.main import create_app
    from app.settings import Settings

    return create_app(Settings(data_dir=tmp_path_factory.mktemp("app-data")))


@pytest.fixture(scope="session")
def client(app):
    from fastapi.testclient import TestClient

    with TestClient(app) as c:
        yield c


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(url: str, proc: subprocess.Popen, timeout_s: float = 180.0) -> None:
    """Poll ``url`` until it answers 200 (or the process exits).  The timeout is generous:
    it ends as soon as the server is up, and a loaded CI machine took over 30 s to start
    one (importing pinocchio and numba)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"server exited with {proc.returncode}")
        try:
            if httpx.get(url, timeout=1.0).status_code == 200:
                return
        except httpx.HTTPError:
            pass
        time.sleep(0.1)
    raise TimeoutError(url)


@contextlib.contextmanager
def serve_in_thread(app, **config):
    """Serve ``app`` with uvicorn on a free loopback port in a thread (lifespan on);
    yields the base URL and stops the server afterwards."""
    import threading

    import uvicorn

    port = free_port()
    cfg = {"log_level": "warning", "lifespan": "on", "ws_per_message_deflate": False, **config}
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, **cfg))
    thread = threading.Thread(target=server.run, name=f"test-uvicorn-{port}", daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not server.started:
        if time.monotonic() > deadline or not thread.is_alive():
            raise RuntimeError("uvicorn did not start")
        time.sleep(0.05)
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        server.should_exit = True
        thread.join(15)


@pytest.fixture(scope="session")
def live_server(tmp_path_factory):
    """The real console: `python -m app serve` on a free loopback port."""
    port = free_port()
    data = tmp_path_factory.mktemp("data")
    proc = subprocess.Popen(
        [sys.executable, "-m", "app", "serve", "--host", "127.0.0.1", "--port", str(port),
         "--data-dir", str(data), "--log-level", "warning"],
        cwd=ROOT,
    )
    base = f"http://127.0.0.1:{port}"
    try:
        wait_for(base + "/api/health", proc)
        yield base
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()


_FUNCTION = re.compile(r"\s*(async\s+)?(function\b|\(?[\w$,\s]*\)?\s*=>)")


def _function_form(expression: str) -> str:
    """A Playwright predicate as a function: ``"x === 1"`` -> ``"() => (x === 1)"``."""
    return expression if _FUNCTION.match(expression) else f"() => ({expression})"


def _poll_predicates_as_functions() -> None:
    """The pages run under a Content-Security-Policy without ``'unsafe-eval'``.
    Playwright's ``wait_for_function`` re-evaluates a bare expression predicate with
    ``eval`` in the page at each poll, which that policy refuses (an EvalError as soon as
    the first check is false); a function predicate is compiled by the browser's
    debugger protocol instead.  So every predicate is handed over as a function."""
    try:
        from playwright._impl import frame as pw_frame
    except ImportError:
        return
    original = pw_frame.Frame.wait_for_function
    if getattr(original, "polls_functions", False):
        return

    async def wait_for_function(self, expression, *args, **kwargs):
        return await original(self, _function_form(expression), *args, **kwargs)

    wait_for_function.polls_functions = True
    pw_frame.Frame.wait_for_function = wait_for_function


_poll_predicates_as_functions()


@pytest.fixture(scope="module")
def browser():
    """Headless Debian chromium (per module: Playwright's sync API holds an event loop).

    Skipped where playwright or chromium is missing, except in CI (``CI`` set), where
    that is an error: ``.ci/run`` installs both."""
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        if os.environ.get("CI"):
            raise
        pytest.skip("playwright is not installed")
    if not os.path.exists(CHROMIUM):
        if os.environ.get("CI"):
            raise RuntimeError("CI must have Debian's chromium (.ci/run installs it)")
        pytest.skip("chromium is not installed (apt-get install -y chromium)")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        yield b
        b.close()


def filled_fraction(png: bytes, box: tuple[int, int, int, int] | None = None) -> float:
    """Share of ``box`` (x0, y0, x1, y1 in pixels; default the whole image) of a
    screenshot that is clearly not the background (its lightest colour): how much of a
    3D view has been drawn.  1.0 without PIL."""
    try:
        import io

        import numpy as np
        from PIL import Image
    except ImportError:
        return 1.0
    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=float)
    if box is not None:
        x0, y0, x1, y1 = box
        img = img[y0:y1, x0:x1]
    bg = img.reshape(-1, 3).max(axis=0)
    return float((np.abs(img - bg).sum(axis=-1) > 90).mean())
