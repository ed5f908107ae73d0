"""Planner and validator speed.

    python bench/bench_plans.py

* circles + lines for one leg: p50 (target <= 20 ms);
* full validation (all checks including torque) of 10^5 and 10^6 samples against a
  per-sample loop with pinocchio (IK + Jacobian solve + rnea per sample) in the same run
  (targets: >= 5 M samples/s, >= 20x the loop, 10^6 at most 12x the time of 10^5);
* continuous-time validation (robot.validation.validate_motion: every limit certified
  at every instant, the bound between check points included): internal check points
  per second (every point the compiled passes evaluate, refinement included) and seconds
  of motion validated per second, against the same per-sample pinocchio loop per check
  point (targets: >= 5 M check points/s, aim 15 M; >= 20x the loop);
* the two validations above on one thread and on the default number of threads
  (robot._threads: the compiled passes hold no GIL), alternately in the same run, with
  their ratio;
* POST /api/validate for a 3,000-sample circle, samples included, over real HTTP: p50
  (target <= 10 ms).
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
from robot import _threads, forward_kinematics
from robot.model import build_model
from robot.plans.circles import plan_circles
from robot.plans.lines import plan_lines
from robot.plans.trajectory import CircleTrajectory, FreeformTrajectory, SampledTrajectory, Samples
from robot.validation import validate, validate_motion
from robot.workspace import Workspace

LEG = dict(thigh_mm=350, shank_mm=380, hip_min_deg=0, hip_max_deg=70, knee_min_deg=-130, knee_max_deg=-10)


def samples_of(leg, n: int) -> Samples:
    """n samples of a smooth joint-space path (analytic p, v, a)."""
    t = np.linspace(0.0, n / 100.0, n)
    w = 2 * np.pi / 20.0
    h = 0.6 + 0.3 * np.sin(w * t)
    k = -1.2 + 0.4 * np.cos(w * t)
    hd, kd = 0.3 * w * np.cos(w * t), -0.4 * w * np.sin(w * t)
    hdd, kdd = -0.3 * w * w * np.sin(w * t), -0.4 * w * w * np.cos(w * t)
    l1, l2 = leg.thigh_m, leg.shank_m
    p = forward_kinematics(leg, h, k)
    s1, c1, s12, c12 = np.sin(h), np.cos(h), np.sin(h + k), np.cos(h + k)
    v = np.column_stack([-l1 * s1 * hd - l2 * s12 * (hd + kd), l1 * c1 * hd + l2 * c12 * (hd + kd)])
    a = np.column_stack(
        [
            -l1 * (c1 * hd**2 + s1 * hdd) - l2 * (c12 * (hd + kd) ** 2 + s12 * (hdd + kdd)),
            -l1 * (s1 * hd**2 - c1 * hdd) - l2 * (s12 * (hd + kd) ** 2 - c12 * (hdd + kdd)),
        ]
    )
    return Samples(t, p, v, a)


def pinocchio_loop(leg, model, s: Samples, n: int) -> float:
    l1, l2 = leg.thigh_m, leg.shank_m
    t0 = time.perf_counter()
    for i in range(n):
        x, y = s.p_m[i]
        k = -math.acos((x * x + y * y - l1 * l1 - l2 * l2) / (2 * l1 * l2))
        h = math.atan2(y, x) - math.atan2(l2 * math.sin(k), l1 + l2 * math.cos(k))
        q = np.array([h, k, 0.0])
        J = model.jacobian(q).matrix
        qd2 = np.linalg.solve(J, s.v_m_s[i])
        # Jdot qd: centripetal terms
        hd, kd = qd2
        acc = (
            s.a_m_s2[i]
            + l1 * hd * hd * np.array([math.cos(h), math.sin(h)])
            + l2 * (hd + kd) ** 2 * np.array([math.cos(h + k), math.sin(h + k)])
        )
        qdd2 = np.linalg.solve(J, acc)
        tau = model.rnea(q, np.array([hd, kd, 0.0]), np.array([qdd2[0], qdd2[1], 0.0]))
        _ = bool(abs(tau[0]) < 150 and abs(hd) < 1.0)
    return time.perf_counter() - t0


def main() -> None:
    leg = leg_from_rest(**LEG)
    lat = []
    for _ in range(60):
        t0 = time.perf_counter()
        ws = Workspace(leg)  # a fresh workspace each time: nothing cached between legs
        plan_circles(ws)
        plan_lines(ws)
        lat.append(time.perf_counter() - t0)
    table(
        "circles + lines for one leg (60 runs)",
        ["p50 (ms)", "p90 (ms)"],
        [[f"{percentile(lat, 50) * 1e3:.2f}", f"{percentile(lat, 90) * 1e3:.2f}"]],
    )

    model = build_model(leg)
    n_loop = 5_000
    s = samples_of(leg, n_loop)
    t_loop = pinocchio_loop(leg, model, s, n_loop) / n_loop
    # every figure on one thread and on the default threads, alternately in one run
    many = _threads.threads()
    counts = (1, many) if many > 1 else (1,)
    rows = []
    times = {}
    for n in (100_000, 1_000_000):
        s = samples_of(leg, n)
        rep = validate(leg, s)
        for th in counts:
            _threads.set_threads(th)
            t = best_of(lambda s=s: validate(leg, s), repeat=3)
            times[n, th] = t
            rows.append([f"validate, {n:,} samples, {th} thread{'s' if th > 1 else ''}",
                         f"{t:.4f}", f"{n / t / 1e6:.2f} M", f"{t_loop * n / t:.0f}x",
                         f"{times[n, 1] / t:.2f}x", f"valid={rep.valid}"])
    _threads.set_threads(many)
    rows.append([f"pinocchio loop ({n_loop:,} samples)", f"{t_loop * 1e5:.2f} per 10^5",
                 f"{1 / t_loop / 1e6:.3f} M", "1x", "", ""])
    table("full validation (all checks incl. torque)",
          ["what", "time (s)", "samples/s", "vs loop", "vs 1 thread", ""], rows)
    print(f"scaling: 10^6 takes {times[1_000_000, many] / times[100_000, many]:.1f}x the time "
          f"of 10^5 on {many} thread(s) (target <= 12x)")

    # continuous time: the motions' own check grids
    c0 = np.array([0.45, -0.25])
    ts = np.arange(200_000) * 0.01
    ph = 2 * np.pi * ts / 20 - 0.5 * np.pi  # from rest: the spline starts and stops at rest
    env = np.sin(np.pi * ts / ts[-1])[:, None] ** 2
    pts = c0 + 0.04 * np.stack([np.cos(ph), np.sin(ph) + 1], -1) * env
    ang = 2 * np.pi * np.arange(2000) / 2000
    closed = FreeformTrajectory(c0 + 0.06 * np.stack([np.cos(ang), np.sin(ang)], -1), 20.0,
                                closed=True, cycles=400, ramp_s=2000.0)
    motions = [
        ("samples: 200,000 given (clamped C2 spline)", SampledTrajectory(ts, pts)),
        ("closed curve: 2,000 waypoints, 400 laps, long ramps", closed),
        ("circle: 1,000 laps of 20 s", CircleTrajectory(tuple(c0), 0.05, 20.0, cycles=1000)),
    ]
    crow = []
    for label, m in motions:
        rep = validate_motion(leg, m, sample_hz=1, max_samples=2)
        pts_n = rep.checked["points"]
        base = None
        for th in counts:
            _threads.set_threads(th)
            t = best_of(lambda m=m: validate_motion(leg, m, sample_hz=1, max_samples=2), repeat=3)
            base = base or t
            crow.append([f"{label}, {th} thread{'s' if th > 1 else ''}", f"{pts_n:,}", f"{t:.3f}",
                         f"{pts_n / t / 1e6:.2f} M", f"{m.total_duration_s / t:,.0f}",
                         f"{t_loop * pts_n / t:.0f}x", f"{base / t:.2f}x", f"valid={rep.valid}"])
        _threads.set_threads(many)
    table("continuous-time validation (every instant certified; check points include refinement)",
          ["motion", "check points", "time (s)", "check points/s", "motion s per s", "vs loop",
           "vs 1 thread", ""],
          crow)

    ws = Workspace(leg)
    c = plan_circles(ws).largest
    body = {
        "leg": LEG,
        "trajectory": {
            "kind": "circle",
            "center_mm": [c.center_m[0] * 1e3, c.center_m[1] * 1e3],
            "radius_mm": c.radius_m * 1e3 * 0.9,
            "period_s": 20.0,
        },
    }
    n_samp = len(
        CircleTrajectory(center_m=c.center_m, radius_m=c.radius_m * 0.9, period_s=20.0).sample()
    )
    with tempfile.TemporaryDirectory() as tmp, live_server(Path(tmp)) as base:
        with httpx.Client(base_url=base, timeout=10) as cl:
            for _ in range(20):
                cl.post("/api/validate", json=body)
            lat = []
            for _ in range(200):
                t0 = time.perf_counter()
                r = cl.post("/api/validate", json=body)
                lat.append(time.perf_counter() - t0)
            size = len(r.content)
    table(
        f"POST /api/validate, {n_samp}-sample circle, samples included ({size / 1e3:.0f} kB answer)",
        ["p50 (ms)", "p90 (ms)", "p99 (ms)"],
        [[f"{percentile(lat, q) * 1e3:.2f}" for q in (50, 90, 99)]],
    )


if __name__ == "__main__":
    main()
