"""Smoothing of therapist-drawn waypoints (seed 001, "arbitrary curve trajectory mode").

Seed 001 joins the clicked waypoints ``P_0 .. P_{N-1}`` by polynomial pieces: the first
and the last piece are quartic, the inner pieces cubic ("trinomial" in the seed's
wording), every waypoint is passed through, velocity and acceleration are continuous
at every inner waypoint (C2), and velocity and acceleration are zero at the first and
the last waypoint.  This is the classic "4-3-...-3-4" trajectory.

Open curve, N >= 3 (what is solved)
    Unknowns are the accelerations ``a_1 .. a_{N-2}`` at the inner waypoints (the end
    accelerations are zero by the boundary condition).  With ``h_j`` the duration and
    ``D_j = P_{j+1} - P_j`` the chord of piece j, a cubic piece is fixed by its end
    points and end accelerations (the moment form of a cubic spline), and its end
    velocities are::

        v_left  = D/h - h (2 a_j + a_{j+1}) / 6,   v_right = D/h + h (a_j + 2 a_{j+1}) / 6

    The first quartic piece is fixed by ``p(0) = P_0, v(0) = a(0) = 0, p(h) = P_1,
    a(h) = a_1``: ``p = P_0 + c3 tau^3 + c4 tau^4`` with ``c3 = (2 D - a_1 h^2 / 6) / h^3``,
    ``c4 = (a_1 h^2 / 6 - D) / h^4``, and its end velocity is ``v(h) = 2 D/h + a_1 h / 6``.
    The last quartic piece is its mirror image in time (``v(0) = 2 D/h - a h / 6``).
    Velocity continuity at each inner waypoint i then gives one row of a tridiagonal
    system (acceleration continuity holds by construction)::

        s_{i-1} a_{i-1} + (w_{i-1} h_{i-1} + w_i h_i) a_i + s_i a_{i+1}
            = 6 (k_i D_i / h_i - k_{i-1} D_{i-1} / h_{i-1})

    with ``w = 2, k = 1`` for a cubic piece and ``w = 1, k = 2`` for a quartic end piece
    (and no neighbour term across a quartic piece, whose outer end acceleration is 0).
    Every row is strictly diagonally dominant, so the system is non-singular for any
    positive durations; it is solved in O(N) with ``scipy.linalg.solve_banded``.
    Unknowns: 4N - 2 coefficients per axis; conditions: 2(N-1) interpolation +
    2(N-2) continuity + 4 end conditions = 4N - 2.

Open curve, N = 2
    One quintic, rest to rest: ``p = P_0 + D (10 u^3 - 15 u^4 + 6 u^5)``, ``u = t / T``
    (a quartic cannot meet six conditions).

Closed curve, N >= 3
    A periodic C2 cubic spline through ``P_0 .. P_{N-1}`` and back to ``P_0`` (the first
    point is *not* repeated in the input; the closing chord ``P_{N-1} -> P_0`` is the
    N-th piece).  The cyclic tridiagonal moment system is solved with the Sherman-Morrison
    formula on top of two banded solves.  A periodic curve does not start from rest;
    :class:`robot.plans.trajectory.FreeformTrajectory` adds a smooth phase ramp.

Time allocation (chord length)
    The knot times are proportional to the cumulative chord length:
    ``t_i = duration_s * L_i / L``, ``L_i = sum_{j<i} |P_{j+1} - P_j|``, ``L`` the total
    (including the closing chord when closed).  Every piece therefore has the same mean
    speed ``L / duration_s``.

Units are SI (metres, seconds), and so are the errors: they name the SI fields
(``waypoints_m``, ``duration_s``) and show SI values; a caller with other names and units
has them written again in its own (:meth:`robot.errors.InputError.shown_in`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.linalg import solve_banded

from .. import _checks
from .. import bounds as _bounds
from ..errors import InputError, Units

__all__ = [
    "FreeformCurve",
    "make_freeform",
    "sample_times",
    "MAX_SAMPLES",
    "MAX_SAMPLE_HZ",
    "MAX_WAYPOINTS",
    "MAX_COORD_M",
    "MIN_CHORD_M",
    "MAX_DURATION_S",
]

#: Refuse to sample more than this many points (about 100 MB of float64 output).
MAX_SAMPLES = 2_000_000
#: Highest sampling rate accepted.
MAX_SAMPLE_HZ = 10_000.0
#: Most waypoints a drawn curve may have.
MAX_WAYPOINTS = _bounds.MAX_WAYPOINTS
#: Largest |x| or |y| of any point, metres (robot.bounds.MAX_COORD_M).
MAX_COORD_M = _bounds.MAX_COORD_M
#: Shortest chord between consecutive waypoints, metres (1 um); shorter is a duplicate.
MIN_CHORD_M = 1e-6
#: Longest duration of one curve, lap or period, seconds.
MAX_DURATION_S = _bounds.MAX_TIME_S


# -- input checks (the toolkit is robot._checks; these keep trajectory.py's names) ----

def _number(field: str, value: Any, *, lo: float, hi: float, lo_open: bool = True,
            unit: str = "") -> float:
    """A finite number in ``lo < value <= hi`` (``lo <= value`` when not ``lo_open``);
    see :func:`robot._checks.number`."""
    return _checks.number(field, value, lo=lo, hi=hi, lo_open=lo_open, unit=unit)


def _count(field: str, value: Any, *, lo: int, hi: int) -> int:
    """An integer (an integral float is accepted) in ``lo..hi``."""
    return _checks.count(field, value, lo=lo, hi=hi, integral_floats=True)


_float_array = _checks.float_array


def _point(u: Units, p_m) -> list:
    """A point (metres) as a list for a message, in ``u``'s units."""
    return u.shown([float(c) for c in np.ravel(p_m).tolist()], "m")


def _points(field: str, value: Any, *, min_count: int, max_count: int) -> np.ndarray:
    """An ``(N, 2)`` array of finite points in metres, as a new float64 array."""
    return _checks.points(field, value, min_count=min_count, max_count=max_count,
                          max_abs=MAX_COORD_M, unit="m", beyond="from the hip")


def _readonly(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


def sample_times(duration_s: float, sample_hz: float) -> np.ndarray:
    """Uniform sample times over ``[0, duration_s]``, both ends included.

    ``n = ceil(duration_s * sample_hz) + 1`` samples, spacing ``duration_s / (n - 1)``
    (exactly ``1 / sample_hz`` when ``duration_s * sample_hz`` is an integer, never more).

    Raises:
        InputError: ``sample_hz`` not in ``0 < sample_hz <= 10000``, or more than
            :data:`MAX_SAMPLES` samples.
    """
    hz = _number("sample_hz", sample_hz, lo=0.0, hi=MAX_SAMPLE_HZ, unit="Hz")
    n_float = duration_s * hz
    if n_float + 1 > MAX_SAMPLES:
        raise InputError(
            "sample_hz", hz,
            f"sample_hz * duration_s <= {MAX_SAMPLES - 1} (duration_s = {duration_s:g} s: "
            f"sample_hz <= {(MAX_SAMPLES - 1) / duration_s:g} Hz)",
            f"{hz:g} Hz over {duration_s:g} s would give more than {MAX_SAMPLES} samples",
        )
    n = int(math.ceil(n_float - 1e-9)) + 1
    n = max(n, 2)
    return _readonly(np.linspace(0.0, duration_s, n))


# -- the curve -----------------------------------------------------------------------

def piecewise(coef: np.ndarray, idx: np.ndarray, tau: np.ndarray):
    """``(p, v, a)``, each ``idx.shape + (2,)``, of ascending-power pieces ``coef`` (S, K, 2)
    at local times ``tau`` of pieces ``idx`` (compiled Horner, one pass)."""
    from .._arrays import readonly
    from .._fast import piecewise_eval

    shape = np.shape(idx)
    i = readonly(np.ravel(idx), np.int64)
    u = readonly(np.ravel(tau))
    n = i.shape[0]
    p, v, a = np.empty((n, 2)), np.empty((n, 2)), np.empty((n, 2))
    piecewise_eval(readonly(coef), i, u, p, v, a)
    return p.reshape(shape + (2,)), v.reshape(shape + (2,)), a.reshape(shape + (2,))


_MAX_DEGREE = 5


@dataclass(frozen=True, eq=False)
class FreeformCurve:
    """A piecewise-polynomial curve through waypoints. SI units; immutable.

    Build it with :func:`make_freeform`.

    Attributes:
        waypoints_m: ``(N, 2)`` waypoints, metres (read-only copy).
        knots_s: ``(S + 1,)`` piece boundaries, seconds; ``knots_s[0] = 0``,
            ``knots_s[-1] = duration_s``.  ``S = N - 1`` open, ``S = N`` closed; for an
            open curve ``knots_s[i]`` is the time of waypoint i, for a closed one also
            ``knots_s[N]`` is the return to waypoint 0.
        coefficients: ``(S, 6, 2)`` polynomial coefficients of each piece in ascending
            powers of the local time ``tau = t - knots_s[j]`` (seconds), per axis.
            Unused high powers are exactly zero.
        closed: periodic (True) or rest-to-rest (False).
    """

    waypoints_m: np.ndarray
    knots_s: np.ndarray
    coefficients: np.ndarray
    closed: bool

    @property
    def duration_s(self) -> float:
        """Duration of the curve (one lap when closed), seconds."""
        return float(self.knots_s[-1])

    @property
    def n_segments(self) -> int:
        return int(self.coefficients.shape[0])

    @property
    def degrees(self) -> np.ndarray:
        """Polynomial degree of each piece (4 for the open end pieces, 3 inside)."""
        nz = np.any(self.coefficients != 0.0, axis=2)  # (S, 6)
        k = np.arange(_MAX_DEGREE + 1)
        return np.max(np.where(nz, k, 0), axis=1)

    # -- evaluation --------------------------------------------------------------------
    def _locate(self, t_s) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(t_s, dtype=float)
        if not np.all(np.isfinite(t)):
            raise InputError("t_s", None, "finite times", "t_s must be finite")
        T = self.duration_s
        # open: hold the end points (at rest there); closed: periodic
        tt = np.mod(t, T) if self.closed else np.clip(t, 0.0, T)
        idx = np.clip(np.searchsorted(self.knots_s, tt, side="right") - 1,
                      0, self.n_segments - 1)
        return idx, tt - self.knots_s[idx]

    def _horner(self, idx: np.ndarray, tau: np.ndarray, order: int) -> np.ndarray:
        c = self.coefficients
        out = np.zeros(tau.shape + (2,))
        if order > _MAX_DEGREE:
            return out
        tau2 = tau[..., None]
        for k in range(_MAX_DEGREE, order - 1, -1):
            factor = math.perm(k, order)  # k! / (k - order)!
            out = out * tau2 + factor * c[idx, k]
        return out

    def evaluate(self, t_s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and acceleration at times ``t_s`` (any shape), analytic.

        Returns three arrays of shape ``t_s.shape + (2,)``: m, m/s, m/s^2.  Outside
        ``[0, duration_s]`` an open curve rests at its end points and a closed curve
        repeats.
        """
        idx, tau = self._locate(t_s)
        return piecewise(self.coefficients, idx, tau)

    def derivative(self, t_s, order: int = 0) -> np.ndarray:
        """The ``order``-th time derivative (0..5 nonzero; higher are zero) at ``t_s``.

        At a knot the right-hand piece is used.  Shape ``t_s.shape + (2,)``, SI.
        """
        if not isinstance(order, (int, np.integer)) or order < 0:
            raise InputError("order", order, "an integer >= 0", "order must be >= 0")
        idx, tau = self._locate(t_s)
        return self._horner(idx, tau, int(order))

    def sample(self, sample_hz: float = 100.0):
        """``(t_s, p_m, v_m_s, a_m_s2)`` on :func:`sample_times` over one pass/lap."""
        t = sample_times(self.duration_s, sample_hz)
        p, v, a = self.evaluate(t)
        return t, _readonly(p), _readonly(v), _readonly(a)


def _chords(field: str, p: np.ndarray, closed: bool) -> np.ndarray:
    d = (np.roll(p, -1, axis=0) - p) if closed else np.diff(p, axis=0)
    length = np.hypot(d[:, 0], d[:, 1])
    short = length < MIN_CHORD_M
    if short.any():
        j = int(np.flatnonzero(short)[0])
        n = p.shape[0]
        if closed and j == n - 1:
            raise InputError.written(lambda u: InputError(
                f"{u.name(field)}[{n - 1}]", _point(u, p[n - 1]),
                f"distinct from {u.name(field)}[0] by at least {_chord(u)}",
                "the last waypoint of a closed curve repeats the first: do not repeat "
                "the first point, the curve returns to it by itself",
            ))
        raise InputError.written(lambda u: InputError(
            f"{u.name(field)}[{j + 1}]", _point(u, p[j + 1]),
            f"distinct from {u.name(field)}[{j}] by at least {_chord(u)}",
            f"{u.name(field)}[{j + 1}] repeats {u.name(field)}[{j}] (zero chord): remove the "
            "duplicate",
        ))
    return length


def _chord(u: Units) -> str:
    """The shortest chord, in ``u``'s units (``"1e-06 m"``, ``"0.001 mm"``)."""
    return f"{MIN_CHORD_M * u.factor('m'):g} {u.unit('m')}"


def make_freeform(waypoints_m, duration_s: float, *, closed: bool = False) -> FreeformCurve:
    """Smooth drawn waypoints into a C2 curve (see the module docstring).

    Args:
        waypoints_m: ``(N, 2)`` waypoints in metres; N >= 2 open, N >= 3 closed
            (a closed curve must not repeat its first point).  Copied.
        duration_s: time of the whole curve (one lap when closed), ``0 < d <= 3600``.
        closed: a periodic C2 cubic spline instead of a rest-to-rest curve.

    Raises:
        InputError: with field ``waypoints_m`` / ``waypoints_m[i]`` / ``duration_s``
            / ``closed`` for a wrong shape, too few points, NaN/inf, a point farther than
            10 m, consecutive duplicates (chord < 1 um), or a bad duration.
    """
    if not isinstance(closed, (bool, np.bool_)):
        raise InputError("closed", closed, "true or false", "closed must be a boolean")
    closed = bool(closed)
    min_n = 3 if closed else 2
    p = _points("waypoints_m", waypoints_m, min_count=min_n, max_count=MAX_WAYPOINTS)
    T = _number("duration_s", duration_s, lo=_bounds.MIN_TIME_S, lo_open=False, hi=MAX_DURATION_S,
                unit="s")
    chord = _chords("waypoints_m", p, closed)
    cum = np.concatenate([[0.0], np.cumsum(chord)])
    knots = T * cum / cum[-1]
    knots[-1] = T
    h = np.diff(knots)
    if np.any(h <= 0.0):  # only for absurd ratios of chord lengths
        j = int(np.flatnonzero(h <= 0.0)[0])
        raise InputError("waypoints_m", None, "chords of comparable length",
                         f"piece {j} gets no time: its chord is negligible next to the "
                         "curve's length")
    coef = _closed_coefficients(p, h) if closed else _open_coefficients(p, h)
    p.flags.writeable = False
    return FreeformCurve(p, _readonly(knots), _readonly(coef), closed)


def _cubic(P: np.ndarray, D: np.ndarray, h: np.ndarray, a0: np.ndarray,
           a1: np.ndarray, out: np.ndarray) -> None:
    """Moment-form cubic pieces: p(0)=P, p(h)=P+D, p''(0)=a0, p''(h)=a1."""
    hh = h[:, None]
    out[:, 0] = P
    out[:, 1] = D / hh - hh * (2.0 * a0 + a1) / 6.0
    out[:, 2] = 0.5 * a0
    out[:, 3] = (a1 - a0) / (6.0 * hh)


def _open_coefficients(p: np.ndarray, h: np.ndarray) -> np.ndarray:
    N = p.shape[0]
    S = N - 1
    D = np.diff(p, axis=0)
    coef = np.zeros((S, _MAX_DEGREE + 1, 2))
    if N == 2:
        T = h[0]
        coef[0, 0] = p[0]
        coef[0, 3] = 10.0 * D[0] / T**3
        coef[0, 4] = -15.0 * D[0] / T**4
        coef[0, 5] = 6.0 * D[0] / T**5
        return coef
    quartic = np.zeros(S, dtype=bool)
    quartic[0] = quartic[-1] = True
    w = np.where(quartic, 1.0, 2.0)
    k = np.where(quartic, 2.0, 1.0)
    left, right = np.arange(0, N - 2), np.arange(1, N - 1)  # pieces around knots 1..N-2
    n = N - 2
    ab = np.zeros((3, n))
    ab[1] = w[left] * h[left] + w[right] * h[right]
    if n > 1:  # neighbours across the cubic pieces 1..N-3
        ab[0, 1:] = h[1:n]
        ab[2, :-1] = h[1:n]
    rhs = 6.0 * (k[right, None] * D[right] / h[right, None]
                 - k[left, None] * D[left] / h[left, None])
    acc = np.zeros((N, 2))
    acc[1:-1] = solve_banded((1, 1), ab, rhs)

    if S > 2:
        j = np.arange(1, S - 1)
        sub = np.zeros((j.size, _MAX_DEGREE + 1, 2))
        _cubic(p[j], D[j], h[j], acc[j], acc[j + 1], sub)
        coef[1:S - 1] = sub
    # first piece: p = P0 + c3 tau^3 + c4 tau^4, rest at tau = 0
    h0, D0, a1 = h[0], D[0], acc[1]
    coef[0, 0] = p[0]
    coef[0, 3] = (2.0 * D0 - a1 * h0**2 / 6.0) / h0**3
    coef[0, 4] = (a1 * h0**2 / 6.0 - D0) / h0**4
    # last piece: the mirror image in time, u = h - tau, from P_{N-1} back to P_{N-2}
    hl, Dr, al = h[-1], -D[-1], acc[-2]
    c3 = (2.0 * Dr - al * hl**2 / 6.0) / hl**3
    c4 = (al * hl**2 / 6.0 - Dr) / hl**4
    # P_{N-1} + c3 (h - tau)^3 + c4 (h - tau)^4, expanded in powers of tau
    coef[-1, 0] = p[-2]  # = P_{N-1} + c3 h^3 + c4 h^4 exactly
    coef[-1, 1] = -3.0 * c3 * hl**2 - 4.0 * c4 * hl**3
    coef[-1, 2] = 3.0 * c3 * hl + 6.0 * c4 * hl**2
    coef[-1, 3] = -c3 - 4.0 * c4 * hl
    coef[-1, 4] = c4
    return coef


def _closed_coefficients(p: np.ndarray, h: np.ndarray) -> np.ndarray:
    N = p.shape[0]
    D = np.roll(p, -1, axis=0) - p
    hm = np.roll(h, 1)  # h_{i-1}
    diag = 2.0 * (hm + h)
    rhs = 6.0 * (D / h[:, None] - np.roll(D, 1, axis=0) / hm[:, None])
    # cyclic tridiagonal: row i has h_{i-1} a_{i-1} + diag_i a_i + h_i a_{i+1}; corners
    # A[0, N-1] = A[N-1, 0] = h_{N-1}.  Sherman-Morrison: A = B + u v^T, B tridiagonal.
    beta = alpha = h[N - 1]
    gamma = -diag[0]
    ab = np.zeros((3, N))
    ab[0, 1:] = h[: N - 1]
    ab[2, :-1] = h[: N - 1]
    ab[1] = diag
    ab[1, 0] -= gamma
    ab[1, -1] -= alpha * beta / gamma
    u = np.zeros(N)
    u[0], u[-1] = gamma, alpha
    sol = solve_banded((1, 1), ab, np.column_stack([rhs, u]))
    y, z = sol[:, :2], sol[:, 2]
    vz = z[0] + z[-1] * beta / gamma
    vy = y[0] + y[-1] * beta / gamma
    acc = y - np.outer(z, vy / (1.0 + vz))
    coef = np.zeros((N, _MAX_DEGREE + 1, 2))
    _cubic(p, D, h, acc, np.roll(acc, -1, axis=0), coef)
    return coef
