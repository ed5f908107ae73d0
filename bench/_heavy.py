"""The heaviest requests the work bounds allow (robot.bounds), shared by the memory test
(tests/app/test_bounds.py) and the benchmark (bench/bench_bounds.py)."""

from __future__ import annotations

import math

LEG = {"thigh_mm": 350, "shank_mm": 380, "hip_min_deg": 0, "hip_max_deg": 70,
       "knee_min_deg": -130, "knee_max_deg": -10}


def heaviest_requests() -> list[tuple[str, dict]]:
    """The heaviest requests the bounds allow: the most returned samples, the most given
    samples that fit in a 2 MiB body, a closed curve whose check grid is near the bound,
    and an ankle exercise with the most samples."""
    circle = {"kind": "circle", "center_mm": [450, -250], "radius_mm": 50, "period_s": 3600,
              "cycles": 1000}
    n = 40_000  # ~1.9 MiB of JSON
    t = [i * 0.01 for i in range(n)]
    pts = [[450 + 40 * math.sin(2 * math.pi * x / 40), -250 + 40 * math.cos(2 * math.pi * x / 40)]
           for x in t]
    samples = {"kind": "samples", "t_s": t, "points_mm": pts}
    w = [[450 + 60 * math.cos(a), -250 + 60 * math.sin(a)]
         for a in (2 * math.pi * i / 2000 for i in range(2000))]
    # ramp cells 25 us (a piece / 4): 2 x 40 s / 25 us ~ 3.2 M check points, under the bound
    closed = {"kind": "freeform", "waypoints_mm": w, "duration_s": 0.2, "closed": True,
              "cycles": 400, "ramp_s": 40}
    ankle = {"trajectory": {"kind": "ellipse", "center_deg": [0, 0], "radii_deg": [20, 10],
                            "period_s": 900, "cycles": 1}, "sample_hz": 37}  # 49 951 samples
    return [
        ("/api/validate", {"leg": LEG, "trajectory": circle, "sample_hz": 1000}),
        ("/api/validate", {"leg": LEG, "trajectory": samples}),
        ("/api/validate", {"leg": LEG, "trajectory": closed, "include_samples": False}),
        ("/api/ankle/validate", ankle),
    ]
