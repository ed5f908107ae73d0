"""Bounded work under load, against a real server process.

    python -m bench bounds

The four heaviest allowed requests (bench/_heavy.py) run at once while GET /api/health
is polled: its latency p50/p99 (target p99 <= 100 ms) and the server's peak RSS (budget
robot.bounds.MEMORY_BUDGET_BYTES, 1 GB), side by side with health alone; and how long
POST /api/playback/stop takes to answer, and the motion to come to rest, with a circle
playing, idle and during the four.
"""

from __future__ import annotations

import socket
import subprocess
import sys
import tempfile
import threading
import time

import httpx

from bench._heavy import LEG, heaviest_requests
from bench._util import ROOT, percentile, table
from robot.bounds import MAX_HEAVY_REQUESTS, MEMORY_BUDGET_BYTES


def _rss(pid: int, key: str) -> int:
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith(key + ":"):
                return int(line.split()[1]) * 1024
    return 0


def _health(c: httpx.Client, n: int | None, until=None) -> list[float]:
    lat = []
    while (n is not None and len(lat) < n) or (until is not None and until()):
        t0 = time.perf_counter()
        c.get("/api/health")
        lat.append(time.perf_counter() - t0)
        time.sleep(0.01)
    return lat


def _play(c: httpx.Client) -> None:
    got = c.post("/api/plans/circles", json={"leg": LEG}).json()["largest"]
    body = {"leg": LEG, "trajectory": {"kind": "circle", "center_mm": got["center_mm"],
                                       "radius_mm": 0.8 * got["radius_mm"], "period_s": 8.0,
                                       "cycles": 20}}
    r = c.post("/api/playback", json=body)
    r.raise_for_status()
    time.sleep(1.0)  # past its start


def _stop(c: httpx.Client) -> tuple[float, float]:
    """(s to answer POST /api/playback/stop, s until the motion is at rest)."""
    t0 = time.perf_counter()
    c.post("/api/playback/stop").raise_for_status()
    answered = time.perf_counter() - t0
    while c.get("/api/playback").json()["state"] != "idle":
        time.sleep(0.01)
    return answered, time.perf_counter() - t0


def main() -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with tempfile.TemporaryDirectory() as tmp:
        proc = subprocess.Popen([sys.executable, "-m", "app", "serve", "--port", str(port),
                                 "--data-dir", tmp, "--log-level", "warning"], cwd=ROOT)
        base = f"http://127.0.0.1:{port}"
        try:
            for _ in range(1800):
                try:
                    if httpx.get(base + "/api/health", timeout=1).status_code == 200:
                        break
                except httpx.HTTPError:
                    pass
                time.sleep(0.1)
            reqs = heaviest_requests()
            with httpx.Client(base_url=base, timeout=600) as c:
                for path, body in reqs:  # warm: compile, caches
                    c.post(path, json=body)
                idle = _health(c, 200)
                stops_idle = []
                for _ in range(3):
                    _play(c)
                    stops_idle.append(_stop(c))
                _play(c)
                rss0 = _rss(proc.pid, "VmRSS")
                times: dict[int, float] = {}

                def run(i, path, body):
                    with httpx.Client(base_url=base, timeout=600) as cc:
                        t0 = time.perf_counter()
                        cc.post(path, json=body)
                        times[i] = time.perf_counter() - t0

                threads = [threading.Thread(target=run, args=(i, p, b)) for i, (p, b) in enumerate(reqs)]
                t0 = time.perf_counter()
                for th in threads:
                    th.start()
                busy = _health(c, None, until=lambda: time.perf_counter() < t0 + 1.0)
                stop_busy = _stop(c)
                stop_during = any(th.is_alive() for th in threads)
                busy += _health(c, None, until=lambda: any(th.is_alive() for th in threads))
                wall = time.perf_counter() - t0
                peak = _rss(proc.pid, "VmHWM")
        finally:
            proc.terminate()
            proc.wait(timeout=10)
    ms = [[f"{percentile(x, q) * 1e3:.1f}" for q in (50, 90, 99)] + [str(len(x))] for x in (idle, busy)]
    table("GET /api/health latency (ms)", ["", "p50", "p90", "p99", "n"],
          [["idle", *ms[0]], [f"during the {len(reqs)} heaviest requests at once", *ms[1]]])
    table(f"the {len(reqs)} heaviest requests at once (at most {MAX_HEAVY_REQUESTS} run together)",
          ["request", "time (s)"],
          [[f"{p} #{i}", f"{times.get(i, float('nan')):.2f}"] for i, (p, _) in enumerate(reqs)]
          + [["all, wall", f"{wall:.2f}"]])
    table("POST /api/playback/stop with a circle playing (s)", ["", "answered", "at rest", "n"],
          [["idle (worst of 3)", f"{max(a for a, _ in stops_idle):.3f}",
            f"{max(b for _, b in stops_idle):.3f}", "3"],
           [f"during the {len(reqs)} heaviest requests"
            + ("" if stop_during else " (they had ended: not a figure under load)"),
            f"{stop_busy[0]:.3f}", f"{stop_busy[1]:.3f}", "1"]])
    print(f"server RSS: {rss0 / 1e6:.0f} MB before, peak {peak / 1e6:.0f} MB "
          f"(budget {MEMORY_BUDGET_BYTES / 1e6:.0f} MB)")


if __name__ == "__main__":
    main()
