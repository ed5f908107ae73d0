"""Benchmark: the seed 000 PSO against scipy's differential evolution on the ESCM problems.

Run ``python bench/bench_pso.py [--seeds N] [--iterations N]``.  Prints, for the hip
problem (eq. 9-11, bounds eq. 18, maximise the minimum lever) and the knee problem
(eq. 30-32, bounds eq. 36, minimise the d2 range), one row per method and seed: the
objective reached (mm, evaluated exactly on the final design), whether every constraint
holds, objective evaluations, iterations and wall time.  Both optimisers see the same
vectorised objective and constraint margins (``robot.design.escm``); DE handles the
constraints by Lampinen's rules, PSO by Deb's.  Timings are of this machine and run;
no assertion is made on them.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import NonlinearConstraint, differential_evolution

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from app.convert_escm import design_to_dict, hip_to_mm_deg, knee_to_mm_deg  # noqa: E402
from robot.design.escm import (  # noqa: E402
    FEASIBILITY_TOL_M,
    HIP_BOUNDS,
    KNEE_BOUNDS,
    HipProblem,
    KneeProblem,
    evaluate_hip,
    evaluate_knee,
    optimise_hip,
    optimise_knee,
)
from robot.escm import HipESCM, KneeESCM  # noqa: E402


def _converged_at(history_mm: np.ndarray, tol_mm: float = 1e-4) -> int:
    """First iteration (1-based) whose best objective is within tol of the final one."""
    return int(np.argmax(np.abs(history_mm - history_mm[-1]) <= tol_mm)) + 1


def run_pso(kind: str, seed: int, iterations: int) -> dict:
    t = time.perf_counter()
    r = (optimise_hip if kind == "hip" else optimise_knee)(seed=seed, iterations=iterations)
    dt = time.perf_counter() - t
    h = np.asarray(r.history_m) * 1e3
    return {"method": f"PSO 20 x {iterations}", "seed": seed,
            "objective_mm": r.objective_m * 1e3, "feasible": r.feasible,
            "evaluations": r.result.evaluations, "iterations": r.result.iterations,
            "constraint_evaluations": r.result.evaluations,
            "converged_at": _converged_at(h), "seconds": dt,
            "design": {k: round(v, 3) for k, v in design_to_dict(r)["design"].items()}}


def run_de(kind: str, seed: int, *, polish: bool, tol: float = 0.01) -> dict:
    if kind == "hip":
        prob = HipProblem(HIP_BOUNDS)
        obj_rows = lambda X: -prob.d1_min_m(X)                                  # noqa: E731
        con_rows = lambda X: (prob.d1_min_m(X) - FEASIBILITY_TOL_M)[:, None]    # noqa: E731
    else:
        prob = KneeProblem(KNEE_BOUNDS)
        obj_rows, con_rows = prob.objective, prob.constraints

    points = con_points = 0

    # DE passes (N, S) when vectorised; its polish step passes (N,) and wants (M,).
    # scipy's nfev counts calls when vectorised, so the points are counted here.
    def fobj(x):
        nonlocal points
        if x.ndim == 2:
            points += x.shape[1]
            return obj_rows(x.T)
        points += 1
        return float(obj_rows(x[None, :])[0])

    def fcon(x):
        nonlocal con_points
        if x.ndim == 2:
            con_points += x.shape[1]
            return con_rows(x.T).T
        con_points += 1
        return con_rows(x[None, :])[0]

    con = NonlinearConstraint(fcon, 0.0, np.inf)
    t = time.perf_counter()
    res = differential_evolution(fobj, prob.bounds, constraints=con, seed=seed,
                                 maxiter=1000, polish=polish, vectorized=True,
                                 updating="deferred", tol=tol)
    dt = time.perf_counter() - t
    x = res.x
    if kind == "hip":
        mech = HipESCM(*x[:3], min(x[3], math.pi))
        obj, margins, _ = evaluate_hip(mech)
        feasible = margins["d1_min"] > 0
        design = {k: round(v, 3) for k, v in hip_to_mm_deg(mech).items() if k != "bdc_angle_deg"}
    else:
        mech = KneeESCM(*x)
        obj, margins, _ = evaluate_knee(mech)
        feasible = all(v >= 0 for v in margins.values())
        d = knee_to_mm_deg(mech)
        design = {k: round(d[k], 3) for k in ("a2_mm", "b2_mm", "beta2_deg")}
    name = "DE" + (" + polish" if polish else "") + ("" if tol == 0.01 else f" tol={tol:g}")
    return {"method": name, "seed": seed,
            "objective_mm": obj * 1e3, "feasible": feasible, "evaluations": points,
            "constraint_evaluations": con_points,
            "iterations": int(res.nit), "converged_at": None, "seconds": dt,
            "design": design}


def paper_row(kind: str) -> dict:
    if kind == "hip":
        obj, _, _ = evaluate_hip(HipESCM(0.150, 0.158, 0.200, math.radians(150)))
        design = {"a1_mm": 150, "b1_mm": 158, "r1_mm": 200, "beta1_deg": 150}
    else:
        obj, _, _ = evaluate_knee(KneeESCM(0.094, 0.077, math.radians(66)))
        design = {"a2_mm": 94, "b2_mm": 77, "beta2_deg": 66}
    return {"method": "paper's design", "seed": None, "objective_mm": obj * 1e3,
            "feasible": True, "evaluations": None, "constraint_evaluations": None,
            "iterations": None, "converged_at": None,
            "seconds": None, "design": design}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=1, help="seeds 0..N-1 (default 1)")
    ap.add_argument("--iterations", type=int, default=1000, help="PSO iterations (1000)")
    ap.add_argument("--no-polish", action="store_true", help="skip the DE + polish rows")
    args = ap.parse_args(argv)

    head = (f"{'problem':<6} {'method':<18} {'seed':>4} {'objective mm':>13} {'feasible':>8} "
            f"{'evals':>7} {'c-evals':>7} {'iters':>6} {'conv@':>6} {'time s':>8}  design")
    print(head)
    print("-" * len(head))
    for kind in ("hip", "knee"):
        rows = [paper_row(kind)]
        for seed in range(args.seeds):
            rows.append(run_pso(kind, seed, args.iterations))
            rows.append(run_de(kind, seed, polish=False))
            if not args.no_polish:
                rows.append(run_de(kind, seed, polish=True))
            rows.append(run_de(kind, seed, polish=False, tol=1e-8))
        for r in rows:
            fmt = lambda v, spec: "-" if v is None else format(v, spec)  # noqa: E731
            print(f"{kind:<6} {r['method']:<18} {fmt(r['seed'], '>4')} "
                  f"{r['objective_mm']:>13.4f} {str(r['feasible']):>8} "
                  f"{fmt(r['evaluations'], '>7')} {fmt(r['constraint_evaluations'], '>7')} "
                  f"{fmt(r['iterations'], '>6')} "
                  f"{fmt(r['converged_at'], '>6')} {fmt(r['seconds'], '>8.3f')}  "
                  f"{r['design']}")
        print()
    print("objective: hip = minimum lever d_min over 0..70 deg (maximised; paper 163.55 mm);")
    print("knee = max d2 - min d2 over -130..-10 deg (minimised; paper 53.48 mm).")
    print("conv@: first PSO iteration within 1e-4 mm of its final objective.")
    print("DE: scipy.optimize.differential_evolution, vectorised, popsize 15, maxiter 1000,")
    print("default tol=0.01 unless shown.  evals / c-evals: points at which the objective /")
    print("the constraints were evaluated (DE evaluates the objective only at feasible")
    print("trials; its polish adds its own finite-difference points).")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
