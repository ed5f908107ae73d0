"""The simulated orthosis: speed against a per-step pinocchio loop, stop latency, trace size.

    python -m bench sim            (or: python bench/bench_sim.py [--quick])

Three tables, measured side by side in one run:

1. Simulation unpaced at 1 kHz (two RK4 substeps per tick), one round of seed 001
   subject I (a 20 s lap plus 2 s of ramps, 22 000 ticks): the whole
   :func:`robot.runs.simulate` path (link, guard, trace), the compiled tick alone, and
   a Python loop of the same ticks with pinocchio's ABA (same leg model, same RK4
   substeps, PD + computed-torque feed-forward by pinocchio's RNEA; no backlash,
   friction or patient, so it does less work than the simulator).  Also the bare chain
   (no control) compiled against pinocchio ABA, step for step.  Times are the best of
   a few runs; "x real time" is simulated seconds per wall second.
2. Stop latency inside a realtime :class:`robot.links.SimLink`: wall time from
   ``stop()`` to the first tick computed under its deceleration ramp (p50, p99, max).
3. Trace bytes per hour: an hour of the same exercise (180 laps) simulated, recorded
   at 100 Hz and encoded (:meth:`robot.tracking.Trace.encode`).

Figures, not assertions: nothing here fails on a slow machine.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np
import pinocchio as pin

from robot.demos import seed001_demo
from robot.dynamics import dynamics_constants, rk4_free
from robot.links import RuntimeGuard, SimLink
from robot.model import build_model
from robot.plans.trajectory import CircleTrajectory
from robot.runs import prepare, simulate
from robot.sim import SimParams, SimulatedOrthosis

try:
    from ._util import percentile, table
except ImportError:  # run as a script
    from _util import percentile, table  # type: ignore[no-redef]


def _best(fn, repeat: int) -> float:
    fn()
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def _pinocchio_loop(leg, jt, params: SimParams) -> float:
    """The same ticks in Python with pinocchio: ABA for the plant, RNEA for the
    feed-forward, PD with the simulator's gains, RK4 with its substeps."""
    model = build_model(leg).model
    data = model.createData()
    dt, ns = params.dt_s, params.substeps
    h = dt / ns
    kp = np.array(params.controller.kp_nm_per_rad)
    kd = np.array(params.controller.kd_nm_s_per_rad)
    n = int(round(jt.duration_s * params.physics_hz)) + 1
    rq, rv, ra = jt.evaluate(np.arange(n) * dt)
    q, v = rq[0].copy(), np.zeros(3)
    t0 = time.perf_counter()
    for i in range(n):
        tau = pin.rnea(model, data, rq[i], rv[i], ra[i]) + kp * (rq[i] - q) + kd * (rv[i] - v)
        for _ in range(ns):
            a1 = pin.aba(model, data, q, v, tau)
            q2, v2 = q + 0.5 * h * v, v + 0.5 * h * a1
            a2 = pin.aba(model, data, q2, v2, tau)
            q3, v3 = q + 0.5 * h * v2, v + 0.5 * h * a2
            a3 = pin.aba(model, data, q3, v3, tau)
            q4, v4 = q + h * v3, v + h * a3
            a4 = pin.aba(model, data, q4, v4, tau)
            q = q + h / 6 * (v + 2 * v2 + 2 * v3 + v4)
            v = v + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
    return time.perf_counter() - t0


def _pinocchio_free(leg, q0, steps: int, h: float) -> float:
    model = build_model(leg).model
    data = model.createData()
    q, v, tau = q0.copy(), np.zeros(3), np.zeros(3)
    t0 = time.perf_counter()
    for _ in range(steps):
        a1 = pin.aba(model, data, q, v, tau)
        q2, v2 = q + 0.5 * h * v, v + 0.5 * h * a1
        a2 = pin.aba(model, data, q2, v2, tau)
        q3, v3 = q + 0.5 * h * v2, v + 0.5 * h * a2
        a3 = pin.aba(model, data, q3, v3, tau)
        q4, v4 = q + h * v3, v + h * a3
        a4 = pin.aba(model, data, q4, v4, tau)
        q = q + h / 6 * (v + 2 * v2 + 2 * v3 + v4)
        v = v + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
    return time.perf_counter() - t0


def bench_speed(repeat: int) -> None:
    d = seed001_demo(1)
    jt = prepare(d.leg, d.trajectory)
    params = SimParams()
    sim_s = jt.duration_s
    full = _best(lambda: simulate(d.leg, jt, params=params), repeat)
    # the reference path: one tick per compiled call, the guard after every tick
    step = _best(lambda: simulate(d.leg, jt, params=params, chunk_ticks=1), 1)
    # the chunking of the last version (0.5 s a call)
    half = _best(lambda: simulate(d.leg, jt, params=params,
                                  chunk_ticks=int(0.5 * params.physics_hz)), repeat)

    orth = SimulatedOrthosis(d.leg, params=params)
    n = int(round(sim_s * params.physics_hz)) + 1
    rq, rv, ra = jt.evaluate(np.arange(n) * params.dt_s)

    def tick_only():
        orth.place(jt.start_rad, settle=False)
        orth.run(rq, rv, ra)

    ticks = _best(tick_only, repeat)
    pin_loop = _pinocchio_loop(d.leg, jt, params)

    K = dynamics_constants(d.leg)
    steps = n * params.substeps
    h = params.dt_s / params.substeps

    def free():
        q = jt.start_rad.copy()
        rk4_free(K, q, np.zeros(3), np.zeros(3), h, steps)

    free_c = _best(free, repeat)
    free_p = _pinocchio_free(d.leg, jt.start_rad.copy(), steps, h)
    rows = [
        ["simulate() (link + guard + trace)", f"{full * 1e3:.1f}", f"{sim_s / full:.0f}",
         f"{pin_loop / full:.1f}"],
        ["  same, 0.5 s a call (the old chunks)", f"{half * 1e3:.1f}", f"{sim_s / half:.0f}",
         f"{pin_loop / half:.1f}"],
        ["  same, per-step reference (1 tick a call)", f"{step * 1e3:.1f}", f"{sim_s / step:.1f}",
         f"{pin_loop / step:.1f}"],
        ["compiled ticks only", f"{ticks * 1e3:.1f}", f"{sim_s / ticks:.0f}",
         f"{pin_loop / ticks:.1f}"],
        ["pinocchio ABA loop (PD + RNEA ff)", f"{pin_loop * 1e3:.1f}", f"{sim_s / pin_loop:.1f}",
         "1.0"],
        ["bare chain, compiled RK4", f"{free_c * 1e3:.1f}", f"{sim_s / free_c:.0f}",
         f"{free_p / free_c:.1f} (vs the next row)"],
        ["bare chain, pinocchio ABA RK4", f"{free_p * 1e3:.1f}", f"{sim_s / free_p:.1f}", "1.0"],
    ]
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    table(f"Simulation unpaced: {n} ticks at {params.physics_hz:g} Hz x {params.substeps} RK4 "
          f"substeps ({sim_s:g} s simulated; {platform.machine()}, {os.cpu_count()} CPUs, "
          f"load {load:.1f}); batched / per-step = {step / full:.1f}x; the batched and "
          "per-step traces are bit for bit the same (tests/robot/test_sim_fast_path.py)",
          ["what", "ms", "x real time", "x the pinocchio loop"], rows)


def bench_stop_latency(trials: int) -> None:
    d = seed001_demo(1)
    jt = prepare(d.leg, d.trajectory)
    link = SimLink(d.leg, initial_q=jt.start_rad)
    link.connect()
    link.attach_guard(RuntimeGuard(link.limits))
    rng = np.random.default_rng(0)
    lat = []
    try:
        for _ in range(trials):
            link.place(jt.start_rad)
            rid = link.execute(jt)
            time.sleep(float(rng.uniform(0.05, 0.3)))
            link.stop()
            link.wait(rid, timeout=30)
            lat.append(link.stop_latencies_s[-1])
    finally:
        link.disconnect()
    ms = [x * 1e3 for x in lat]
    table(f"Stop latency inside a realtime SimLink ({trials} stops): stop() to the first "
          "decelerating tick", ["p50 ms", "p99 ms", "max ms"],
          [[f"{percentile(ms, 50):.3f}", f"{percentile(ms, 99):.3f}", f"{max(ms):.3f}"]])


def bench_trace(laps: int) -> None:
    d = seed001_demo(1)
    c = d.circle
    traj = CircleTrajectory(center_m=c.center_m, radius_m=c.radius_m, period_s=20.0,
                            cycles=laps, ramp_s=2.0)
    t0 = time.perf_counter()
    res = simulate(d.leg, prepare(d.leg, traj))
    sim_wall = time.perf_counter() - t0
    tr = res.trace
    t0 = time.perf_counter()
    data = tr.encode()
    enc = time.perf_counter() - t0
    t0 = time.perf_counter()
    back = type(tr).decode(data)
    dec = time.perf_counter() - t0
    hours = tr.t_s[-1] / 3600.0
    raw = len(tr) * 21 * 8
    table(f"Trace of {tr.t_s[-1]:.0f} s simulated ({laps} laps, {len(tr)} samples at 100 Hz; "
          f"simulated in {sim_wall:.1f} s, ended {res.outcome.ended})",
          ["bytes", "MB per hour", "raw float64 MB/h", "encode s", "decode s", "exact"],
          [[f"{len(data)}", f"{len(data) / hours / 1e6:.2f}", f"{raw / hours / 1e6:.1f}",
            f"{enc:.2f}", f"{dec:.2f}", str(back == tr)]])


def main(argv=None) -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--quick", action="store_true", help="fewer repeats, a 10-minute trace")
    a = p.parse_args(argv)
    bench_speed(2 if a.quick else 5)
    bench_stop_latency(5 if a.quick else 20)
    bench_trace(30 if a.quick else 180)


if __name__ == "__main__":
    main()
