"""The trajectory kinds of the REST contract, in SI, with one sampling interface.

=============  ======================================  ===================================
kind           class                                   total duration (``total_duration_s``)
=============  ======================================  ===================================
``circle``     :class:`CircleTrajectory`               ``cycles * period_s + ramp_s``
``line``       :class:`LineTrajectory`                 ``cycles * duration_s``
``freeform``   :class:`FreeformTrajectory`             open: ``cycles * duration_s``;
                                                       closed: ``cycles * duration_s + ramp_s``
``samples``    :class:`SampledTrajectory`              ``t_s[-1] - t_s[0]``
=============  ======================================  ===================================

Every kind has ``evaluate(t_s) -> (p, v, a)`` (arrays ``t.shape + (2,)``, m, m/s, m/s^2)
and ``sample(sample_hz=100) -> Samples``.  Values in and out are SI; the REST dicts (mm,
deg, s) and their conversion live at the web boundary (:mod:`app.convert`).

Phase ramp (circle, closed freeform)
    A periodic motion run at constant speed from t = 0 would start with a velocity step.
    The phase ``phi(t)`` (seconds of constant-speed motion) is therefore ramped: its rate
    ``phi'`` rises from 0 to 1 over ``ramp_s`` as the quintic smoothstep
    ``S(u) = 10 u^3 - 15 u^4 + 6 u^5`` (``u = t / ramp_s``), stays exactly 1, and falls
    back to 0 over the last ``ramp_s`` mirror-symmetrically.  ``phi`` is a sextic on each
    ramp, so position is C3 (jerk continuous) and velocity and acceleration are zero at
    both ends.  Each ramp covers ``ramp_s / 2`` of phase, so the total phase is exactly
    ``cycles * period_s`` (the motion ends where it started, after whole laps), the
    constant-speed part lasts ``cycles * period_s - ramp_s`` at exactly ``2 pi / period_s``
    (seed 000, eq. 49), and the total duration is ``cycles * period_s + ramp_s``.
    Default ``ramp_s = period_s / 2`` (a quarter lap each way); for a circle this keeps the
    acceleration magnitude during the ramps below the steady centripetal ``r omega^2``
    (the tangential peak is ``r omega^2 * 1.875 / pi``).  ``ramp_s = 0`` gives the pure
    constant-speed motion of eq. 49, with a velocity step at both ends.

Seed 000 eq. 49 is ``p = c + r (cos(pi - w t), sin(pi - w t))``: clockwise from the
rearmost point, i.e. ``CircleTrajectory(..., start_angle_rad=pi, direction=-1)``.  Its
eq. 50 (``v = (w r sin(pi - w t), -w r cos(pi - w t))``) is the correct derivative.

The played interpolant of given samples (samples kind)
    The motion through given samples ``(t_i, p_i)`` is the C2 cubic spline through them
    with *clamped* ends: zero velocity at the first and the last sample (the device starts
    from rest and stops at rest; ``scipy.interpolate.CubicSpline(bc_type="clamped")``).
    Position, velocity and acceleration are continuous everywhere; the jerk is constant on
    each interval (``6 c3``), which is what the continuous-time validator bounds.  Before
    the first sample and after the last the leg rests (p held, v = a = 0).  This is what
    is validated and what a player or a device link executes (``evaluate``).

Check segments (continuous-time validation)
    ``check_segments()`` describes the internal check grid that a validator needs to
    certify the motion at every instant (:mod:`robot.validation`): spans of time split
    into equal cells, each span with a bound on the end point's jerk ``|p'''|`` (m/s^3)
    over its cells.  Periodic repetitions are checked once (every lap of a circle's
    constant-speed part is the same motion, so is every out-and-back of a line and every
    other pass of an open curve): the spans cover one instance of every distinct stretch
    of the motion.  ``derivative_bounds()`` gives global bounds on ``|p'|, |p''|, |p'''|``
    (for time warps of the motion).  ``time_scaled(trajectory, s)`` is the same path
    ``s`` times faster (velocities x s, accelerations x s^2, jerks x s^3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np

from .. import bounds as _bounds
from ..bounds import MIN_RAMP_S
from ..errors import InputError
from .freeform import (
    MAX_COORD_M,
    MAX_DURATION_S,
    MAX_SAMPLES,
    MIN_CHORD_M,
    FreeformCurve,
    _count,
    _float_array,
    _number,
    _point,
    _points,
    _readonly,
    make_freeform,
    piecewise,
    sample_times,
)

__all__ = [
    "Samples",
    "Trajectory",
    "CircleTrajectory",
    "LineTrajectory",
    "FreeformTrajectory",
    "SampledTrajectory",
    "TimeScaled",
    "Segments",
    "time_scaled",
    "compiled",
    "sample_times",
    "MAX_CYCLES",
    "MAX_SAMPLES",
]

MAX_CYCLES = _bounds.MAX_CYCLES
DEFAULT_SAMPLE_HZ = 100.0


def _ro(a) -> np.ndarray:
    """A read-only float64 copy."""
    return _readonly(np.array(a, dtype=float, copy=True))


@dataclass(frozen=True, eq=False)
class Samples:
    """A sampled trajectory, SI: ``t_s`` (N,), ``p_m``, ``v_m_s``, ``a_m_s2`` (N, 2).

    The arrays are read-only copies.
    """

    t_s: np.ndarray
    p_m: np.ndarray
    v_m_s: np.ndarray
    a_m_s2: np.ndarray

    def __post_init__(self):
        for name in ("t_s", "p_m", "v_m_s", "a_m_s2"):
            object.__setattr__(self, name, _ro(getattr(self, name)))
        n = self.t_s.shape[0]
        if self.t_s.ndim != 1 or any(getattr(self, k).shape != (n, 2)
                                     for k in ("p_m", "v_m_s", "a_m_s2")):
            raise ValueError("Samples: t_s must be (N,) and p, v, a (N, 2)")

    def __len__(self) -> int:
        return int(self.t_s.shape[0])

    def time_scaled(self, speed: float) -> Samples:
        """The same motion played ``speed`` times faster: times / speed, velocities *
        speed, accelerations * speed^2 (what a playback speed factor does to the leg)."""
        s = float(speed)
        if not (math.isfinite(s) and s > 0):
            raise ValueError(f"speed must be a positive number, got {speed!r}")
        if s == 1.0:
            return self
        return Samples(self.t_s / s, self.p_m, self.v_m_s * s, self.a_m_s2 * (s * s))


@runtime_checkable
class Trajectory(Protocol):
    """What every trajectory kind offers."""

    kind: ClassVar[str]

    @property
    def total_duration_s(self) -> float: ...

    def evaluate(self, t_s) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...

    def sample(self, sample_hz: float = DEFAULT_SAMPLE_HZ) -> Samples: ...


def _sample(traj, sample_hz: float) -> Samples:
    t = sample_times(traj.total_duration_s, sample_hz)
    p, v, a = traj.evaluate(t)
    return Samples(t, p, v, a)


def _times(t_s) -> np.ndarray:
    t = np.asarray(t_s, dtype=float)
    if not np.all(np.isfinite(t)):
        raise InputError("t_s", None, "finite times", "t_s must be finite")
    return t


def _pair(fieldname: str, value: Any) -> tuple[float, float]:
    """A finite [x, y] in metres."""
    def lim(u) -> str:
        return f"{MAX_COORD_M * u.factor('m'):g} {u.unit('m')}"

    def allowed(u) -> str:
        return f"[x, y], finite, |x|, |y| <= {lim(u)}"

    arr = _float_array(value)
    if arr is None or arr.shape != (2,):
        raise InputError.written(lambda u: InputError(
            u.name(fieldname), value, allowed(u), f"{u.name(fieldname)} must be [x, y]"))
    if not np.all(np.isfinite(arr)) or np.any(np.abs(arr) > MAX_COORD_M):
        raise InputError.written(lambda u: InputError(
            u.name(fieldname), _point(u, arr), allowed(u),
            f"{u.name(fieldname)} must be finite and within {lim(u)} of the hip"))
    return float(arr[0]), float(arr[1])


# -- phase ramp ----------------------------------------------------------------------

def _smooth(u):
    return u**3 * (10.0 + u * (-15.0 + 6.0 * u))


def _smooth_d(u):
    return 30.0 * u**2 * (1.0 - u) ** 2


def _smooth_int(u):  # integral of _smooth from 0 to u
    return u**4 * (2.5 + u * (-3.0 + u))


def _phase(t: np.ndarray, total_phase_s: float, ramp_s: float):
    """``(phi, phi', phi'')`` of the ramped phase (module docstring), clamped outside."""
    R, Phi = ramp_s, total_phase_s
    T = Phi + R
    inside = (t >= 0.0) & (t <= T)
    tc = np.clip(t, 0.0, T)
    if R == 0.0:
        return tc, inside.astype(float), np.zeros_like(tc)
    u = np.clip(tc / R, 0.0, 1.0)
    w = np.clip((T - tc) / R, 0.0, 1.0)
    up, down = tc < R, tc > T - R
    phi = np.where(up, R * _smooth_int(u),
                   np.where(down, Phi - R * _smooth_int(w), 0.5 * R + (tc - R)))
    dphi = np.where(up, _smooth(u), np.where(down, _smooth(w), 1.0))
    ddphi = np.where(up, _smooth_d(u) / R, np.where(down, -_smooth_d(w) / R, 0.0))
    return phi, np.where(inside, dphi, 0.0), np.where(inside, ddphi, 0.0)


def _ramp(value: Any, lap_s: float, cycles: int) -> float:
    if value is None:
        return 0.5 * lap_s
    hi = cycles * lap_s
    ramp = _number("ramp_s", value, lo=0.0, hi=hi, lo_open=False, unit="s")
    if 0.0 < ramp < MIN_RAMP_S:
        raise InputError("ramp_s", value, f"0 (no ramp) or {MIN_RAMP_S:g}..{hi:g} s",
                         f"ramp_s = {ramp:g} s is shorter than the shortest ramp "
                         f"({MIN_RAMP_S:g} s); 0 starts at full speed")
    return ramp


# -- check segments (continuous-time validation) --------------------------------------

#: Cells per lap (circle, closed curve), per pass (open curve) or per out-and-back (line).
CELLS_PER_LAP = 1024
#: Fewest cells across a phase ramp, and across one spline piece / one sample interval.
CELLS_PER_RAMP = 64
CELLS_PER_PIECE = 4
#: max |S'| and max |S''| of the quintic smoothstep S (at u = 1/2 and u = 1/2 -+ sqrt(3)/6)
S1_MAX = 15.0 / 8.0
S2_MAX = 10.0 / math.sqrt(3.0)
S3_MAX = 60.0  # max |S'''|, at u = 0 and u = 1


@dataclass(frozen=True, eq=False)
class Segments:
    """The internal check grid of a motion: span ``s`` runs from ``t0_s[s]`` to ``t1_s[s]``
    in ``cells[s]`` equal cells, with ``|p'''| <= jerk_m_s3[s]`` over it (SI, shape (S,)).

    ``steps`` lists ``(t_s, dv_m_s)``: instants where the velocity jumps (a circle with
    ``ramp_s = 0`` starts and stops that way): infinite acceleration there.
    """

    t0_s: np.ndarray
    t1_s: np.ndarray
    cells: np.ndarray
    jerk_m_s3: np.ndarray
    steps: tuple[tuple[float, float], ...] = ()

    def __post_init__(self):
        object.__setattr__(self, "t0_s", _ro(self.t0_s))
        object.__setattr__(self, "t1_s", _ro(self.t1_s))
        object.__setattr__(self, "cells", _readonly(np.array(self.cells, dtype=np.int64)))
        object.__setattr__(self, "jerk_m_s3", _ro(self.jerk_m_s3))

    @property
    def n_cells(self) -> int:
        return int(self.cells.sum())

    @property
    def n_points(self) -> int:
        """Check points (each span's cells + 1)."""
        return int(self.cells.sum() + self.cells.shape[0])

    @property
    def checked_s(self) -> float:
        return float(np.sum(self.t1_s - self.t0_s))

    @property
    def max_cell_s(self) -> float:
        return float(np.max((self.t1_s - self.t0_s) / self.cells)) if self.cells.size else 0.0

    def scaled(self, start_s: float, s: float) -> Segments:
        """The grid of the motion played ``s`` times faster (time origin ``start_s``)."""
        return Segments(start_s + (self.t0_s - start_s) / s, start_s + (self.t1_s - start_s) / s,
                        self.cells, self.jerk_m_s3 * s**3,
                        tuple((start_s + (t - start_s) / s, dv * s) for t, dv in self.steps))


def _segs(rows: list[tuple[float, float, float, float]], steps=()) -> Segments:
    a = np.array(rows, dtype=float).reshape(-1, 4)
    return Segments(a[:, 0], a[:, 1], np.maximum(a[:, 2], 1).astype(np.int64), a[:, 3],
                    tuple(steps))


def _cells(length: float, h: float) -> int:
    return max(1, int(math.ceil(length / h - 1e-9)))


def poly_bounds(coef: np.ndarray, h: np.ndarray, order: int) -> np.ndarray:
    """``max |p^(order)|`` over each piece ``0 <= tau <= h`` of ascending-power pieces
    ``coef`` (S, K, 2), bounded by the triangle inequality (exact for a constant), (S,)."""
    K = coef.shape[1]
    out = np.zeros(coef.shape[0:1] + (2,))
    for k in range(order, K):
        out += np.abs(coef[:, k]) * (math.perm(k, order) * h[:, None] ** (k - order))
    return np.hypot(out[:, 0], out[:, 1])


def _piece_rows(knots: np.ndarray, j3: np.ndarray, a: float, b: float, lap_s: float,
                shift_s: float, h_max: float) -> list:
    """Segments over the phase range ``[a, b]`` (``b - a <= lap_s``) of a periodic curve
    of pieces between ``knots``, at wall time ``phase + shift_s``."""
    rows = []
    for k in range(int(math.floor(a / lap_s)), int(math.floor(b / lap_s)) + 1):
        lo = np.maximum(k * lap_s + knots[:-1], a)
        hi = np.minimum(k * lap_s + knots[1:], b)
        keep = hi > lo
        for x, y, j in zip(lo[keep], hi[keep], j3[keep], strict=True):
            rows.append((x + shift_s, y + shift_s,
                         max(CELLS_PER_PIECE, _cells(y - x, h_max)), j))
    return rows


# -- circle --------------------------------------------------------------------------

@dataclass(frozen=True)
class CircleTrajectory:
    """A circle at constant angular speed ``2 pi / period_s`` between two phase ramps.

    Attributes (SI):
        center_m: (x, y), metres.
        radius_m: ``0 < r <= 2 m`` (:data:`robot.bounds.MAX_RADIUS_M`).
        period_s: one lap at full speed, ``0 < T <= 3600 s``.
        cycles: whole laps, 1..1000.
        start_angle_rad: angle of the start point about the centre, from +x, CCW.
        direction: +1 counter-clockwise, -1 clockwise.
        ramp_s: phase-ramp time at each end, ``0 <= ramp_s <= cycles * period_s``;
            ``None`` -> ``period_s / 2``.

    ``total_duration_s = cycles * period_s + ramp_s``.
    """

    kind: ClassVar[str] = "circle"

    center_m: tuple[float, float]
    radius_m: float
    period_s: float
    cycles: int = 1
    start_angle_rad: float = 0.0
    direction: int = 1
    ramp_s: float | None = None

    def __post_init__(self):
        s = object.__setattr__
        s(self, "center_m", _pair("center_m", self.center_m))
        s(self, "radius_m", _number("radius_m", self.radius_m, lo=0.0, hi=_bounds.MAX_RADIUS_M,
                                    unit="m"))
        s(self, "period_s", _number("period_s", self.period_s, lo=_bounds.MIN_TIME_S,
                                    lo_open=False, hi=MAX_DURATION_S, unit="s"))
        s(self, "cycles", _count("cycles", self.cycles, lo=1, hi=MAX_CYCLES))
        s(self, "start_angle_rad", _number("start_angle_rad", self.start_angle_rad,
                                           lo=-2.0 * math.pi, hi=2.0 * math.pi,
                                           lo_open=False, unit="rad"))
        if isinstance(self.direction, bool) or self.direction not in (1, -1):
            raise InputError("direction", self.direction, "'ccw' (+1) or 'cw' (-1)",
                             f"unknown direction {self.direction!r}")
        s(self, "direction", int(self.direction))
        s(self, "ramp_s", _ramp(self.ramp_s, self.period_s, self.cycles))

    @property
    def omega_rad_s(self) -> float:
        """Signed angular speed of the constant-speed part, rad/s."""
        return self.direction * 2.0 * math.pi / self.period_s

    @property
    def total_duration_s(self) -> float:
        return self.cycles * self.period_s + self.ramp_s

    def evaluate(self, t_s):
        t = _times(t_s)
        phi, dphi, ddphi = _phase(t, self.cycles * self.period_s, self.ramp_s)
        w = self.omega_rad_s
        th = self.start_angle_rad + w * phi
        dth, ddth = w * dphi, w * ddphi
        r = self.radius_m
        c, s = np.cos(th), np.sin(th)
        radial = np.stack([c, s], axis=-1)
        tangent = np.stack([-s, c], axis=-1)
        p = np.asarray(self.center_m) + r * radial
        v = (r * dth)[..., None] * tangent
        a = (r * ddth)[..., None] * tangent - (r * dth**2)[..., None] * radial
        return p, v, a

    def sample(self, sample_hz: float = DEFAULT_SAMPLE_HZ) -> Samples:
        return _sample(self, sample_hz)

    start_s: ClassVar[float] = 0.0

    def _compiled(self):
        return (1, (self.center_m[0], self.center_m[1], self.radius_m, self.omega_rad_s,
                    self.start_angle_rad, self.cycles * self.period_s, self.ramp_s), None, None)

    def check_segments(self) -> Segments:
        """Both phase ramps and one lap of the constant-speed part (module docstring)."""
        P, R, c = self.period_s, self.ramp_s, self.cycles
        w, r = abs(self.omega_rad_s), self.radius_m
        h = P / CELLS_PER_LAP
        rows = []
        if R > 0.0:
            hr = min(h, R / CELLS_PER_RAMP)
            j3 = r * (w * S2_MAX / R**2 + w**3 + 3.0 * w**2 * S1_MAX / R)
            rows += [(0.0, R, _cells(R, hr), j3), (c * P, c * P + R, _cells(R, hr), j3)]
        const = c * P - R
        if const > 0.0:
            span = min(P, const)
            rows.append((R, R + span, _cells(span, h), r * w**3))
        steps = () if R > 0.0 else ((0.0, r * w), (c * P, r * w))
        return _segs(rows, steps)

    def derivative_bounds(self) -> tuple[float, float, float]:
        """Bounds on ``|p'|, |p''|, |p'''|`` over the whole motion (m/s, m/s^2, m/s^3)."""
        w, r, R = abs(self.omega_rad_s), self.radius_m, self.ramp_s
        if R == 0.0:
            return r * w, r * w * w, r * w**3
        return (r * w, r * (w * S1_MAX / R + w * w),
                r * (w * S2_MAX / R**2 + w**3 + 3.0 * w**2 * S1_MAX / R))


# -- line ----------------------------------------------------------------------------

@dataclass(frozen=True)
class LineTrajectory:
    """Out and back along a segment, a minimum-jerk (quintic) profile each way.

    ``duration_s`` is one whole out-and-back (``duration_s / 2`` each way); the motion
    stops (v = a = 0) at each turn and ends at ``start_m`` after ``cycles`` round trips.
    ``total_duration_s = cycles * duration_s``.  Peak speed ``3.75 L / duration_s``.
    """

    kind: ClassVar[str] = "line"

    start_m: tuple[float, float]
    end_m: tuple[float, float]
    duration_s: float
    cycles: int = 1

    def __post_init__(self):
        s = object.__setattr__
        s(self, "start_m", _pair("start_m", self.start_m))
        s(self, "end_m", _pair("end_m", self.end_m))
        s(self, "duration_s", _number("duration_s", self.duration_s, lo=_bounds.MIN_TIME_S,
                                      lo_open=False, hi=MAX_DURATION_S, unit="s"))
        s(self, "cycles", _count("cycles", self.cycles, lo=1, hi=MAX_CYCLES))
        if self.length_m < MIN_CHORD_M:
            end_m = self.end_m
            raise InputError.written(lambda u: InputError(
                u.name("end_m"), _point(u, end_m),
                f"at least {MIN_CHORD_M * u.factor('m'):g} {u.unit('m')} from {u.name('start_m')}",
                f"{u.name('end_m')} coincides with {u.name('start_m')}: the line has no length"))

    @property
    def length_m(self) -> float:
        return math.hypot(self.end_m[0] - self.start_m[0], self.end_m[1] - self.start_m[1])

    @property
    def total_duration_s(self) -> float:
        return self.cycles * self.duration_s

    def evaluate(self, t_s):
        t = _times(t_s)
        D, T = self.duration_s, self.total_duration_s
        half = 0.5 * D
        tc = np.clip(t, 0.0, T)
        w = tc - D * np.minimum(np.floor(tc / D), self.cycles - 1)
        back = w > half
        u = np.clip(np.where(back, w - half, w) / half, 0.0, 1.0)
        s = np.where(back, 1.0 - _smooth(u), _smooth(u))
        ds = np.where(back, -1.0, 1.0) * _smooth_d(u) / half
        dds = np.where(back, -1.0, 1.0) * 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / half**2
        p0 = np.asarray(self.start_m)
        d = np.asarray(self.end_m) - p0
        return p0 + s[..., None] * d, ds[..., None] * d, dds[..., None] * d

    def sample(self, sample_hz: float = DEFAULT_SAMPLE_HZ) -> Samples:
        return _sample(self, sample_hz)

    start_s: ClassVar[float] = 0.0

    def _compiled(self):
        d = np.asarray(self.end_m) - np.asarray(self.start_m)
        return (2, (self.start_m[0], self.start_m[1], float(d[0]), float(d[1]), self.duration_s,
                    float(self.cycles), self.total_duration_s), None, None)

    def check_segments(self) -> Segments:
        """One out-and-back (every cycle is the same motion)."""
        return _segs([(0.0, self.duration_s, CELLS_PER_LAP // 2, self.derivative_bounds()[2])])

    def derivative_bounds(self) -> tuple[float, float, float]:
        L, half = self.length_m, 0.5 * self.duration_s
        return L * S1_MAX / half, L * S2_MAX / half**2, L * S3_MAX / half**3


# -- freeform ------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class FreeformTrajectory:
    """A drawn curve smoothed by :func:`robot.plans.freeform.make_freeform`.

    Open (``closed=False``): the rest-to-rest 4-3-...-3-4 curve over ``duration_s``;
    with ``cycles > 1`` it is retraced alternately backwards and forwards (each pass
    starts and stops at rest, so the joins are C2).  ``total_duration_s = cycles *
    duration_s``.  ``ramp_s`` must be None or 0.

    Closed: the periodic C2 cubic spline, one lap in ``duration_s``, run for ``cycles``
    laps between two phase ramps (module docstring).  ``total_duration_s = cycles *
    duration_s + ramp_s``, ``ramp_s`` defaults to ``duration_s / 2``.
    """

    kind: ClassVar[str] = "freeform"

    waypoints_m: np.ndarray
    duration_s: float
    closed: bool = False
    cycles: int = 1
    ramp_s: float | None = None
    curve: FreeformCurve = field(init=False, repr=False)

    def __post_init__(self):
        s = object.__setattr__
        curve = make_freeform(self.waypoints_m, self.duration_s, closed=self.closed)
        s(self, "curve", curve)
        s(self, "waypoints_m", curve.waypoints_m)
        s(self, "duration_s", curve.duration_s)
        s(self, "closed", curve.closed)
        s(self, "cycles", _count("cycles", self.cycles, lo=1, hi=MAX_CYCLES))
        if self.closed:
            s(self, "ramp_s", _ramp(self.ramp_s, self.duration_s, self.cycles))
        else:
            if self.ramp_s not in (None, 0, 0.0):
                raise InputError("ramp_s", self.ramp_s, "0 or absent for an open curve",
                                 "an open curve starts and stops at rest: ramp_s applies "
                                 "to closed curves only")
            s(self, "ramp_s", 0.0)

    @property
    def total_duration_s(self) -> float:
        return self.cycles * self.duration_s + self.ramp_s

    def evaluate(self, t_s):
        t = _times(t_s)
        c, T = self.curve, self.duration_s
        if self.closed:
            phi, dphi, ddphi = _phase(t, self.cycles * T, self.ramp_s)
            p, v, a = c.evaluate(phi)
            return (p, v * dphi[..., None],
                    a * (dphi**2)[..., None] + v * ddphi[..., None])
        tc = np.clip(t, 0.0, self.total_duration_s)
        k = np.minimum(np.floor(tc / T), self.cycles - 1)
        w = tc - k * T
        back = (k % 2) == 1
        p, v, a = c.evaluate(np.where(back, T - w, w))
        sign = np.where(back, -1.0, 1.0)[..., None]
        return p, v * sign, a

    def sample(self, sample_hz: float = DEFAULT_SAMPLE_HZ) -> Samples:
        return _sample(self, sample_hz)

    start_s: ClassVar[float] = 0.0

    def _piece_bounds(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        c = self.curve
        h = np.diff(c.knots_s)
        return h, poly_bounds(c.coefficients, h, 1), poly_bounds(c.coefficients, h, 2), \
            poly_bounds(c.coefficients, h, 3)

    def _compiled(self):
        c = self.curve
        if self.closed:
            par = (self.cycles * self.duration_s, self.ramp_s, self.duration_s)
            return 3, par, c.coefficients, c.knots_s
        par = (self.total_duration_s, self.duration_s, float(self.cycles))
        return 4, par, c.coefficients, c.knots_s

    def check_segments(self) -> Segments:
        """Open: the first two passes (forward, backward; later passes repeat them), one
        span per piece.  Closed: both phase ramps and one lap of constant speed."""
        c, T = self.curve, self.duration_s
        knots = c.knots_s
        h, b1, b2, b3 = self._piece_bounds()
        h_max = T / CELLS_PER_LAP
        if not self.closed:
            rows = [(float(x), float(y), max(CELLS_PER_PIECE, _cells(y - x, h_max)), float(j))
                    for x, y, j in zip(knots[:-1], knots[1:], b3, strict=True)]
            if self.cycles > 1:  # the backward pass: piece j runs over [2T - k_{j+1}, 2T - k_j]
                rows += [(2 * T - y, 2 * T - x, n, j) for x, y, n, j in rows]
            return _segs(rows)
        R, cyc = self.ramp_s, self.cycles
        P1, P2, P3 = float(b1.max()), float(b2.max()), float(b3.max())
        rows = []
        if R > 0.0:
            hr = min(h_max, R / CELLS_PER_RAMP, float(h.min()) / CELLS_PER_PIECE)
            j3 = P3 + 3.0 * P2 * S1_MAX / R + P1 * S2_MAX / R**2
            rows += [(0.0, R, _cells(R, hr), j3), (cyc * T, cyc * T + R, _cells(R, hr), j3)]
        a, b = 0.5 * R, cyc * T - 0.5 * R  # phase range of the constant-speed part
        if b > a:
            rows += _piece_rows(knots, b3, a, min(b, a + T), T, 0.5 * R, h_max)
        steps = () if R > 0.0 else ((0.0, float(np.linalg.norm(c.evaluate(0.0)[1]))),
                                    (cyc * T, float(np.linalg.norm(c.evaluate(0.0)[1]))))
        return _segs(rows, steps)

    def derivative_bounds(self) -> tuple[float, float, float]:
        _, b1, b2, b3 = self._piece_bounds()
        P1, P2, P3 = float(b1.max()), float(b2.max()), float(b3.max())
        R = self.ramp_s
        if not self.closed or R == 0.0:
            return P1, P2, P3
        return P1, P2 + P1 * S1_MAX / R, P3 + 3.0 * P2 * S1_MAX / R + P1 * S2_MAX / R**2


# -- samples -------------------------------------------------------------------------

def _spline(t: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Ascending-power coefficients ``(N - 1, 4, 2)`` (local time) of the clamped C2 cubic
    spline through ``(t, p)`` (module docstring); two samples: the rest-to-rest cubic."""
    from scipy.interpolate import CubicSpline

    cs = CubicSpline(t, p, axis=0, bc_type="clamped")
    return np.ascontiguousarray(np.transpose(cs.c[::-1], (1, 0, 2)))


@dataclass(frozen=True, eq=False)
class SampledTrajectory:
    """Given samples: ``t_s`` (N,) strictly increasing, ``p_m`` (N, 2), 2 <= N <= MAX_GIVEN_SAMPLES.

    Times are kept as given (they need not start at 0): ``total_duration_s = t_s[-1] -
    t_s[0]``, ``start_s = t_s[0]``.  The motion is the clamped C2 cubic spline through the
    samples (module docstring); ``v_m_s`` and ``a_m_s2`` are its velocity and acceleration
    at the given times.  ``sample()`` returns the given samples (``sample_hz`` is for the
    parametric kinds and is ignored here).
    """

    kind: ClassVar[str] = "samples"

    t_s: np.ndarray
    p_m: np.ndarray
    v_m_s: np.ndarray = field(init=False, repr=False)
    a_m_s2: np.ndarray = field(init=False, repr=False)
    coefficients: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        s = object.__setattr__
        allowed = f"2..{_bounds.MAX_GIVEN_SAMPLES} finite times, strictly increasing"
        t = _float_array(self.t_s)
        if t is None:
            raise InputError("t_s", None, allowed, "t_s must be a list of numbers")
        if t.ndim != 1 or not 2 <= t.shape[0] <= _bounds.MAX_GIVEN_SAMPLES:
            raise InputError("t_s", None, allowed,
                             f"t_s must be a list of 2..{_bounds.MAX_GIVEN_SAMPLES} times, got shape "
                             f"{t.shape}")
        bad = ~np.isfinite(t)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise InputError(f"t_s[{i}]", float(t[i]), allowed, f"t_s[{i}] is not finite")
        nonincr = np.diff(t) <= 0.0
        if nonincr.any():
            i = int(np.flatnonzero(nonincr)[0]) + 1
            raise InputError(f"t_s[{i}]", float(t[i]), f"> t_s[{i - 1}] = {t[i - 1]:g} s",
                             f"t_s must be strictly increasing: t_s[{i}] = {t[i]:g} s "
                             f"is not after t_s[{i - 1}] = {t[i - 1]:g} s")
        p = _points("p_m", self.p_m, min_count=t.shape[0], max_count=t.shape[0])
        coef = _spline(t, p)
        s(self, "t_s", _readonly(t))
        s(self, "p_m", _readonly(p))
        s(self, "coefficients", _readonly(coef))
        v = np.empty_like(p)
        a = np.empty_like(p)
        v[:-1], a[:-1] = coef[:, 1], 2.0 * coef[:, 2]
        h = t[-1] - t[-2]
        c = coef[-1]
        v[-1] = c[1] + 2.0 * c[2] * h + 3.0 * c[3] * h * h
        a[-1] = 2.0 * c[2] + 6.0 * c[3] * h
        s(self, "v_m_s", _readonly(v))
        s(self, "a_m_s2", _readonly(a))

    @property
    def start_s(self) -> float:
        return float(self.t_s[0])

    @property
    def total_duration_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0])

    def evaluate(self, t_s):
        """p, v, a of the clamped spline at ``t_s`` (at rest outside the samples)."""
        t = _times(t_s)
        tc = np.clip(t, self.t_s[0], self.t_s[-1])
        i = np.clip(np.searchsorted(self.t_s, tc, side="right") - 1, 0, self.t_s.shape[0] - 2)
        p, v, a = piecewise(self.coefficients, i, tc - self.t_s[i])
        outside = ((t < self.t_s[0]) | (t > self.t_s[-1]))[..., None]
        if outside.any():
            v = np.where(outside, 0.0, v)
            a = np.where(outside, 0.0, a)
        return p, v, a

    def _compiled(self):
        return 5, (), self.coefficients, self.t_s

    def check_segments(self) -> Segments:
        """Every sample interval, at least CELLS_PER_PIECE cells each."""
        t = self.t_s
        h = np.diff(t)
        j3 = 6.0 * np.hypot(self.coefficients[:, 3, 0], self.coefficients[:, 3, 1])
        h_max = self.total_duration_s / CELLS_PER_LAP
        cells = np.maximum(CELLS_PER_PIECE, np.ceil(h / h_max - 1e-9)).astype(np.int64)
        return Segments(t[:-1], t[1:], cells, j3)

    def derivative_bounds(self) -> tuple[float, float, float]:
        h = np.diff(self.t_s)
        c = self.coefficients
        return (float(poly_bounds(c, h, 1).max()), float(poly_bounds(c, h, 2).max()),
                float(poly_bounds(c, h, 3).max()))

    def sample(self, sample_hz: float | None = None) -> Samples:
        return Samples(self.t_s, self.p_m, self.v_m_s, self.a_m_s2)


# -- time scaling --------------------------------------------------------------------

class TimeScaled:
    """``base`` played ``speed`` times faster, about its start time ``t0``: position at
    time ``t`` is ``base``'s at ``t0 + (t - t0) * speed``; velocities x speed,
    accelerations x speed^2, jerks x speed^3.  Immutable; build with :func:`time_scaled`.
    """

    def __init__(self, base, speed: float):
        s = float(speed)
        if not (math.isfinite(s) and s > 0.0):
            raise ValueError(f"speed must be a positive number, got {speed!r}")
        self._base, self._speed = base, s

    kind = property(lambda self: self._base.kind)
    base = property(lambda self: self._base)
    speed = property(lambda self: self._speed)

    @property
    def start_s(self) -> float:
        return float(getattr(self._base, "start_s", 0.0))

    @property
    def total_duration_s(self) -> float:
        return self._base.total_duration_s / self._speed

    def evaluate(self, t_s):
        t0, s = self.start_s, self._speed
        p, v, a = self._base.evaluate(t0 + (_times(t_s) - t0) * s)
        return p, v * s, a * (s * s)

    def check_segments(self) -> Segments:
        return self._base.check_segments().scaled(self.start_s, self._speed)

    def derivative_bounds(self) -> tuple[float, float, float]:
        b1, b2, b3 = self._base.derivative_bounds()
        s = self._speed
        return b1 * s, b2 * s * s, b3 * s**3

    def sample(self, sample_hz: float = DEFAULT_SAMPLE_HZ) -> Samples:
        if self.kind == "samples":
            return self._base.sample().time_scaled(self._speed) if self.start_s == 0.0 else \
                _sample_at(self, self.start_s + (self._base.t_s - self.start_s) / self._speed)
        return _sample(self, sample_hz)


def _sample_at(traj, t: np.ndarray) -> Samples:
    p, v, a = traj.evaluate(t)
    return Samples(t, p, v, a)


def time_scaled(trajectory, speed: float):
    """``trajectory`` played ``speed`` times faster (a :class:`TimeScaled`; nested scalings
    fold into one; ``speed == 1`` returns ``trajectory`` itself)."""
    s = float(speed)
    if isinstance(trajectory, TimeScaled):
        return time_scaled(trajectory.base, trajectory.speed * s)
    if s == 1.0:
        return trajectory
    return TimeScaled(trajectory, s)


def compiled(trajectory):
    """The compiled form of a trajectory (any kind, or one :func:`time_scaled`) for
    :func:`robot._fast.eval_points` and :func:`robot._fast.fused_spans`: ``(kind, fp,
    coef, knots)`` with ``fp = (t0, speed, parameters...)``, or None for anything else.
    The compiled evaluation follows each kind's ``evaluate`` formula by formula (the
    tests compare the two)."""
    base, t0, speed = trajectory, 0.0, 1.0
    if isinstance(trajectory, TimeScaled):
        base, t0, speed = trajectory.base, trajectory.start_s, trajectory.speed
    form = getattr(base, "_compiled", None)
    if form is None:
        return None
    kind, par, coef, knots = form()
    if coef is None:
        coef, knots = np.zeros((1, 1, 2)), np.array([0.0, 1.0])
    fp = np.array([t0, speed, *par], dtype=float)
    return (int(kind), fp, np.ascontiguousarray(coef, dtype=float),
            np.ascontiguousarray(knots, dtype=float))
