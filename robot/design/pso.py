"""A general, vectorised particle swarm optimiser (seed 000 eq. 12-18).

The swarm update is the one of seed 000 (after Kennedy and Eberhart)::

    V <- w_i V + c1 r1 (pBest - X) + c2 r2 (gBest - X)           (eq. 12)
    X <- X + V                                                   (eq. 13)
    w_i = w_max - (w_max - w_min) i / (iterations - 1)           (eq. 14)

with the seed's settings as defaults: 20 particles, up to 1000 iterations, inertia
weight falling linearly from 0.95 to 0.4, ``c1 = c2 = 2``; initial positions uniform in
the bounds (eq. 16).

Where this departs from the seed, and why:

* Random numbers: eq. 12 draws one ``r1`` and one ``r2`` per particle; we draw one per
  particle *and dimension* (the usual Kennedy-Eberhart form, a better search).
  ``scalar_random=True`` follows eq. 12 literally.
* Velocities: eq. 17 initialises each velocity component uniformly in the *position*
  range ``[x_min, x_max]`` and the text keeps velocities "in the same ranges".  Read
  literally that makes every velocity positive (e.g. 150..200 mm per step for ``a1``)
  and drives the whole swarm onto the upper bounds.  We read it as the same *width*:
  velocities start uniform in ``[-(x_max - x_min), x_max - x_min]`` (times
  ``max_velocity``) and are clamped to that interval.
* Positions are clamped to the bounds; a component that hits a bound loses its velocity
  (an absorbing wall), so particles can sit exactly on a bound.
* Constraints (the seed gives none for PSO) use Deb's feasibility rules (Deb 2000), not a
  penalty: a feasible point beats an infeasible one, two feasible points compare by
  objective, two infeasible points by total violation ``sum(max(0, -margin))``.  There
  is no penalty weight to tune, but the violations of different constraints are added as
  given, so give them comparable units.

Minimisation.  The objective (and the constraints) are called with the whole swarm,
``X`` of shape ``(particles, d)``, and return shape ``(particles,)`` (and
``(particles, m)``); pass ``vectorised=False`` to have them called one point at a time.
A NaN objective counts as +inf and a NaN margin as an infinite violation.

Reproducible: the same ``seed`` (an int or a :class:`numpy.random.Generator`) and
arguments give the same result.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from .._arrays import frozen_copy
from .._checks import count, finite, interval, number
from ..errors import InputError

__all__ = ["PSOResult", "pso", "inertia_weights"]

Objective = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class PSOResult:
    """The best point a swarm found.

    Attributes:
        x: best position, shape ``(d,)`` (read-only), in the units of ``bounds``.
        objective: its objective value.
        feasible: whether every margin of ``x`` is ``>= 0`` (True without constraints).
        margins: constraint name -> margin at ``x`` (``>= 0`` is met).
        violation: total violation at ``x``, ``sum(max(0, -margin))``.
        history: objective of the best point after each iteration, shape
            ``(iterations,)``.  It is non-increasing once the best point is feasible;
            before that it follows the least-violating point.
        history_violation: total violation of the best point after each iteration.
        iterations: iterations run (fewer than asked only with ``stall_iterations``).
        evaluations: objective evaluations (points), ``particles * (iterations + 1)``.
        seconds: wall time of the run.
    """

    x: np.ndarray
    objective: float
    feasible: bool
    margins: Mapping[str, float]
    violation: float
    history: np.ndarray
    history_violation: np.ndarray
    iterations: int
    evaluations: int
    seconds: float = field(compare=False)


def inertia_weights(iterations: int, w_max: float = 0.95, w_min: float = 0.4) -> np.ndarray:
    """The inertia weight of each iteration (eq. 14), shape ``(iterations,)``: linear
    from ``w_max`` to ``w_min``."""
    if iterations == 1:
        return np.array([w_max], dtype=float)
    i = np.arange(iterations, dtype=float)
    return w_max - (w_max - w_min) * i / (iterations - 1)


def _bounds(bounds: Any) -> np.ndarray:
    try:
        b = np.asarray(bounds, dtype=float)
    except (TypeError, ValueError):
        raise InputError("bounds", None, "a sequence of (low, high) pairs",
                         "bounds must be (low, high) pairs of numbers") from None
    if b.ndim != 2 or b.shape[1] != 2 or b.shape[0] < 1:
        raise InputError("bounds", None, "a sequence of (low, high) pairs",
                         "bounds must be a non-empty sequence of (low, high) pairs")
    for i, (lo, hi) in enumerate(b):
        interval(f"bounds[{i}]", lo, hi)
    return b


def _rowwise(f: Callable[[np.ndarray], Any]) -> Objective:
    return lambda X: np.array([f(x) for x in X], dtype=float)


def pso(
    objective: Objective,
    bounds: Sequence[tuple[float, float]] | np.ndarray,
    *,
    constraints: Callable[[np.ndarray], np.ndarray] | None = None,
    constraint_names: Sequence[str] | None = None,
    particles: int = 20,
    iterations: int = 1000,
    seed: int | np.random.Generator | None = 0,
    w_max: float = 0.95,
    w_min: float = 0.4,
    c1: float = 2.0,
    c2: float = 2.0,
    max_velocity: float = 1.0,
    scalar_random: bool = False,
    stall_iterations: int | None = None,
    tolerance: float = 0.0,
    vectorised: bool = True,
) -> PSOResult:
    """Minimise ``objective`` over the box ``bounds`` with a particle swarm.

    Args:
        objective: ``X (n, d) -> (n,)``, the value to minimise.
        bounds: ``d`` pairs ``(low, high)``; positions never leave the box.
        constraints: ``X (n, d) -> (n, m)`` margins, ``>= 0`` where met (or ``(n,)``
            for one constraint).  Handled by Deb's feasibility rules.
        constraint_names: names of the ``m`` margins in :attr:`PSOResult.margins`
            (default ``g0, g1, ...``).
        particles: swarm size (seed 000: 20).
        iterations: iterations (seed 000: at most 1000).
        seed: seed of the :func:`numpy.random.default_rng` generator, or a generator.
        w_max, w_min: inertia weight at the first and last iteration (eq. 14).
        c1, c2: acceleration constants (eq. 12).
        max_velocity: velocity limit as a fraction of each bound's width.
        scalar_random: one ``r1, r2`` per particle as eq. 12 prints (default: one per
            particle and dimension).
        stall_iterations: stop early when the best objective has not improved by more
            than ``tolerance`` for this many iterations (while feasible); ``None`` runs
            every iteration.
        tolerance: see ``stall_iterations``.
        vectorised: ``False`` calls ``objective`` and ``constraints`` per point.

    Returns:
        A frozen :class:`PSOResult`.

    Raises:
        InputError: bad bounds, counts or coefficients, or callables that return the
            wrong shape.
    """
    t0 = time.perf_counter()
    b = _bounds(bounds)
    d = b.shape[0]
    n = count("particles", particles, lo=1)
    iters = count("iterations", iterations, lo=1)
    w_max_v, w_min_v = finite("w_max", w_max), finite("w_min", w_min)
    c1_v, c2_v = number("c1", c1, lo=0.0), number("c2", c2, lo=0.0)
    vmax_frac = number("max_velocity", max_velocity, lo=0.0)
    stall = None if stall_iterations is None else count("stall_iterations", stall_iterations, lo=1)
    tol = number("tolerance", tolerance, lo=0.0)
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    f_obj = objective if vectorised else _rowwise(objective)
    f_con = None if constraints is None else (constraints if vectorised else
                                              (lambda X: np.array([np.atleast_1d(constraints(x))
                                                                   for x in X], dtype=float)))

    lo, hi = b[:, 0], b[:, 1]
    span = hi - lo
    vlim = vmax_frac * span

    names: tuple[str, ...] = ()

    def evaluate(X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        nonlocal names
        fx = np.asarray(f_obj(X), dtype=float).reshape(-1)
        if fx.shape != (X.shape[0],):
            raise InputError("objective", None, f"an array of shape ({X.shape[0]},)",
                             f"the objective returned shape {fx.shape} for {X.shape[0]} points")
        fx = np.where(np.isnan(fx), np.inf, fx)
        if f_con is None:
            return fx, np.zeros((X.shape[0], 0)), np.zeros(X.shape[0])
        g = np.asarray(f_con(X), dtype=float)
        if g.ndim == 1:
            g = g[:, None]
        if g.ndim != 2 or g.shape[0] != X.shape[0]:
            raise InputError("constraints", None, f"an array of shape ({X.shape[0]}, m)",
                             f"the constraints returned shape {g.shape}")
        if not names:
            names = tuple(constraint_names) if constraint_names is not None else \
                tuple(f"g{i}" for i in range(g.shape[1]))
            if len(names) != g.shape[1]:
                raise InputError("constraint_names", list(names), f"{g.shape[1]} names",
                                 "one name per constraint margin is needed")
        viol = np.where(np.isnan(g), np.inf, np.maximum(0.0, -g)).sum(axis=1)
        return fx, g, viol

    def better(f_new, v_new, f_old, v_old):
        """Deb's rules: lower violation wins; equal (zero) violation -> lower objective."""
        return (v_new < v_old) | ((v_new == v_old) & (f_new < f_old))

    # eq. 16: positions uniform in the box; velocities uniform in +-width (see module doc)
    X = lo + rng.random((n, d)) * span
    V = (2.0 * rng.random((n, d)) - 1.0) * vlim
    fX, gX, vX = evaluate(X)
    evals = n
    p_x, p_f, p_g, p_v = X.copy(), fX.copy(), gX.copy(), vX.copy()

    def global_best() -> int:
        order = np.lexsort((p_f, p_v))     # by violation, then objective
        return int(order[0])

    gi = global_best()
    history = np.empty(iters)
    history_v = np.empty(iters)
    weights = inertia_weights(iters, w_max_v, w_min_v)
    last_gain, best_seen = 0, p_f[gi]
    done = iters
    for it in range(iters):
        g_x = p_x[gi]
        if scalar_random:
            r1, r2 = rng.random((n, 1)), rng.random((n, 1))
        else:
            r1, r2 = rng.random((n, d)), rng.random((n, d))
        V = weights[it] * V + c1_v * r1 * (p_x - X) + c2_v * r2 * (g_x - X)     # eq. 12
        V = np.clip(V, -vlim, vlim)
        X = X + V                                                               # eq. 13
        hit = (X < lo) | (X > hi)
        X = np.clip(X, lo, hi)
        V = np.where(hit, 0.0, V)
        fX, gX, vX = evaluate(X)
        evals += n
        imp = better(fX, vX, p_f, p_v)
        p_x[imp], p_f[imp], p_g[imp], p_v[imp] = X[imp], fX[imp], gX[imp], vX[imp]
        gi = global_best()
        history[it], history_v[it] = p_f[gi], p_v[gi]
        if stall is not None:
            if p_v[gi] > 0 or p_f[gi] < best_seen - tol:
                best_seen, last_gain = p_f[gi], it
            elif it - last_gain >= stall:
                done = it + 1
                break

    margins = MappingProxyType({nm: float(v) for nm, v in zip(names, p_g[gi], strict=True)})
    return PSOResult(
        x=frozen_copy(p_x[gi]),
        objective=float(p_f[gi]),
        feasible=bool(p_v[gi] == 0),
        margins=margins,
        violation=float(p_v[gi]),
        history=frozen_copy(history[:done]),
        history_violation=frozen_copy(history_v[:done]),
        iterations=done,
        evaluations=evals,
        seconds=time.perf_counter() - t0,
    )
