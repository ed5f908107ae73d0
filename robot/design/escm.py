"""The seed 000 design problems of the hip and knee ESCM, solved with :func:`pso`.

Hip (seed 000 eq. 9-11, bounds eq. 18): design ``(a1, b1, r1, beta1)``, maximise the
minimum lever ``d_min = min d1`` over the hip range (0..70 deg), subject to
``d1 > 0`` throughout (eq. 7/11).  Bounds: a1, b1, r1 in 150..200 mm, beta1 in
110..180 deg.  The paper's chosen design (150, 158, 200, 150 deg) reaches 163.55 mm.

Knee (seed 000 eq. 30-32, bounds eq. 36): design ``(a2, b2, beta2)`` with ``c2 = 100``,
``l_LS2 = 270`` mm (eq. 19), minimise the range ``max d2 - min d2`` over the knee range
(-130..-10 deg), subject to ``15 <= d2 <= 80`` mm (eq. 27) and
``60 <= d_LS2 <= l_LS2 - 40 = 230`` mm (eq. 28).  Bounds: a2 in 80..120 mm, b2 in
60..100 mm, beta2 in 35..105 deg.  The paper's design (94, 77, 66 deg) reaches 53.48 mm.

One constraint is added to the knee problem: the knee lever must stay positive over the
range (no dead point), the knee's counterpart of the hip's eq. 7.  The seed states it
only for the hip, but a design whose screw passes through a dead point inside the range
cannot drive the knee across it (and its screw -> knee map is not one-to-one); the
published design meets it with a margin of 39.6 mm.

Inside the optimiser every quantity is SI (m, rad).  The hip extremes are exact
(closed-form critical points); the knee ``d2`` extremes come from a grid of
``samples`` points over the range with one parabola step (error a few nm at the
default 0.5 deg step), and the screw-length extremes are exact.  The returned design is
re-evaluated exactly (golden-section refinement), and its margins and ``feasible``
flag are those of the exact evaluation.  Inside the swarm every constraint is tightened
by :data:`FEASIBILITY_TOL_M` (0.1 um) so that the exact re-evaluation keeps it; that
costs the objective at most about 0.1 um, far below the paper's 0.01 mm.

The REST shape of a design (mm, deg: ``design``, ``objective_mm``, ``feasible``,
``margins``, ``history`` ...) is :func:`app.convert_escm.design_to_dict`'s.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np

from .._checks import finite
from ..errors import InputError
from ..escm import (
    HipESCM,
    KneeESCM,
    KneeLimits,
)
from ..escm import kernels as _k
from .pso import PSOResult, pso

__all__ = [
    "HIP_BOUNDS",
    "KNEE_BOUNDS",
    "HipProblem",
    "KneeProblem",
    "HipDesign",
    "KneeDesign",
    "evaluate_hip",
    "evaluate_knee",
    "optimise_hip",
    "optimise_knee",
    "FEASIBILITY_TOL_M",
]

#: seed 000 eq. 18: the hip search box, rows a1, b1, r1 (m: 150..200 mm), beta1 (rad:
#: 110..180 deg)
HIP_BOUNDS = np.array([[0.150, 0.200], [0.150, 0.200], [0.150, 0.200],
                       [math.radians(110.0), math.pi]])
HIP_BOUNDS.setflags(write=False)
#: seed 000 eq. 36: the knee search box, rows a2 (m: 80..120 mm), b2 (m: 60..100 mm),
#: beta2 (rad: 35..105 deg)
KNEE_BOUNDS = np.array([[0.080, 0.120], [0.060, 0.100],
                        [math.radians(35.0), math.radians(105.0)]])
KNEE_BOUNDS.setflags(write=False)

FEASIBILITY_TOL_M = 1e-7
_TWO_PI = 2.0 * math.pi


# --------------------------------------------------------------------------------------
# the search boxes (SI)
# --------------------------------------------------------------------------------------

def _box(bounds: Any, default: np.ndarray) -> np.ndarray:
    """The search box: ``default`` where ``bounds`` is None, else ``bounds`` as a float
    array of the same shape, finite, each row ``low <= high``, SI."""
    if bounds is None:
        return np.array(default)
    try:
        b = np.array(bounds, dtype=float)
    except (TypeError, ValueError):
        b = None
    if b is None or b.shape != default.shape or not np.all(np.isfinite(b)) \
            or not np.all(b[:, 0] <= b[:, 1]):
        raise InputError("bounds", None, f"a finite ({default.shape[0]}, 2) array of "
                         "(low, high) rows, low <= high, SI",
                         "the search box must hold one finite (low, high) row a variable")
    return b


def _joint_range(lo: float, hi: float, name: str) -> tuple[float, float]:
    for label, v in ((f"{name}_min_rad", lo), (f"{name}_max_rad", hi)):
        finite(label, v, "a finite angle")
    if not lo < hi or hi - lo >= math.pi:
        raise InputError(f"{name}_max_rad", hi, f"{lo:g} < max < {lo:g} + pi",
                         f"the {name} range must be a non-empty interval shorter than 180 deg")
    return float(lo), float(hi)


def _grid_extreme(v: np.ndarray, h: float, sign: float) -> np.ndarray:
    """Row-wise minimum (``sign=1``) or maximum (``-1``) of grid values ``v (n, S)``
    refined by one parabola through the three samples around the grid extreme."""
    sv = sign * v
    n, S = sv.shape
    rows = np.arange(n)
    i = np.argmin(sv, axis=1)
    best = sv[rows, i]
    im = np.clip(i, 1, S - 2)
    y0, y1, y2 = sv[rows, im - 1], sv[rows, im], sv[rows, im + 1]
    den = y0 - 2.0 * y1 + y2
    ok = (i == im) & (den > 0)
    off = np.where(ok, 0.5 * (y0 - y2) / np.where(ok, den, 1.0), 0.0)
    vp = y1 - 0.25 * (y0 - y2) * off
    return sign * np.where(ok & (vp < best), vp, best)


@dataclass(frozen=True)
class _Design:
    """What an optimised hip or knee design holds (:class:`HipDesign`, :class:`KneeDesign`
    say it for each joint).

    Attributes:
        mechanism: the design.
        objective_m: its objective over the joint range (exact evaluation), metres.
        feasible: every margin met (exact evaluation).
        margins_m, metrics_m: how far each constraint is met; the extremes, metres.
        history_m: the swarm's best objective after each iteration, metres.
        result: the raw :class:`PSOResult`; seed: the seed of the run.
    """

    mechanism: Any
    objective_m: float
    feasible: bool
    margins_m: Mapping[str, float]
    metrics_m: Mapping[str, float]
    history_m: np.ndarray
    result: PSOResult
    seed: Any = None


def _memo(fn):
    """Cache the last batch: the swarm calls objective and constraints on the same X."""
    last: dict[str, Any] = {}

    def get(X: np.ndarray):
        key = (X.shape, X.tobytes())
        if last.get("key") != key:
            last["key"], last["value"] = key, fn(X)
        return last["value"]

    return get


# --------------------------------------------------------------------------------------
# hip
# --------------------------------------------------------------------------------------

def _hip_lever_extremes(X: np.ndarray, lo: float, hi: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact (min, max) of d1 over [lo, hi] for each row (a1, b1, r1, beta1) of X."""
    a, b, r, beta = X[:, 0], X[:, 1], X[:, 2], X[:, 3]
    rho = np.hypot(a, b)
    alpha = np.arctan2(b, a)
    k = (r * r + rho * rho) / (2 * r * rho)
    psi_star = np.arccos(np.clip(-k + np.sqrt(np.maximum(k * k - 1, 0)), -1, 1))
    p_lo, p_hi = beta + lo - alpha, beta + hi - alpha
    cands = [p_lo, p_hi]
    for c0 in (psi_star, -psi_star):
        c = p_lo + np.mod(c0 - p_lo, _TWO_PI)      # first critical point at or above p_lo
        cands.append(np.where(c <= p_hi, c, p_lo))
    psi = np.stack(cands, axis=1)
    lever = _k.hip_lever_psi(r[:, None], rho[:, None], np.cos(psi), np.sin(psi))
    return lever.min(axis=1), lever.max(axis=1)


@dataclass(frozen=True)
class HipProblem:
    """Seed 000 eq. 9-11 as an optimisation problem (minimise ``-d_min``), SI.

    ``bounds`` has shape ``(4, 2)`` (as :data:`HIP_BOUNDS`).
    """

    bounds: np.ndarray
    hip_min_rad: float = 0.0
    hip_max_rad: float = math.radians(70.0)
    bdc_angle_rad: float = math.radians(110.0)

    constraint_names = ("d1_min",)

    def d1_min_m(self, X: np.ndarray) -> np.ndarray:
        """Exact minimum lever over the range for each design row, shape ``(n,)``, m."""
        return _hip_lever_extremes(np.atleast_2d(X), self.hip_min_rad, self.hip_max_rad)[0]

    def objective(self, X: np.ndarray) -> np.ndarray:
        """``-d_min`` (eq. 10, maximised), shape ``(n,)``, metres."""
        return -self.d1_min_m(X)

    def constraints(self, X: np.ndarray) -> np.ndarray:
        """Margin of eq. 7/11 (``d1 > 0`` throughout): ``d_min``, shape ``(n, 1)``."""
        return self.d1_min_m(X)[:, None] - FEASIBILITY_TOL_M


@dataclass(frozen=True)
class HipDesign(_Design):
    """An optimised hip ESCM.

    Attributes:
        mechanism: the design.
        objective_m: its minimum lever ``d_min`` over the hip range (exact), metres.
        feasible: every margin >= 0 (exact evaluation).
        margins_m: ``{"d1_min": d_min}``, metres (eq. 7/11 wants > 0).
        metrics_m: ``lever_min``, ``lever_max``, ``screw_min``, ``screw_max``, metres.
        history_m: the swarm's best ``d_min`` after each iteration, shape
            ``(iterations,)``, metres.
        result: the raw :class:`PSOResult` (SI design vector, objective ``-d_min``).
        seed: the seed of the run.
    """

    mechanism: HipESCM


def evaluate_hip(mech: HipESCM, *, hip_min_rad: float = 0.0,
                 hip_max_rad: float = math.radians(70.0)) -> tuple[float, dict, dict]:
    """Exact ``(d_min, margins, metrics)`` of a hip design over the range, metres."""
    lev = mech.lever_range_m(hip_min_rad, hip_max_rad)
    scr = mech.screw_range_m(hip_min_rad, hip_max_rad)
    metrics = {"lever_min": lev.min, "lever_max": lev.max, "screw_min": scr.min,
               "screw_max": scr.max}
    return lev.min, {"d1_min": lev.min}, metrics


def optimise_hip(
    *,
    seed: int | np.random.Generator | None = 0,
    particles: int = 20,
    iterations: int = 1000,
    bounds: Any = None,
    hip_min_rad: float = 0.0,
    hip_max_rad: float = math.radians(70.0),
    bdc_angle_rad: float = math.radians(110.0),
    **pso_options: Any,
) -> HipDesign:
    """Solve the hip problem (eq. 9-11, bounds eq. 18) with the seed's PSO settings.

    ``bounds``: the search box (4, 2), SI, default :data:`HIP_BOUNDS` (the REST's mm/deg
    overrides are converted at the app boundary); ``pso_options``
    go to :func:`pso` (``w_max``, ``c1``, ``stall_iterations`` ...).
    """
    lo, hi = _joint_range(hip_min_rad, hip_max_rad, "hip")
    box = _box(bounds, HIP_BOUNDS)
    if box[3, 0] < bdc_angle_rad - 1e-12 or box[3, 1] > math.pi + 1e-12:
        raise InputError("bounds", box[3].tolist(), f"beta1 within {bdc_angle_rad:.6g}..pi rad",
                         "beta1 outside this range leaves no triangle B1D1C1")
    prob = HipProblem(box, lo, hi, bdc_angle_rad)
    d_min = _memo(prob.d1_min_m)
    res = pso(lambda X: -d_min(X), prob.bounds,
              constraints=lambda X: d_min(X)[:, None] - FEASIBILITY_TOL_M,
              constraint_names=prob.constraint_names, particles=particles,
              iterations=iterations, seed=seed, **pso_options)
    a, b, r, beta = (float(v) for v in res.x)
    mech = HipESCM(a, b, r, min(beta, math.pi), bdc_angle_rad)
    obj, margins, metrics = evaluate_hip(mech, hip_min_rad=lo, hip_max_rad=hi)
    return HipDesign(
        mechanism=mech, objective_m=obj,
        feasible=all(v > 0 for v in margins.values()),
        margins_m=MappingProxyType(margins), metrics_m=MappingProxyType(metrics),
        history_m=_readonly(-res.history), result=res, seed=seed)


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


# --------------------------------------------------------------------------------------
# knee
# --------------------------------------------------------------------------------------

@dataclass(frozen=True)
class KneeProblem:
    """Seed 000 eq. 30-32 as an optimisation problem (minimise the d2 range), SI.

    ``bounds`` has shape ``(3, 2)`` (as :data:`KNEE_BOUNDS`); ``samples`` is the grid
    over the knee range for the d2 and lever extremes (241 = 0.5 deg over 120 deg).
    """

    bounds: np.ndarray
    knee_min_rad: float = math.radians(-130.0)
    knee_max_rad: float = math.radians(-10.0)
    c2_m: float = 0.1
    lead_screw_m: float = 0.27
    limits: KneeLimits = KneeLimits()
    samples: int = 241

    constraint_names = ("d2_min", "d2_max", "screw_min", "screw_max", "lever_min")

    def __post_init__(self) -> None:
        if not isinstance(self.samples, int) or self.samples < 3:
            raise InputError("samples", self.samples, "an integer >= 3",
                             "the knee grid needs at least 3 samples")
        q = np.linspace(self.knee_min_rad, self.knee_max_rad, self.samples)
        object.__setattr__(self, "_grid", (q, np.cos(q), np.sin(q)))

    def metrics(self, X: np.ndarray) -> dict[str, np.ndarray]:
        """d2, screw-length and lever extremes for each design row, each ``(n,)``, m.

        The formulas of :mod:`robot.escm.kernels` (as :func:`robot.escm.knee_d2_m`
        and :func:`robot.escm.knee_lever_m`), evaluated once on the shared grid.
        """
        X = np.atleast_2d(X)
        a, b, beta = X[:, 0:1], X[:, 1:2], X[:, 2:3]
        c, ell = self.c2_m, self.lead_screw_m
        lo, hi = self.knee_min_rad, self.knee_max_rad
        q, cq, sq = self._grid
        # thigh frame, knee C2 at the origin: D2, E2 = c (cos q, sin q); u = D2 - E2
        cb, sb = np.cos(beta), np.sin(beta)
        dx, dy = _k.knee_nut_pivot(a, b, cb, sb)
        ux, uy, ey = _k.knee_screw_vector(dx, dy, c, cq, sq)
        L = np.sqrt(ux * ux + uy * uy)
        d2 = _k.knee_d2(uy, ey, ell, L)
        lever = _k.knee_lever_cross(c, ux, uy, cq, sq, L)
        h = q[1] - q[0]
        d2_min = _grid_extreme(d2, h, 1.0)
        d2_max = _grid_extreme(d2, h, -1.0)
        lev_min = _grid_extreme(lever, h, 1.0)
        # exact screw extremes: ends and gamma + k pi (d_LS2^2 = R^2 + c^2 + 2cR cos(q - g))
        g = np.arctan2(-dy, -dx)[:, 0]
        R = np.hypot(dx, dy)[:, 0]
        cands = [np.full_like(g, lo), np.full_like(g, hi)]
        for c0 in (g, g + math.pi):
            t = lo + np.mod(c0 - lo, _TWO_PI)
            cands.append(np.where(t <= hi, t, lo))
        qc = np.stack(cands, axis=1)
        Lc = _k.knee_screw_cos_law(R[:, None], c, np.cos(qc - g[:, None]))
        return {"d2_min": d2_min, "d2_max": d2_max, "screw_min": Lc.min(axis=1),
                "screw_max": Lc.max(axis=1), "lever_min": lev_min}

    def objective(self, X: np.ndarray) -> np.ndarray:
        """``max d2 - min d2`` (eq. 31), shape ``(n,)``, metres."""
        m = self.metrics(X)
        return m["d2_max"] - m["d2_min"]

    def margins(self, m: Mapping[str, np.ndarray]) -> np.ndarray:
        lim = self.limits
        return np.stack([m["d2_min"] - lim.d2_min_m, lim.d2_max_m - m["d2_max"],
                         m["screw_min"] - lim.screw_min_m, lim.screw_max_m - m["screw_max"],
                         m["lever_min"]], axis=1)

    def constraints(self, X: np.ndarray) -> np.ndarray:
        """Margins of eq. 32 plus the positive lever, shape ``(n, 5)``, metres, each
        tightened by :data:`FEASIBILITY_TOL_M` so the exact re-evaluation keeps them."""
        return self.margins(self.metrics(X)) - FEASIBILITY_TOL_M


@dataclass(frozen=True)
class KneeDesign(_Design):
    """An optimised knee ESCM.

    Attributes:
        mechanism: the design (with the problem's ``c2`` and ``l_LS2``).
        objective_m: its d2 range ``max d2 - min d2`` over the knee range, metres.
        feasible: every margin >= 0 (exact evaluation).
        margins_m: ``d2_min``, ``d2_max``, ``screw_min``, ``screw_max``, ``lever_min``:
            how far each limit of eq. 27-28 (and the positive lever) is met, metres.
        metrics_m: the extremes themselves: ``d2_min``, ``d2_max``, ``screw_min``,
            ``screw_max``, ``lever_min``, ``lever_max``, metres.
        history_m: the swarm's best d2 range after each iteration, metres.
        result: the raw :class:`PSOResult`.
        seed: the seed of the run.
    """

    mechanism: KneeESCM


def evaluate_knee(mech: KneeESCM, *, knee_min_rad: float = math.radians(-130.0),
                  knee_max_rad: float = math.radians(-10.0),
                  limits: KneeLimits | None = None) -> tuple[float, dict, dict]:
    """Exact ``(d2 range, margins, metrics)`` of a knee design over the range, metres."""
    lim = KneeLimits() if limits is None else limits
    d2 = mech.d2_range_m(knee_min_rad, knee_max_rad)
    scr = mech.screw_range_m(knee_min_rad, knee_max_rad)
    lev = mech.lever_range_m(knee_min_rad, knee_max_rad)
    metrics = {"d2_min": d2.min, "d2_max": d2.max, "screw_min": scr.min, "screw_max": scr.max,
               "lever_min": lev.min, "lever_max": lev.max}
    margins = {"d2_min": d2.min - lim.d2_min_m, "d2_max": lim.d2_max_m - d2.max,
               "screw_min": scr.min - lim.screw_min_m, "screw_max": lim.screw_max_m - scr.max,
               "lever_min": lev.min}
    return d2.max - d2.min, margins, metrics


def optimise_knee(
    *,
    seed: int | np.random.Generator | None = 0,
    particles: int = 20,
    iterations: int = 1000,
    bounds: Any = None,
    knee_min_rad: float = math.radians(-130.0),
    knee_max_rad: float = math.radians(-10.0),
    c2_m: float = 0.1,
    thigh_m: float = 0.4,
    lead_screw_m: float = 0.27,
    limits: KneeLimits | None = None,
    samples: int = 241,
    **pso_options: Any,
) -> KneeDesign:
    """Solve the knee problem (eq. 30-32, bounds eq. 36) with the seed's PSO settings.

    ``bounds``: the search box (3, 2), SI, default :data:`KNEE_BOUNDS` (the REST's mm/deg
    overrides are converted at the app boundary); ``limits``
    defaults to eq. 27-28 (15..80 mm, 60..230 mm); ``pso_options`` go to :func:`pso`.
    """
    lo, hi = _joint_range(knee_min_rad, knee_max_rad, "knee")
    lim = KneeLimits() if limits is None else limits
    box = _box(bounds, KNEE_BOUNDS)
    if box[0, 1] >= thigh_m:
        raise InputError("bounds", box[0].tolist(), f"a2 below the thigh {thigh_m:g} m",
                         "B2 must lie on the thigh")
    prob = KneeProblem(box, lo, hi, c2_m, lead_screw_m, lim,
                       samples)
    metrics = _memo(prob.metrics)
    res = pso(lambda X: (lambda m: m["d2_max"] - m["d2_min"])(metrics(X)), prob.bounds,
              constraints=lambda X: prob.margins(metrics(X)) - FEASIBILITY_TOL_M,
              constraint_names=prob.constraint_names, particles=particles,
              iterations=iterations, seed=seed, **pso_options)
    a, b, beta = (float(v) for v in res.x)
    mech = KneeESCM(a, b, beta, c2_m, thigh_m, lead_screw_m)
    obj, margins, exact = evaluate_knee(mech, knee_min_rad=lo, knee_max_rad=hi, limits=lim)
    return KneeDesign(
        mechanism=mech, objective_m=obj,
        feasible=all(v >= 0 for v in margins.values()) and margins["lever_min"] > 0,
        margins_m=MappingProxyType(margins), metrics_m=MappingProxyType(exact),
        history_m=_readonly(res.history), result=res, seed=seed)
