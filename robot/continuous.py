"""Every limit checked over continuous time: the check grid, the bounds between its
points, refinement, and the continuous peaks.  :func:`robot.validation.validate_motion`
is the public entry; this module is its engine.

What is certified
-----------------
A motion is an end-point path ``p(t)`` (C2 in position, piecewise smooth jerk) on a
leg, for ``t`` in its time span.  Every checked quantity ``g(t)`` (a joint angle against
the ROM, a joint speed or acceleration, a torque, a screw length, speed or d2) is a
function of the joint state ``q, qd, qdd`` at ``t``.  The check grid
(``trajectory.check_segments()``: spans split into cells, each span with a bound
``P3 >= |p'''|``) covers one instance of every distinct stretch of the motion (periodic
repetitions are the same motion).  At every grid point the joint state is computed
exactly (inverse kinematics, ``qd = J^-1 v``, ``qdd = J^-1 (a - Jdot qd)``, the inverse
dynamics, the ESCM geometry: :func:`robot._fast.check_pass`).  Between two points the
argument is:

1. *A-priori caps (continuous induction).*  On a cell ``[t_i, t_i + h]`` take caps
   ``Vc = 2 max(|qd_i|, |qd_i+1|) + ev``, ``Ac = 2 max(|qdd_i|, |qdd_i+1|) + ea`` and
   ``sc = min(|sin k_i|, |sin k_i+1|) / 2``, with small floors
   ``ev = min(0.05 V, 0.1 sc / h, 0.02 l1 l2 sc / (|J|_F (l1 + l2) h))``,
   ``ea = min(0.05 A, ev / (4 h))`` (V, A the limits; any positive floors make the argument
   valid, these let slow motions on long cells pass the conditions below).
   While ``|qd| <= Vc``, ``|qdd| <= Ac`` and ``|sin k| >= sc``, the joint jerk obeys
   (differentiate ``a = J qdd + Jdot qd``; ``|J^-1| <= |J|_F / (l1 l2 |sin k|)``)::

       |q'''| <= Jc = sqrt((l1 + l2)^2 + l2^2) / (l1 l2 sc)
                      * (P3 + l1 (Vh^3 + 3 Vh Ah) + l2 (W^3 + 3 W (Ah + Ak))),  W = Vh + Vk

   If ``|qd_i| + Ac h < Vc``, ``|qdd_i| + Jc h < Ac`` and ``|sin k_i| - Vk h > sc`` (checked
   per cell), the caps cannot be reached inside the cell: at the first instant one
   were reached, integrating its derivative from ``t_i`` under the caps gives a value
   strictly inside, a contradiction.  So the caps hold on the whole cell, the knee keeps
   off the straight-knee singularity there, and the leg stays on the flexed branch.
2. *Two-sided bounds with those caps.*  A function with ``|g'| <= L`` on a cell of
   length h satisfies ``g <= (g_i + g_i+1)/2 + L h/2``; one with ``|g''| <= M`` satisfies
   ``g <= max(g_i, g_i+1) + M h^2/8`` (the error of linear interpolation).  So:
   angles ``+ Ac h^2/8``; speeds ``+ Jc h^2/8``; accelerations ``+ Jc h/2``; torques
   ``+ D h/2`` with ``D`` bounding ``|d tau/dt|`` term by term from the closed-form
   dynamics (constant coefficients, the knee-rotated ones turning at ``|kd| <= Vk``);
   screw lengths and d2 ``+ (s'' Vc^2 + s' Ac) h^2/8`` and screw speeds
   ``+ (s'' Vc^2 + s' Ac) h/2``, with ``s', s''`` the largest first and second
   derivatives of the mechanism function over the joint range +-10 deg (tabulated on
   20 001 points, +5 %: the one bound here taken from a table, not a formula).
3. *Refinement.*  A cell whose points pass but whose bound does not (or whose caps do
   not hold) is split into 16 and checked again, up to 3 times (h / 4096).  A cell still
   undecided then fails, saying it could not be certified (never silently passes).
4. *Peaks.*  The reported worst value of a check is its largest value on the grid,
   refined twice around its point on 64-cell grids: the continuous peak to within the
   bound of the finest cell.

So a motion called valid satisfies every limit at every instant of its span, whatever
rate its samples are asked at.  Velocity steps (``ramp_s = 0``) are infinite
accelerations and fail ``joint_acceleration``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from ._arrays import readonly
from ._threads import submit, threads
from .bounds import CHECK_CHUNK, MAX_CHECK_POINTS, MAX_REFINE_POINTS
from .errors import InputError

__all__ = ["Item", "Tracker", "Kernel", "Engine", "compiled_evaluate", "split_spans", "span_groups",
           "span_points", "iter_chunks", "REFINE_SPLIT", "REFINE_DEPTH", "PEAK_CELLS"]

REFINE_SPLIT = 16
REFINE_DEPTH = 3
PEAK_CELLS = 64
PEAK_ROUNDS = 2


@dataclass
class Item:
    """One checked scalar ``g <= limit + tol`` at every instant.

    ``g`` is ``rows[a] - c`` (mode 0), ``c - rows[a]`` (1), ``|rows[a]|`` (2),
    ``|rows[a] rows[b]|`` (3) or ``-|rows[a]|`` (4), rows of :data:`robot._fast.OUT`.
    ``combine``: how two points bound a cell, ``"max"`` (second order: angles, speeds,
    lengths) or ``"mean"`` (first order: accelerations, torques, screw speeds); ``slack``
    the row of :data:`robot._fast.SLACK` (None: points only, for a warning).
    """

    check: str
    joint: str | None
    mode: int
    a: str
    b: str | None
    c: float
    limit: float
    tol: float
    combine: str
    slack: str | None
    label: str = ""

    def value(self, rows: dict) -> np.ndarray:
        x = rows[self.a]
        if self.mode == 0:
            return x - self.c
        if self.mode == 1:
            return self.c - x
        if self.mode == 2:
            return np.abs(x)
        if self.mode == 3:
            return np.abs(x * rows[self.b])
        return -np.abs(x)


@dataclass
class Tracker:
    """What one item met: its peak, its failing stretches, its uncertified cells."""

    peak: float = -math.inf
    t_peak: float = math.nan
    h_peak: float = 0.0
    unknown: int = 0
    bad: int = 0
    runs: list = field(default_factory=list)       # (t_start, t_end, t_worst, worst)
    uncertified: list = field(default_factory=list)  # (t0, t1, bound)


class Kernel:
    """The compiled passes of :mod:`robot._fast` with one leg's and device's constants:
    ``l1, l2`` (m), ``mid`` (the hip range's middle, rad), ``dyn``, ``escm``, ``mech``
    (:func:`mechanism_bounds`) and ``lim`` (the speed and acceleration limits, hip, knee,
    hip, knee).  Calling it is the detailed pass: ``(t, p, v, a, j3) -> (rows, reach,
    slack)``."""

    def __init__(self, l1, l2, mid, dyn, escm, mech, lim):
        self.args = (float(l1), float(l2), float(mid), readonly(dyn), readonly(escm),
                     readonly(mech), readonly(lim))

    def __call__(self, t, p, v, a, j3):
        from ._fast import N_OUT, N_SLACK, check_pass

        m = t.shape[0]
        out = np.empty((N_OUT, m))
        reach = np.empty(m, dtype=np.bool_)
        slack = np.empty((N_SLACK, m))
        check_pass(readonly(t), readonly(p), readonly(v), readonly(a), readonly(j3), *self.args,
                   out, reach, slack)
        return out, reach, slack


def compiled_evaluate(form):
    """``evaluate(t) -> (p, v, a)`` of a trajectory's compiled form
    (:func:`robot.plans.trajectory.compiled`), for 1-D ``t``."""
    from ._fast import eval_points

    kind, fp, coef, knots = form

    fp, coef, knots = readonly(fp), readonly(coef), readonly(knots)

    def evaluate(t):
        t = readonly(t)
        m = t.shape[0]
        p, v, a = np.empty((m, 2)), np.empty((m, 2)), np.empty((m, 2))
        eval_points(kind, fp, coef, knots, t, p, v, a)
        return p, v, a

    return evaluate


class Engine:
    """Runs the grid of one motion through the compiled passes and judges every item.

    ``evaluate(t) -> (p, v, a)``; ``kernel`` a :class:`Kernel`, or any callable
    ``kernel(t, p, v, a, j3) -> (rows, reach, slack)``; ``compiled`` the motion's compiled
    form (:func:`robot.plans.trajectory.compiled`) or None.  ``out_names``/``slack_names``:
    the names of the kernel's rows (default :data:`robot._fast.OUT` and
    :data:`robot._fast.SLACK`; a kernel may append rows, e.g. the ankle profile's).

    Every block of points first goes through the fused pass (:func:`robot._fast.fused_spans`
    over the spans of the grid when the motion is compiled, else
    :func:`robot._fast.fused_points` on evaluated points), which keeps only the peaks and
    the cells to refine.  A block where a point fails (or, at the last refinement depth,
    a cell stays undecided) is run again through the detailed passes
    (:func:`robot._fast.check_pass`, :func:`robot._fast.judge_pass`), which give the
    failing stretches for the report: the verdict is theirs, the fused pass only decides
    faster when nothing fails.

    The fused passes know only :class:`Kernel`'s rows: a kernel of another kind, or one
    that names its rows (``out_names``/``slack_names``), runs every block through its own
    detailed pass (``fused`` is then False and ``compiled`` is not used).
    """

    def __init__(self, evaluate, kernel, items: list[Item], compiled=None, *, out_names=None,
                 slack_names=None):
        from ._fast import OUT, SLACK

        OUT = tuple(out_names) if out_names is not None else OUT
        SLACK = tuple(slack_names) if slack_names is not None else SLACK
        self._out = OUT
        self.evaluate = evaluate
        self.kernel = kernel
        self.fused = isinstance(kernel, Kernel) and out_names is None and slack_names is None
        self.compiled = compiled if self.fused else None
        self.items = items
        self.track = [Tracker() for _ in items]
        self.points = 0
        self.refined = 0
        self._stop_early = False
        self.fallbacks = 0
        self.max_cell_s = 0.0
        k = len(items)
        self.peak = np.full(k, -math.inf)
        self.t_peak = np.full(k, math.nan)
        self.h_peak = np.zeros(k)
        self._spec = np.array([[it.mode, OUT.index(it.a), OUT.index(it.b) if it.b else 0,
                                SLACK.index(it.slack) if it.slack else -1,
                                0 if it.combine == "max" else 1] for it in items],
                              dtype=np.int64).reshape(k, 5)
        self._spec = readonly(self._spec, np.int64)
        self._lims = readonly(np.array([[it.c, it.limit, it.tol] for it in items],
                                       dtype=float).reshape(k, 3))

    def _skip(self, depth: int) -> np.ndarray:
        """Items whose undecided cells are not refined: those that already fail (refining
        them changes no verdict); none at the last depth (there they are reported)."""
        if depth >= REFINE_DEPTH:
            return readonly(np.zeros(len(self.items), dtype=np.uint8), np.uint8)
        return readonly(np.array([tr.bad > 0 for tr in self.track], dtype=np.uint8), np.uint8)

    def _sync(self) -> None:
        for i, tr in enumerate(self.track):
            tr.peak, tr.t_peak, tr.h_peak = (float(self.peak[i]), float(self.t_peak[i]),
                                             float(self.h_peak[i]))

    # -- one block of points --------------------------------------------------------
    def _block(self, t: np.ndarray, j3: np.ndarray, depth: int) -> np.ndarray:
        """Judge the points ``t`` (cells where ``j3`` is not negative); the undecided
        cells' starts."""
        from ._fast import fused_points

        p, v, a = self.evaluate(t)
        if not self.fused:
            return self._detailed(t, j3, depth, p, v, a)
        m = t.shape[0]
        und = np.empty(m, dtype=np.int64)
        saved = self.peak.copy(), self.t_peak.copy(), self.h_peak.copy()
        status, n_und = fused_points(
            readonly(t), readonly(j3), readonly(p), readonly(v), readonly(a), *self.kernel.args,
            self._spec, self._lims, self._skip(depth), depth >= REFINE_DEPTH, self.peak,
            self.t_peak, self.h_peak, und)
        if status == 0:
            self.points += m
            return und[:n_und]
        self.peak, self.t_peak, self.h_peak = saved
        self.fallbacks += 1
        return self._detailed(t, j3, depth, p, v, a)

    def _detailed(self, t, j3, depth, p, v, a) -> np.ndarray:
        from ._fast import judge_pass

        out, reach, slack = self.kernel(t, p, v, a, j3)
        self.points += t.shape[0]
        m = t.shape[0]
        cell = ~(j3 < 0.0)
        cell[-1] = False
        k = len(self.items)
        flags = np.empty((k, m), dtype=np.uint8)
        arg = np.empty(k, dtype=np.int64)
        counts = np.empty((k, 3), dtype=np.int64)
        judge_pass(readonly(out), readonly(reach, np.bool_), readonly(slack),
                   readonly(cell, np.bool_), self._spec, self._lims, flags, self.peak, arg, counts)
        undecided = np.zeros(m, dtype=bool)
        for i, (it, tr) in enumerate(zip(self.items, self.track, strict=True)):
            n_nan, n_bad, n_und = counts[i]
            tr.unknown += int(n_nan)
            if arg[i] >= 0:
                j = int(arg[i])
                h = (t[j + 1] - t[j]) if j + 1 < m else (t[j] - t[j - 1] if j > 0 else 0.0)
                self.t_peak[i], self.h_peak[i] = float(t[j]), float(h)
            if n_bad:
                tr.bad += int(n_bad)
                bad = (flags[i] & 1).astype(bool)
                g = it.value(dict(zip(self._out, out, strict=True)))
                g = np.where(reach, g, np.nan)
                score = np.where(np.isnan(g), np.inf, g)
                for s, e in _runs(bad)[:20]:
                    w = s + int(np.argmax(score[s:e]))
                    tr.runs.append((float(t[s]), float(t[e - 1]), float(t[w]), float(g[w])))
            if n_und and tr.bad and depth < REFINE_DEPTH:
                continue  # this check already fails: refining it changes no verdict
            if n_und:
                over = (flags[i] & 2).astype(bool)
                if depth >= REFINE_DEPTH:
                    g = it.value(dict(zip(self._out, out, strict=True)))
                    sl = slack[self._spec[i, 3]]
                    for c in np.flatnonzero(over)[:20].tolist():
                        u = (max(g[c], g[c + 1]) if it.combine == "max"
                             else 0.5 * (g[c] + g[c + 1])) + sl[c]
                        tr.uncertified.append((float(t[c]), float(t[c + 1]), float(u)))
                    tr.bad += int(n_und)
                else:
                    undecided |= over
        return np.flatnonzero(undecided)

    def _refine(self, t0: np.ndarray, t1: np.ndarray, j3: np.ndarray, depth: int) -> None:
        n = t0.shape[0]
        if n == 0:
            return
        if self.refined + n * (REFINE_SPLIT + 1) > MAX_REFINE_POINTS:
            # over the refinement budget: these cells stay uncertified (they fail)
            t = np.stack([t0, t1], -1).ravel()
            j = np.stack([j3, np.full(n, -1.0)], -1).ravel()
            self._block(t, j, REFINE_DEPTH)
            return
        self.refined += n * (REFINE_SPLIT + 1)
        k = np.arange(REFINE_SPLIT + 1)
        per = max(1, CHECK_CHUNK // (REFINE_SPLIT + 1))
        for s in range(0, n, per):
            a, b, jj = t0[s:s + per], t1[s:s + per], j3[s:s + per]
            t = (a[:, None] + (b - a)[:, None] * (k / REFINE_SPLIT)).ravel()
            j = np.repeat(jj, REFINE_SPLIT + 1).reshape(-1, REFINE_SPLIT + 1)
            j[:, -1] = -1.0
            j = j.ravel()
            und = self._block(t, j, depth)
            if self._stop_early and self.failed():
                return
            if und.size:
                self._refine(t[und], t[und + 1], j[und], depth + 1)

    # -- the whole grid -------------------------------------------------------------
    def failed(self) -> bool:
        """Whether a limit (not a warning) already fails somewhere."""
        return any(tr.bad and it.slack is not None for it, tr in zip(self.items, self.track, strict=True))

    def run(self, segments, *, stop_on_failure: bool = False) -> None:
        """Check every cell of ``segments``; with ``stop_on_failure``, stop after the
        group of spans where a limit first fails (the verdict is then known; the rest of
        the report is not)."""
        self._stop_early = stop_on_failure
        total = segments.n_points
        if total > MAX_CHECK_POINTS:
            raise InputError("trajectory", total,
                             f"at most {MAX_CHECK_POINTS} internal check points",
                             f"certifying this motion at every instant needs {total} check "
                             f"points (more than {MAX_CHECK_POINTS}): fewer cycles, fewer "
                             "waypoints or samples, or a shorter ramp_s")
        self.max_cell_s = max(self.max_cell_s, segments.max_cell_s)
        t0, t1, n, j3 = split_spans(segments)
        groups = span_groups(n)
        # with several threads the fused passes of the next groups run ahead on them
        # while this thread judges the groups in order (refinement, merging of peaks); the
        # first group is computed here, so that a check of one group never waits in the
        # shared pool's queue behind the groups of other requests (a Stop's ramp check
        # beside four heavy validations)
        window = threads() if threads() > 1 and self.compiled is not None else 0
        ahead: dict[int, tuple] = {}  # group -> (the skip it was computed with, future)
        try:
            for g, (gs, ge) in enumerate(groups):
                done = None
                if self.compiled is not None:
                    skip = self._skip(0)
                    for h in range(g + 1, min(len(groups), g + 1 + window)):
                        if h not in ahead:
                            ahead[h] = (skip, submit(self._fused_group, t0, t1, n, j3,
                                                     *groups[h], skip))
                    pre = ahead.pop(g, None)
                    if pre is not None and np.array_equal(pre[0], skip):
                        done = pre[1].result()
                    else:  # none, or computed for another skip (a check failed since)
                        done = self._fused_group(t0, t1, n, j3, gs, ge, skip)
                self._group(t0, t1, n, j3, gs, ge, done)
                if stop_on_failure and self.failed():
                    break
        finally:
            for _, f in ahead.values():  # nothing runs on after the answer
                if not f.cancel():
                    f.exception()
        self._sync()

    def _fused_group(self, t0, t1, n, j3, gs: int, ge: int, skip: np.ndarray):
        """The fused pass over spans ``gs..ge`` with peaks of their own (merged by
        :meth:`_group` in order, so the result is the same as one pass after another)."""
        from ._fast import fused_spans

        kind, fp, coef, knots = self.compiled
        k = len(self.items)
        peak, t_peak, h_peak = np.full(k, -math.inf), np.full(k, math.nan), np.zeros(k)
        und = np.empty((int(n[gs:ge].sum()), 3))
        status, n_und, pts = fused_spans(
            kind, readonly(fp), readonly(coef), readonly(knots), readonly(t0[gs:ge]),
            readonly(t1[gs:ge]), readonly(n[gs:ge], np.int64), readonly(j3[gs:ge]),
            *self.kernel.args, self._spec, self._lims, skip, peak, t_peak, h_peak, und)
        return status, und[:n_und], pts, peak, t_peak, h_peak

    def _group(self, t0, t1, n, j3, gs: int, ge: int, done) -> None:
        """Judge spans ``gs..ge`` from their fused pass ``done`` (None: not compiled) or,
        where it did not decide, point by point."""
        if done is not None:
            status, und, pts, peak, t_peak, h_peak = done
            if status == 0:
                # the first largest value wins, as within one pass
                up = peak > self.peak
                self.peak[up], self.t_peak[up], self.h_peak[up] = peak[up], t_peak[up], h_peak[up]
                self.points += pts
                if und.shape[0]:
                    self._refine(und[:, 0].copy(), und[:, 1].copy(), und[:, 2].copy(), 1)
                return
        t, jj = span_points(t0, t1, n, j3, gs, ge)
        und_i = self._block(t, jj, 0)
        if und_i.size and not (self._stop_early and self.failed()):
            self._refine(t[und_i], t[und_i + 1], jj[und_i], 1)

    def leaders(self) -> list[int]:
        """Per check, the item whose peak is the check's worst (largest ratio to its limit
        where the limit is positive, else the largest value)."""
        best: dict[str, tuple[float, int]] = {}
        for i, it in enumerate(self.items):
            pk = float(self.peak[i])
            if not math.isfinite(pk):
                continue
            score = pk / it.limit if it.limit > 0 else pk
            if it.check not in best or score > best[it.check][0]:
                best[it.check] = (score, i)
        return [i for _, i in best.values()]

    def refine_peaks(self, lo_s: float, hi_s: float) -> None:
        """Two rounds of 64-cell grids about the peak of each check's leading item."""
        lead = set(self.leaders())
        for _ in range(PEAK_ROUNDS):
            grids = []
            for i in sorted(lead):
                pk, tp, hp = self.peak[i], self.t_peak[i], self.h_peak[i]
                if not math.isfinite(pk) or not math.isfinite(tp) or hp <= 0:
                    continue
                a = max(lo_s, tp - hp)
                b = min(hi_s, tp + hp)
                if b > a:
                    grids.append(np.linspace(a, b, PEAK_CELLS + 1))
            if not grids:
                break
            t = np.sort(np.concatenate(grids))
            hs = 2.0 * self.h_peak / PEAK_CELLS
            self._block(t, np.full(t.shape, -1.0), REFINE_DEPTH)
            self.h_peak = hs  # the next round looks closer
        self._sync()


def _out_names():
    from ._fast import OUT

    return OUT


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    if not mask.any():
        return []
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    d = np.diff(m)
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist(),
                    strict=True))


def merge_runs(runs: list, gap_s: float) -> list:
    """Stretches sorted by time, those closer than ``gap_s`` merged (worst kept)."""
    out: list = []
    for s, e, tw, w in sorted(runs):
        if out and s - out[-1][1] <= gap_s:
            ps, pe, ptw, pw = out[-1]
            out[-1] = (ps, max(pe, e), tw if w > pw else ptw, max(w, pw))
        else:
            out.append((s, e, tw, w))
    return out


def split_spans(segments, chunk: int = CHECK_CHUNK):
    """``(t0, t1, cells, j3)`` of the grid's spans, those longer than a chunk split into
    equal parts (every part fits in a chunk)."""
    t0, t1 = segments.t0_s, segments.t1_s
    n, j3 = segments.cells, segments.jerk_m_s3
    big = n > chunk - 1
    if big.any():
        parts = np.where(big, np.ceil(n / (chunk - 1)), 1).astype(np.int64)
        idx = np.repeat(np.arange(n.shape[0]), parts)
        r = np.arange(idx.shape[0]) - np.repeat(np.cumsum(parts) - parts, parts)
        pn = parts[idx]
        lo = (r * n[idx]) // pn
        hi = ((r + 1) * n[idx]) // pn
        span = t1[idx] - t0[idx]
        nn = n[idx]
        t0, t1 = t0[idx] + span * lo / nn, t0[idx] + span * hi / nn
        n, j3 = hi - lo, j3[idx]
    n = np.asarray(n, dtype=np.int64)
    if n.size and int(n.min()) < 1:
        raise ValueError("check segments: every span needs at least one cell")
    return (np.ascontiguousarray(t0, dtype=float), np.ascontiguousarray(t1, dtype=float),
            np.ascontiguousarray(n), np.ascontiguousarray(j3, dtype=float))


def span_groups(n: np.ndarray, chunk: int = CHECK_CHUNK) -> list[tuple[int, int]]:
    """Consecutive spans ``[gs, ge)`` of at most about ``chunk`` points each (under
    ``2 chunk``: a group holds the spans that start in one chunk's worth of points)."""
    count = n + 1
    end = np.cumsum(count)
    start = end - count
    group = start // chunk
    bounds = np.flatnonzero(np.diff(group)) + 1
    return list(zip(np.concatenate([[0], bounds]).tolist(),
                    np.concatenate([bounds, [n.shape[0]]]).tolist(), strict=True))


def span_points(t0, t1, n, j3, gs: int, ge: int):
    """``(t, j3)`` of the points of spans ``gs..ge`` (``t0 + (t1 - t0) * (k / n)``,
    ``k = 0..n``; ``j3 = -1`` at each span's last point: no cell starts there)."""
    c = n[gs:ge] + 1
    idx = np.repeat(np.arange(gs, ge), c)
    start = np.cumsum(c) - c
    k = np.arange(idx.shape[0]) - np.repeat(start, c)
    nn = n[idx]
    t = t0[idx] + (t1[idx] - t0[idx]) * (k / nn)
    j = np.where(k < nn, j3[idx], -1.0)
    return t, j


def iter_chunks(segments, chunk: int = CHECK_CHUNK):
    """``(t, j3)`` blocks of at most about ``chunk`` points covering every span
    (``j3 = -1`` at each span's last point: no cell starts there)."""
    t0, t1, n, j3 = split_spans(segments, chunk)
    for gs, ge in span_groups(n, chunk):
        yield span_points(t0, t1, n, j3, gs, ge)


@functools.lru_cache(maxsize=32)
def mechanism_bounds(params: tuple, hip_range: tuple[float, float],
                     knee_range: tuple[float, float]) -> np.ndarray:
    """``(max|hip lever|, max|d lever/dh|, max|knee lever|, max|d lever/dk|, max|d d2/dk|,
    max|d^2 d2/dk^2|)`` over the joint ranges +-10 deg, from 20 001-point tables, +5 %
    (the ESCM functions of :func:`robot._fast.joint_pass`)."""
    use, cb1, sb1, a1, b1, r1, a2, b2, c2, cb2, sb2, lead = params
    if not use:
        return np.zeros(6)
    pad = math.radians(10.0)
    h = np.linspace(hip_range[0] - pad, hip_range[1] + pad, 20001)
    c1, s1 = np.cos(h), np.sin(h)
    xb = a1 + r1 * (cb1 * c1 - sb1 * s1)
    yb = b1 + r1 * (sb1 * c1 + cb1 * s1)
    lev = (yb * a1 - xb * b1) / np.hypot(xb, yb)
    dlev = np.gradient(lev, h)
    k = np.linspace(knee_range[0] - pad, min(knee_range[1] + pad, 0.0), 20001)
    ck, sk = np.cos(k), np.sin(k)
    ux = (-a2 - b2 * cb2) - c2 * ck
    uy = -b2 * sb2 - c2 * sk
    kn = np.hypot(ux, uy)
    klev = (-a2 * c2 * sk - b2 * c2 * (sk * cb2 - ck * sb2)) / kn
    dklev = np.gradient(klev, k)
    d2 = -(c2 * sk + lead * uy / kn)
    d2p = np.gradient(d2, k)
    d2pp = np.gradient(d2p, k)
    out = np.array([np.abs(x).max() for x in (lev, dlev, klev, dklev, d2p, d2pp)])
    return out * 1.05
