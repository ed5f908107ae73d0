"""Throughput of the closed-form inverse dynamics against a per-sample pinocchio loop.

    python bench/bench_dynamics.py [--sizes 100000 1000000] [--repeat 5] [--loop-max N]

Prints one table: for each sample count, the vectorised :func:`robot.model.inverse_dynamics`
(full hip-knee-ankle in one thread and with its default worker threads, and the hip-knee
convenience with the ankle held at 0, default threads) and a Python
loop calling ``pinocchio.rnea`` once per sample (:meth:`robot.model.LegModel.rnea`), in
samples per second, the speed-up over the loop, and the largest torque difference
between the two (N m).  The vectorised timings are the best of ``--repeat`` runs (and of
at least half a second of runs); the loop runs once, over at most ``--loop-max`` samples
(default: all of them).
Figures, not assertions: nothing here fails on a slow machine.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np
import pinocchio as pin

from app.convert import leg_from_rest
from robot.model import build_model, inverse_dynamics, inverse_dynamics_hip_knee


def _best(fn, repeat: int, min_total_s: float = 0.5) -> float:
    """Best wall time of at least ``repeat`` runs and at least ``min_total_s`` of runs."""
    fn()  # warm-up (caches, constants)
    best, spent, runs = float("inf"), 0.0, 0
    while runs < repeat or spent < min_total_s:
        t0 = time.perf_counter()
        fn()
        dt = time.perf_counter() - t0
        best, spent, runs = min(best, dt), spent + dt, runs + 1
    return best


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[100_000, 1_000_000])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--loop-max", type=int, default=None,
                    help="cap on the samples of the pinocchio loop (default: all)")
    args = ap.parse_args(argv)

    leg = leg_from_rest(thigh_mm=350, shank_mm=380, hip_min_deg=0, hip_max_deg=70,
                        knee_min_deg=-130, knee_max_deg=-10, body_mass_kg=75)
    model = build_model(leg)
    rng = np.random.default_rng(0)
    warm = rng.uniform(-1.0, 1.0, (200_000, 3))
    _best(lambda: inverse_dynamics(leg, warm, warm, warm), 3, 0.3)  # CPU clocks, allocator

    print(f"inverse dynamics, orthosis-2014 leg 350/380 mm, 75 kg; numpy {np.__version__}, "
          f"pinocchio {pin.__version__}, {platform.machine()}, {os.cpu_count()} CPUs")
    header = f"{'samples':>9} | {'method':<38} | {'time s':>8} | {'samples/s':>11} | " \
             f"{'vs loop':>8} | {'max |diff| N m':>14}"
    print(header)
    print("-" * len(header))
    for n in args.sizes:
        q = rng.uniform(-np.pi, np.pi, (n, 3))
        qd = rng.normal(0.0, 2.0, (n, 3))
        qdd = rng.normal(0.0, 10.0, (n, 3))
        out = np.empty((n, 3))

        m = n if args.loop_max is None else min(n, args.loop_max)
        t0 = time.perf_counter()
        ref = model.rnea(q[:m], qd[:m], qdd[:m])
        t_loop = time.perf_counter() - t0
        loop_rate = m / t_loop

        t_one = _best(lambda q=q, qd=qd, qdd=qdd, out=out:
                      inverse_dynamics(leg, q, qd, qdd, out=out, threads=1), args.repeat)
        diff_one = float(np.abs(out[:m] - ref).max())
        t_full = _best(lambda q=q, qd=qd, qdd=qdd, out=out: inverse_dynamics(leg, q, qd, qdd, out=out),
                       args.repeat)
        diff_full = float(np.abs(out[:m] - ref).max())

        q0, qd0, qdd0 = q.copy(), qd.copy(), qdd.copy()
        for a in (q0, qd0, qdd0):
            a[:, 2] = 0.0
        hk = (q0[:, :2].copy(), qd0[:, :2].copy(), qdd0[:, :2].copy())
        t_hk = _best(lambda hk=hk, out=out: inverse_dynamics_hip_knee(leg, *hk, out=out),
                     args.repeat)
        k = min(m, 2000)
        diff_hk = float(np.abs(out[:k] - model.rnea(q0[:k], qd0[:k], qdd0[:k])).max())

        rows = [
            ("inverse_dynamics, 1 thread", t_one, n / t_one, diff_one),
            ("inverse_dynamics (default threads)", t_full, n / t_full, diff_full),
            ("inverse_dynamics_hip_knee", t_hk, n / t_hk, diff_hk),
            (f"pinocchio rnea loop ({m} samples)", t_loop, loop_rate, 0.0),
        ]
        for name, t, rate, diff in rows:
            print(f"{n:>9} | {name:<38} | {t:>8.4f} | {rate:>11.3e} | "
                  f"{rate / loop_rate:>7.1f}x | {diff:>14.2e}")


if __name__ == "__main__":
    main()
