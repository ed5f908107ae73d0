"""The lift r of an ankle-trainer exercise: seed 003's translation along the P joint.

Seed 003 (section 2) asks the mechanism for one translation (the foot lifted off the
ground, 0..200 mm) besides its two rotations; eq. 9 gives the range of r (units of a1,
the RRR limbs' platform radius, eq. 23) over which every pose of the task workspace
assembles.  An exercise may hold r constant (as before) or move it along the path:

``constant``
    ``r`` throughout.
``sweep``
    from ``r_from`` to ``r_to`` over the exercise's whole duration, a minimum-jerk
    (quintic) profile: one way (``back=False``), or out and back ``cycles`` times
    (``back=True``, the default: the lift ends where it started, as the plate does).
``waypoints``
    one r per waypoint of a drawn (freeform) path, smoothed by the same spline as the
    path and on the same knots (times by chord length in (theta, psi)): rest-to-rest
    4-3-...-3-4 for an open curve, periodic C2 for a closed one.  The lift is at every
    waypoint when the plate is.
``samples``
    one r per given sample, through the clamped C2 cubic spline the samples are played
    through.

Every profile is ``r(t) = offset + scale * p(t)[:, 0]`` with ``p`` a trajectory of
:mod:`robot.plans.trajectory` (or constant), so it evaluates exactly at any time, time
scales with the path and has derivative bounds for certifying the motion between check
points (:func:`robot.ankle.validation.validate_path`).

The absolute size: seed 003 gives only ratios (eq. 23).  :data:`DEFAULT_A1_MM` (70 mm) is
ASSUMED: it makes the foot plate (3.6 a1 along the foot in the console's drawing) about
0.25 m long, a foot's length.  At Table 2's design eq. 9's range of r is 3.98..5.90 a1,
a stroke of 1.92 a1 = 134 mm at 70 mm; section 2's 200 mm needs a1 >= 104 mm.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._checks import count, in_span
from ..errors import InputError

__all__ = [
    "A1_MM_RANGE",
    "DEFAULT_A1_MM",
    "DEFAULT_MAX_LIFT_ACCEL_MM_S2",
    "DEFAULT_MAX_LIFT_SPEED_MM_S",
    "Lift",
    "R_MAX",
    "constant_lift",
    "samples_lift",
    "sweep_lift",
    "waypoints_lift",
]

#: ASSUMED absolute size of a1 (mm): seed 003 gives ratios only (module docstring).
DEFAULT_A1_MM = 70.0
A1_MM_BASIS = ("seed 003 gives only the ratios lambda = lengths / a1 (eq. 23); a1 = 70 mm "
               "makes the foot plate (3.6 a1) about 0.25 m long, a foot's length")
#: the a1 a request may set (mm)
A1_MM_RANGE = (20.0, 300.0)
#: ASSUMED console limits of the lift's speed and acceleration: seed 003 gives none (its
#: actuators are pneumatic muscles); a slow passive lift of the foot.  A request may only
#: tighten them.
DEFAULT_MAX_LIFT_SPEED_MM_S = 100.0
DEFAULT_MAX_LIFT_ACCEL_MM_S2 = 500.0
#: r beyond this (units of a1) is refused outright (the REST bound of ``r``)
R_MAX = 100.0


def _r_value(fieldname: str, value: Any) -> float:
    return in_span(fieldname, value, 0.0, R_MAX, note="units of a1")


@dataclass(frozen=True, eq=False)
class Lift:
    """``r(t) = offset + scale * traj.evaluate(t)[0][:, 0]`` (``traj`` None: constant
    ``offset``).  ``spec`` is the request (units of a1)."""

    kind: str
    spec: dict
    offset: float
    scale: float = 0.0
    traj: Any = field(default=None, repr=False)

    @property
    def constant(self) -> bool:
        return self.traj is None

    def evaluate(self, t_s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(r, r', r'')`` at times ``t_s`` (units of a1, per s, per s^2)."""
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        if self.traj is None:
            return np.full(t.shape, self.offset), np.zeros(t.shape), np.zeros(t.shape)
        p, v, a = self.traj.evaluate(t)
        return self.offset + self.scale * p[:, 0], self.scale * v[:, 0], self.scale * a[:, 0]

    def derivative_bounds(self) -> tuple[float, float, float]:
        """Bounds of ``|r'|``, ``|r''|``, ``|r'''|`` over the whole motion."""
        if self.traj is None:
            return 0.0, 0.0, 0.0
        b = self.traj.derivative_bounds()
        s = abs(self.scale)
        return s * b[0], s * b[1], s * b[2]

    def time_scaled(self, speed: float) -> Lift:
        if self.traj is None:
            return self
        from ..plans.trajectory import time_scaled

        return Lift(self.kind, self.spec, self.offset, self.scale, time_scaled(self.traj, speed))


def constant_lift(r: float) -> Lift:
    rr = _r_value("lift.r", r)
    return Lift("constant", {"kind": "constant", "r": rr}, rr)


def sweep_lift(r_from: float, r_to: float, duration_s: float, *, back: bool = True,
               cycles: int = 1) -> Lift:
    """A minimum-jerk lift from ``r_from`` to ``r_to`` over ``duration_s`` (the whole
    exercise): one way, or out and back ``cycles`` times (``back``)."""
    from ..plans.trajectory import FreeformTrajectory, LineTrajectory

    a, b = _r_value("lift.r_from", r_from), _r_value("lift.r_to", r_to)
    if abs(b - a) < 1e-6:
        raise InputError("lift.r_to", b, f"a lift other than r_from = {a:g} (or a constant lift)",
                         "r_to equals r_from: a sweep needs two different lifts")
    count("lift.cycles", cycles, lo=1, hi=1000, allowed="a whole number 1..1000")
    if not back and cycles != 1:
        raise InputError("lift.cycles", int(cycles), "1 for a one-way sweep (back = false)",
                         "a one-way sweep runs once over the exercise")
    T = float(duration_s)
    spec = {"kind": "sweep", "r_from": a, "r_to": b, "back": bool(back), "cycles": int(cycles)}
    try:
        if back:
            traj = LineTrajectory((0.0, 0.0), (1.0, 0.0), T / cycles, cycles=int(cycles))
        else:
            traj = FreeformTrajectory(np.array([[0.0, 0.0], [1.0, 0.0]]), T)
    except InputError as e:  # the exercise's duration per sweep, out of the profile's range
        raise InputError("lift", spec, f"a sweep of {e.allowed} each (the exercise's duration "
                         "divided by lift.cycles)", f"the lift sweep cannot run: {e.reason}") from None
    return Lift("sweep", spec, a, b - a, traj)


def _values(fieldname: str, values: Sequence[float], n: int, what: str) -> np.ndarray:
    try:
        r = np.asarray(values, dtype=float).ravel()
    except (TypeError, ValueError):
        raise InputError(fieldname, None, f"{n} numbers 0..{R_MAX:g} (units of a1)",
                         f"{fieldname} must be a list of numbers") from None
    if r.size != n:
        raise InputError(fieldname, int(r.size), f"one r per {what} ({n})",
                         f"{fieldname} has {r.size} values for {n} {what}s")
    bad = ~(np.isfinite(r) & (r >= 0.0) & (r <= R_MAX))
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise InputError(f"{fieldname}[{i}]", float(r[i]), f"0..{R_MAX:g} (units of a1)",
                         f"{fieldname}[{i}] = {r[i]:g} is outside 0..{R_MAX:g} (units of a1)")
    return r


def _unit(r: np.ndarray) -> tuple[float, float, np.ndarray]:
    off = float(r[0])
    scale = max(1.0, float(np.abs(r - off).max()))
    return off, scale, np.stack([(r - off) / scale, np.zeros_like(r)], -1)


def waypoints_lift(freeform, r_values: Sequence[float]) -> Lift:
    """One r per waypoint of a :class:`robot.plans.trajectory.FreeformTrajectory` (the drawn
    path's), on the path's own knots and spline (module docstring)."""
    from ..plans.freeform import FreeformCurve, _closed_coefficients, _open_coefficients

    c = freeform.curve
    n = c.waypoints_m.shape[0]
    r = _values("lift.r", r_values, n, "waypoint")
    off, scale, p = _unit(r)
    h = np.diff(c.knots_s)
    coef = _closed_coefficients(p, h) if c.closed else _open_coefficients(p, h)
    curve = FreeformCurve(p, c.knots_s, coef, c.closed)
    traj = copy.copy(freeform)  # the same timing (knots, cycles, ramps), r's curve
    object.__setattr__(traj, "curve", curve)
    object.__setattr__(traj, "waypoints_m", p)
    return Lift("waypoints", {"kind": "waypoints", "r": r.tolist()}, off, scale, traj)


def samples_lift(t_s: np.ndarray, r_values: Sequence[float]) -> Lift:
    """One r per given sample, through the clamped C2 spline the samples play through."""
    from ..plans.trajectory import SampledTrajectory

    t = np.asarray(t_s, dtype=float)
    r = _values("lift.r", r_values, t.shape[0], "sample")
    off, scale, p = _unit(r)
    return Lift("samples", {"kind": "samples", "r": r.tolist()}, off, scale, SampledTrajectory(t, p))
