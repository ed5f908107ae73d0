"""Time-optimal timing against uniform scaling, side by side in one run.

    python -m bench timing

For the largest circle, the longest line and 20 random drawn curves (seeded) of one leg:
the shortest total duration that passes every check with uniform scaling
(:func:`robot.plans.fastest.fastest_safe`) and with the time-optimal timing
(:func:`robot.plans.timeopt.time_optimal`), their ratio, and the time each takes to
compute (p50 over the drawn curves; target for time-optimal <= 50 ms a drawn curve).
Both answers are validated over continuous time (each function validates its own).
"""

from __future__ import annotations

import math
import time

import numpy as np

from app.convert import leg_from_rest
from bench._util import percentile, table
from robot import forward_kinematics
from robot.plans.circles import plan_circles
from robot.plans.fastest import fastest_safe
from robot.plans.lines import plan_lines
from robot.plans.timeopt import time_optimal
from robot.plans.trajectory import CircleTrajectory, FreeformTrajectory, LineTrajectory
from robot.workspace import Workspace

LEG = dict(thigh_mm=350, shank_mm=380, hip_min_deg=0, hip_max_deg=70, knee_min_deg=-130,
           knee_max_deg=-10)


def drawn_curves(leg, n: int, seed: int = 0) -> list[FreeformTrajectory]:
    """``n`` random open curves of 4-7 waypoints drawn inside the workspace (joint-space
    points 5 % inside the ROM; a curve whose smoothing leaves the workspace is redrawn)."""
    rng = np.random.default_rng(seed)
    ws = Workspace(leg)
    out = []
    h0, h1 = leg.hip_range_rad
    k0, k1 = leg.knee_range_rad
    while len(out) < n:
        m = int(rng.integers(4, 8))
        h = rng.uniform(h0 + 0.05 * (h1 - h0), h1 - 0.05 * (h1 - h0), m)
        k = rng.uniform(k0 + 0.05 * (k1 - k0), k1 - 0.05 * (k1 - k0), m)
        w = forward_kinematics(leg, h, k)
        if np.min(np.linalg.norm(np.diff(w, axis=0), axis=1)) < 0.02:
            continue
        tr = FreeformTrajectory(w, 5.0)
        p, _, _ = tr.evaluate(np.linspace(0.0, tr.duration_s, 400))
        if ws.contains(p).all():
            out.append(tr)
    return out


def _timed(fn):
    t0 = time.perf_counter()
    r = fn()
    return r, time.perf_counter() - t0


def main() -> None:
    leg = leg_from_rest(**LEG)
    ws = Workspace(leg)
    c = plan_circles(ws).largest
    ln = plan_lines(ws).longest
    cases = [("largest circle", CircleTrajectory(c.center_m, c.radius_m, 10.0)),
             ("longest line", LineTrajectory(ln.start_m, ln.end_m, 10.0))]
    cases += [(f"drawn curve {i + 1}", tr) for i, tr in enumerate(drawn_curves(leg, 20))]
    time_optimal(leg, cases[0][1])  # warm up the compiled passes and toppra
    rows, ratios, t_opt, t_uni = [], [], [], []
    for name, tr in cases:
        u, tu = _timed(lambda tr=tr: fastest_safe(leg, tr))
        o, to = _timed(lambda tr=tr: time_optimal(leg, tr))
        du = u.trajectory.total_duration_s if u.feasible else math.nan
        do = o.duration_s if o.feasible else math.nan
        ratio = do / du
        rows.append([name, f"{du:.2f}", f"{do:.2f}", f"{ratio:.3f}", f"{o.backoff:.3f}",
                     f"{tu * 1e3:.0f}", f"{to * 1e3:.0f}"])
        if name.startswith("drawn"):
            ratios.append(ratio)
            t_opt.append(to)
            t_uni.append(tu)
    table("time-optimal vs uniform scaling: shortest total duration that passes (s)",
          ["motion", "uniform s", "time-opt s", "ratio", "backoff", "uniform ms", "time-opt ms"],
          rows)
    print(f"\ndrawn curves: ratio p50 {percentile(ratios, 50):.3f}, max {max(ratios):.3f}; "
          f"compute p50 time-optimal {percentile(t_opt, 50) * 1e3:.0f} ms (target <= 50 ms), "
          f"uniform {percentile(t_uni, 50) * 1e3:.0f} ms")


if __name__ == "__main__":
    main()
