"""Workspace membership throughput and POST /api/workspace latency.

    python bench/bench_foundation.py

* ``contains`` over 10^6 points against a per-point loop of closed-form IK plus
  pinocchio forward kinematics (the way one would check a point with the model alone),
  measured in the same run; targets: >= 15 M points/s and >= 20x the loop.
* ``POST /api/workspace`` over real HTTP to a running console: p50 (target <= 5 ms),
  and in-process (TestClient) for comparison.
"""

from __future__ import annotations

import math
import tempfile
import time
from pathlib import Path

import httpx
import numpy as np

from app.convert import leg_from_rest
from bench._util import best_of, live_server, percentile, table
from robot.model import build_model
from robot.workspace import Workspace

LEG = dict(thigh_mm=420, shank_mm=330, hip_min_deg=10, hip_max_deg=70, knee_min_deg=-110, knee_max_deg=-10)


def per_point_loop(leg, model, pts: np.ndarray) -> np.ndarray:
    l1, l2 = leg.thigh_m, leg.shank_m
    (h0, h1), (k0, k1) = leg.hip_range_rad, leg.knee_range_rad
    out = np.zeros(len(pts), dtype=bool)
    q = np.zeros(3)
    for i, (x, y) in enumerate(pts):
        c = (x * x + y * y - l1 * l1 - l2 * l2) / (2 * l1 * l2)
        if not -1.0 <= c <= 1.0:
            continue
        k = -math.acos(c)
        h = math.atan2(y, x) - math.atan2(l2 * math.sin(k), l1 + l2 * math.cos(k))
        q[0], q[1] = h, k
        p = model.ankle_position(q)  # pinocchio forward kinematics
        out[i] = h0 <= h <= h1 and k0 <= k <= k1 and abs(p[0] - x) < 1e-9
    return out


def main() -> None:
    leg = leg_from_rest(**LEG, device="llr-ro-2018")
    ws = Workspace(leg)
    model = build_model(leg)
    rng = np.random.default_rng(0)
    pts = rng.uniform([-0.8, -0.8], [0.8, 0.8], (1_000_000, 2))
    t_vec = best_of(lambda: ws.contains(pts))
    n_loop = 20_000
    t0 = time.perf_counter()
    loop_ans = per_point_loop(leg, model, pts[:n_loop])
    t_loop = (time.perf_counter() - t0) / n_loop * len(pts)
    agree = bool((loop_ans == ws.contains(pts[:n_loop])).all())
    table(
        "contains() over 10^6 points",
        ["method", "time (s)", "points/s", "ratio"],
        [
            [
                "vectorised contains",
                f"{t_vec:.4f}",
                f"{len(pts) / t_vec / 1e6:.1f} M",
                f"{t_loop / t_vec:.0f}x",
            ],
            [
                "loop: IK + pinocchio FK",
                f"{t_loop:.2f} (from {n_loop})",
                f"{len(pts) / t_loop / 1e6:.3f} M",
                "1x",
            ],
        ],
    )
    print(f"answers agree on the looped points: {agree}")

    body = {"leg": LEG, "device": "llr-ro-2018"}
    with tempfile.TemporaryDirectory() as tmp, live_server(Path(tmp)) as base:
        with httpx.Client(base_url=base, timeout=10) as c:
            for _ in range(20):
                c.post("/api/workspace", json=body)
            lat = []
            for _ in range(300):
                t0 = time.perf_counter()
                r = c.post("/api/workspace", json=body)
                lat.append(time.perf_counter() - t0)
                assert r.status_code == 200
    from fastapi.testclient import TestClient

    from app.main import create_app

    tc = TestClient(create_app())
    inproc = []
    for _ in range(300):
        t0 = time.perf_counter()
        tc.post("/api/workspace", json=body)
        inproc.append(time.perf_counter() - t0)
    table(
        "POST /api/workspace (300 requests after 20 warm-up)",
        ["path", "p50 (ms)", "p90 (ms)", "p99 (ms)"],
        [
            ["real HTTP (uvicorn, loopback)", *(f"{percentile(lat, q) * 1e3:.2f}" for q in (50, 90, 99))],
            ["in-process TestClient", *(f"{percentile(inproc, q) * 1e3:.2f}" for q in (50, 90, 99))],
        ],
    )


if __name__ == "__main__":
    main()
