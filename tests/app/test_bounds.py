"""Bounded work per request, against a real server process (`python -m app serve`): the
four heaviest allowed requests at once keep its RSS under the documented budget
(robot.bounds.MEMORY_BUDGET_BYTES), /api/health answers meanwhile, and what is over a
bound is a 422 that says the bound."""

from __future__ import annotations

import math
import threading
import time

import httpx
import pytest

from bench._heavy import LEG, heaviest_requests
from robot.bounds import MAX_RETURNED_SAMPLES, MEMORY_BUDGET_BYTES

pytestmark = pytest.mark.xdist_group("bounds")


def rss_bytes(pid: int, key: str = "VmRSS") -> int:
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith(key + ":"):
                return int(line.split()[1]) * 1024
    raise RuntimeError(key)


def test_four_heaviest_requests_at_once_stay_under_the_memory_budget_and_health_answers(
        bounds_server):
    """... and a motion playing meanwhile is stopped by POST /api/playback/stop while they
    still run (Stop does not wait behind them), and comes to rest."""
    base, proc = bounds_server
    results: dict[int, httpx.Response] = {}
    c = httpx.post(base + "/api/plans/circles", json={"leg": LEG}, timeout=60).json()["largest"]
    play = {"leg": LEG, "trajectory": {"kind": "circle", "center_mm": c["center_mm"],
                                       "radius_mm": 0.8 * c["radius_mm"], "period_s": 8.0,
                                       "cycles": 20}}
    r = httpx.post(base + "/api/playback", json=play, timeout=60)
    assert r.status_code == 200 and r.json()["state"] == "playing", r.text

    def run(i, path, body):
        with httpx.Client(base_url=base, timeout=300) as c:
            results[i] = c.post(path, json=body)

    threads = [threading.Thread(target=run, args=(i, p, b)) for i, (p, b) in
               enumerate(heaviest_requests())]
    for th in threads:
        th.start()
    peak = 0
    answered = 0
    stopped = None  # (the answer, whether a heavy request still ran when it came)
    try:
        with httpx.Client(base_url=base, timeout=30) as c:
            while any(th.is_alive() for th in threads):
                peak = max(peak, rss_bytes(proc.pid))
                if c.get("/api/health").status_code == 200:
                    answered += 1
                if stopped is None and answered >= 2:
                    r = c.post("/api/playback/stop")
                    stopped = (r, any(th.is_alive() for th in threads))
                time.sleep(0.05)
    finally:  # the next test finds the server idle even when this one fails
        for th in threads:
            th.join()
    peak = max(peak, rss_bytes(proc.pid, "VmHWM"))
    print(f"peak RSS {peak / 1e6:.0f} MB, health answered {answered} times")
    assert answered >= 3  # health kept answering while the four ran
    assert peak < MEMORY_BUDGET_BYTES, f"peak RSS {peak / 1e6:.0f} MB"
    for i, r in results.items():
        assert r.status_code == 200, (i, r.text[:300])
    assert stopped is not None, "the four ended before Stop was sent"
    r, during = stopped
    assert r.status_code == 200 and r.json()["state"] in ("stopping", "idle"), r.text
    assert during, "Stop answered only after the four heaviest requests had ended"
    deadline = time.monotonic() + 60
    while httpx.get(base + "/api/playback", timeout=30).json()["state"] != "idle":
        assert time.monotonic() < deadline, "the stopped motion never came to rest"
        time.sleep(0.1)
    circle = results[0].json()
    assert circle["n_samples"] == MAX_RETURNED_SAMPLES
    assert results[2].json()["checked"]["points"] > 1_000_000


def test_a_request_over_a_bound_is_a_422_that_says_the_bound(bounds_server):
    base, _ = bounds_server
    w = [[450 + 60 * math.cos(a), -250 + 60 * math.sin(a)]
         for a in (2 * math.pi * i / 4000 for i in range(4000))]
    over = {"kind": "freeform", "waypoints_mm": w, "duration_s": 0.1, "closed": True,
            "cycles": 1000, "ramp_s": 100}
    r = httpx.post(base + "/api/validate", json={"leg": LEG, "trajectory": over}, timeout=60)
    assert r.status_code == 422
    assert "4000000 internal check points" in r.json()["detail"][0]["allowed"]
    r = httpx.post(base + "/api/plans/fastest", json={"leg": LEG, "trajectory": heaviest_requests()[2][1]
                                                     ["trajectory"]}, timeout=60)
    assert r.status_code == 422
    assert "check points" in r.json()["detail"][0]["allowed"]


@pytest.fixture(scope="module")
def bounds_server(tmp_path_factory):
    import subprocess
    import sys

    from tests.conftest import ROOT, free_port, wait_for

    port = free_port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "app", "serve", "--host", "127.0.0.1", "--port", str(port),
         "--data-dir", str(tmp_path_factory.mktemp("bounds")), "--log-level", "warning"], cwd=ROOT)
    base = f"http://127.0.0.1:{port}"
    try:
        wait_for(base + "/api/health", proc, timeout_s=180)
        yield base, proc
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
