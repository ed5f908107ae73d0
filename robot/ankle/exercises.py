"""Ankle-trainer exercises on the 2R1T parallel mechanism of seed 003.

An exercise is a path of the foot plate in (theta, psi), plantar/dorsiflexion and
inversion/eversion, at a fixed lift ``r`` (the translation along the bracket's P joint,
in units of a1 as in :mod:`robot.ankle`), or with a lift profile (:mod:`.lift`); the
patient's range of motion is an :class:`AnkleROM`.  :mod:`.validation` checks an
exercise sample by sample and over its continuous motion.

Paths are built by :func:`ellipse_path`, :func:`line_path`, :func:`freeform_path` or
given as samples (:func:`samples_path`).  The timing re-uses the sagittal trajectories
of :mod:`robot.plans.trajectory` on a unit figure scaled into (theta, psi): the ellipse
has the circle's phase ramps (zero velocity and acceleration at both ends), the line the
minimum-jerk out-and-back, the free curve the 4-3-...-3-4 (open) or periodic cubic
(closed) smoothing of seed 001.

Inside, angles are radians; the REST layer gives and receives degrees.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import bounds as _bounds
from .._arrays import frozen_copy
from .._checks import in_span
from ..errors import InputError, format_value

__all__ = [
    "AnklePath",
    "AnkleROM",
    "DEFAULT_ROM",
    "DEFAULT_SAMPLE_HZ",
    "MAX_ANGLE_DEG",
    "MAX_SAMPLES",
    "ellipse_path",
    "freeform_path",
    "line_path",
    "samples_path",
]

#: Most samples a path may have (robot.bounds.ANKLE_MAX_SAMPLES).
MAX_SAMPLES = _bounds.ANKLE_MAX_SAMPLES
#: Angles beyond this (deg) are refused outright: no ankle and no mechanism goes there.
MAX_ANGLE_DEG = 90.0
DEFAULT_SAMPLE_HZ = 50.0


# --------------------------------------------------------------------------------------
# range of motion
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class AnkleROM:
    """A patient's ankle range of motion on the trainer, degrees (as entered).

    Raises:
        InputError: named by the field (``psi_min_deg``, ...) for a non-finite value, one
            beyond +/-90 deg, or a minimum not below its maximum (then ``params`` holds
            ``max_field`` and ``max``, the maximum it must be below).
    """

    psi_min_deg: float = -20.0
    psi_max_deg: float = 20.0
    theta_min_deg: float = -40.0
    theta_max_deg: float = 40.0

    def __post_init__(self) -> None:
        for name in ("psi_min_deg", "psi_max_deg", "theta_min_deg", "theta_max_deg"):
            object.__setattr__(self, name, in_span(name, getattr(self, name),
                                                lo=-MAX_ANGLE_DEG, hi=MAX_ANGLE_DEG, unit="deg"))
        for axis in ("psi", "theta"):
            lo, hi = getattr(self, f"{axis}_min_deg"), getattr(self, f"{axis}_max_deg")
            if not lo < hi:
                raise InputError(f"{axis}_min_deg", lo, f"< {axis}_max_deg = {hi:g} deg",
                                 f"{axis}_min_deg = {lo:g} deg must be below "
                                 f"{axis}_max_deg = {hi:g} deg",
                                 params={"max_field": f"{axis}_max_deg", "max": hi})

    def to_dict(self) -> dict[str, float]:
        return {"psi_min_deg": self.psi_min_deg, "psi_max_deg": self.psi_max_deg,
                "theta_min_deg": self.theta_min_deg, "theta_max_deg": self.theta_max_deg}


DEFAULT_ROM = AnkleROM()


# --------------------------------------------------------------------------------------
# paths
# --------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class AnklePath:
    """Samples of a foot-plate path: ``t_s``, ``theta_rad``, ``psi_rad`` (N,), read-only.

    ``kind`` and ``spec`` record how it was made (the REST request, degrees).
    """

    t_s: np.ndarray
    theta_rad: np.ndarray
    psi_rad: np.ndarray
    kind: str = "samples"
    spec: dict = field(default_factory=dict, compare=False)
    #: (N, 2) [theta, psi] rates (rad/s) and accelerations (rad/s^2) of the path, exact
    #: where the path comes from a formula; None: by finite differences of the samples
    rate_rad_s: np.ndarray | None = field(default=None, compare=False)
    acc_rad_s2: np.ndarray | None = field(default=None, compare=False)
    #: the continuous motion the samples are taken from: ``(trajectory, A (2, 2), offset
    #: (2,))`` with ``[theta, psi](t) = offset + A p(t)``, ``p`` the 2-D trajectory of
    #: :mod:`robot.plans.trajectory` (radians); None: no motion known (samples only)
    motion: tuple | None = field(default=None, compare=False)
    #: the lift r per sample (units of a1), its rate and acceleration (None: no lift
    #: profile, the validator's fixed ``r``); ``lift`` the continuous profile
    #: (:mod:`robot.ankle.lift`) they are sampled from, None for given samples only
    r_a1: np.ndarray | None = field(default=None, compare=False)
    r_rate: np.ndarray | None = field(default=None, compare=False)
    r_acc: np.ndarray | None = field(default=None, compare=False)
    lift: Any = field(default=None, compare=False)

    def __post_init__(self) -> None:
        t = np.asarray(self.t_s, dtype=float)
        th = np.asarray(self.theta_rad, dtype=float)
        ps = np.asarray(self.psi_rad, dtype=float)
        n = t.shape[0] if t.ndim == 1 else -1
        if n < 2 or th.shape != (n,) or ps.shape != (n,):
            raise InputError("trajectory", None, f"2..{MAX_SAMPLES} samples of t, theta, psi",
                             "a path needs at least two samples with one theta and one psi each")
        if n > MAX_SAMPLES:
            raise InputError("trajectory", n, f"at most {MAX_SAMPLES} samples",
                             f"the path has {n} samples")
        for name, a in (("t_s", t), ("theta_rad", th), ("psi_rad", ps)):
            bad = ~np.isfinite(a)
            if bad.any():
                i = int(np.flatnonzero(bad)[0])
                raise InputError(f"trajectory.{name}[{i}]", format_value(float(a[i])),
                                 "a finite number", f"trajectory.{name}[{i}] is not finite")
        step = np.diff(t) <= 0
        if step.any():
            i = int(np.flatnonzero(step)[0]) + 1
            raise InputError(f"trajectory.t_s[{i}]", float(t[i]), f"> t_s[{i - 1}] = {t[i - 1]:g} s",
                             "t_s must be strictly increasing")
        object.__setattr__(self, "t_s", frozen_copy(t))
        object.__setattr__(self, "theta_rad", frozen_copy(th))
        object.__setattr__(self, "psi_rad", frozen_copy(ps))
        for name in ("rate_rad_s", "acc_rad_s2"):
            a = getattr(self, name)
            if a is not None:
                a = np.asarray(a, dtype=float)
                if a.shape != (n, 2) or not np.all(np.isfinite(a)):
                    raise ValueError(f"{name} must be finite, shape ({n}, 2)")
                object.__setattr__(self, name, frozen_copy(a))
        for name in ("r_a1", "r_rate", "r_acc"):
            a = getattr(self, name)
            if a is not None:
                a = np.asarray(a, dtype=float)
                if a.shape != (n,) or not np.all(np.isfinite(a)):
                    raise ValueError(f"{name} must be finite, shape ({n},)")
                object.__setattr__(self, name, frozen_copy(a))

    def with_lift(self, lift) -> AnklePath:
        """The same path with the lift profile ``lift`` (:class:`robot.ankle.lift.Lift`),
        sampled at the path's times."""
        r, rd, rdd = lift.evaluate(self.t_s)
        return AnklePath(self.t_s, self.theta_rad, self.psi_rad, self.kind, self.spec,
                         self.rate_rad_s, self.acc_rad_s2, self.motion, r, rd, rdd, lift)

    def lift_rates(self) -> tuple[np.ndarray, np.ndarray]:
        """``(r', r'')`` (units of a1 per s, per s^2): the profile's own, else finite
        differences of ``r_a1``."""
        if self.r_rate is not None and self.r_acc is not None:
            return self.r_rate, self.r_acc
        r, t = np.asarray(self.r_a1), self.t_s
        if len(t) >= 3:
            v = np.gradient(r, t, edge_order=1)
            return v, np.gradient(v, t, edge_order=1)
        v = np.repeat(np.diff(r) / np.diff(t), len(t))
        return v, np.zeros_like(v)

    def __len__(self) -> int:
        return int(self.t_s.shape[0])

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0])

    def rates(self) -> tuple[np.ndarray, np.ndarray]:
        """``(rate (N, 2) rad/s, acceleration (N, 2) rad/s^2)`` of [theta, psi]: the
        path's own (exact) ones, else finite differences of the samples."""
        if self.rate_rad_s is not None and self.acc_rad_s2 is not None:
            return self.rate_rad_s, self.acc_rad_s2
        q = np.stack([self.theta_rad, self.psi_rad], -1)
        t = self.t_s
        if len(t) >= 3:
            v = np.gradient(q, t, axis=0, edge_order=1)
            a = np.gradient(v, t, axis=0, edge_order=1)
        else:
            v = np.repeat(np.diff(q, axis=0) / np.diff(t)[:, None], len(t), axis=0)
            a = np.zeros_like(v)
        return v, a

    def time_scaled(self, speed: float) -> AnklePath:
        """The same path played ``speed`` times faster: times / speed, rates * speed,
        accelerations * speed^2."""
        s = float(speed)
        if not (math.isfinite(s) and s > 0):
            raise ValueError(f"speed must be a positive number, got {speed!r}")
        v, a = self.rates()
        motion = None
        if self.motion is not None:
            from ..plans.trajectory import time_scaled

            traj, A, off = self.motion
            motion = (time_scaled(traj, s), A, off)
        lift = rr = rd = rdd = None
        if self.r_a1 is not None:
            lv, la = self.lift_rates()
            rr, rd, rdd = self.r_a1, lv * s, la * (s * s)
            lift = None if self.lift is None else self.lift.time_scaled(s)
        return AnklePath(self.t_s / s, self.theta_rad, self.psi_rad, self.kind, self.spec,
                         v * s, a * (s * s), motion, rr, rd, rdd, lift)


def _sample_hz(sample_hz: Any) -> float:
    return in_span("sample_hz", sample_hz, lo=1.0, hi=1000.0, unit="Hz")


def _times(duration_s: float, sample_hz: float) -> np.ndarray:
    n = math.ceil(duration_s * sample_hz - 1e-9) + 1
    if n > MAX_SAMPLES:
        top_hz = (MAX_SAMPLES - 1) / duration_s
        if top_hz >= 1.0:
            raise InputError("sample_hz", sample_hz,
                             f"at most {MAX_SAMPLES} samples: sample_hz <= {top_hz:.4g} Hz "
                             f"for this {duration_s:g} s path",
                             f"{duration_s:g} s at {sample_hz:g} Hz would be {n} samples")
        raise InputError("trajectory", round(duration_s, 6),
                         f"a path of at most {MAX_SAMPLES - 1:g} s (at 1 Hz; fewer cycles or "
                         "a shorter period)",
                         f"the path lasts {duration_s:g} s: even at 1 Hz that is more than "
                         f"{MAX_SAMPLES} samples")
    return np.linspace(0.0, duration_s, max(n, 2))


def _pair_deg(fieldname: str, value: Any, *, positive: bool = False) -> tuple[float, float]:
    try:
        a, b = value
    except (TypeError, ValueError):
        raise InputError(fieldname, value, "[theta_deg, psi_deg]",
                         f"{fieldname} must be a pair [theta, psi] in degrees") from None
    lo = 0.0 if positive else -MAX_ANGLE_DEG
    out = (in_span(f"{fieldname}[0]", a, lo=lo, hi=MAX_ANGLE_DEG, unit="deg"),
           in_span(f"{fieldname}[1]", b, lo=lo, hi=MAX_ANGLE_DEG, unit="deg"))
    return out


def _relabel(e: InputError, prefix: str) -> InputError:
    """An error of the sagittal trajectory classes on the unit figure (``period_s``,
    ``duration_s``, ``cycles``, ``ramp_s``, ...: the names the exercise shares with them)
    under ``prefix``.  The figure's points are this module's own (a unit circle or line,
    or waypoints already checked by :func:`freeform_path`), so none of their errors names
    a point."""
    return InputError(f"{prefix}.{e.field}", None if isinstance(e.value, list) else e.value,
                      e.allowed, e.reason)


def ellipse_path(center_deg: Sequence[float], radii_deg: Sequence[float], period_s: float, *,
                 cycles: int = 1, start_angle_deg: float = 0.0, direction: int = 1,
                 ramp_s: float | None = None, sample_hz: float = DEFAULT_SAMPLE_HZ) -> AnklePath:
    """An ellipse about ``center_deg = [theta, psi]`` with semi-axes ``radii_deg``.

    theta = c_theta + a cos(phase), psi = c_psi + b sin(phase); the phase runs as the
    circle of :class:`robot.plans.trajectory.CircleTrajectory` (constant speed
    ``2 pi / period_s`` between quintic ramps of ``ramp_s``, default ``period_s / 2``),
    so the plate starts and stops at rest.  Duration ``cycles * period_s + ramp_s``.
    """
    from ..plans.trajectory import CircleTrajectory

    ct, cp = _pair_deg("trajectory.center_deg", center_deg)
    at, ap = _pair_deg("trajectory.radii_deg", radii_deg, positive=True)
    if at == 0 and ap == 0:
        raise InputError("trajectory.radii_deg", [at, ap], "at least one semi-axis > 0 deg",
                         "an ellipse with both semi-axes 0 is a point")
    hz = _sample_hz(sample_hz)
    try:
        circ = CircleTrajectory((0.0, 0.0), 1.0, period_s, cycles=cycles,
                                start_angle_rad=math.radians(start_angle_deg),
                                direction=direction, ramp_s=ramp_s)
    except InputError as e:
        raise _relabel(e, "trajectory") from None
    t = _times(circ.total_duration_s, hz)
    p, v, a = circ.evaluate(t)
    theta = np.radians(ct + at * p[:, 0])
    psi = np.radians(cp + ap * p[:, 1])
    scale = np.radians([at, ap])
    spec = {"kind": "ellipse", "center_deg": [ct, cp], "radii_deg": [at, ap],
            "period_s": circ.period_s, "cycles": circ.cycles,
            "start_angle_deg": float(start_angle_deg), "direction": "ccw" if direction > 0 else "cw",
            "ramp_s": circ.ramp_s}
    motion = (circ, np.diag(scale), np.radians([ct, cp]))
    return AnklePath(t, theta, psi, "ellipse", spec, v * scale, a * scale, motion)


def line_path(start_deg: Sequence[float], end_deg: Sequence[float], duration_s: float, *,
              cycles: int = 1, sample_hz: float = DEFAULT_SAMPLE_HZ) -> AnklePath:
    """Out and back between two (theta, psi) poses, minimum-jerk each way (the sagittal
    line's profile); ``duration_s`` is one whole out-and-back."""
    from ..plans.trajectory import LineTrajectory

    s = _pair_deg("trajectory.start_deg", start_deg)
    e = _pair_deg("trajectory.end_deg", end_deg)
    if math.hypot(e[0] - s[0], e[1] - s[1]) < 1e-6:
        raise InputError("trajectory.end_deg", list(e), "a pose other than start_deg",
                         "end_deg coincides with start_deg: the line has no length")
    hz = _sample_hz(sample_hz)
    try:
        line = LineTrajectory((0.0, 0.0), (1.0, 0.0), duration_s, cycles=cycles)
    except InputError as err:
        raise _relabel(err, "trajectory") from None
    t = _times(line.total_duration_s, hz)
    p, v, a = line.evaluate(t)
    u = p[:, 0]
    theta = np.radians(s[0] + u * (e[0] - s[0]))
    psi = np.radians(s[1] + u * (e[1] - s[1]))
    span = np.radians([e[0] - s[0], e[1] - s[1]])
    spec = {"kind": "line", "start_deg": list(s), "end_deg": list(e),
            "duration_s": line.duration_s, "cycles": line.cycles}
    motion = (line, np.array([[span[0], 0.0], [span[1], 0.0]]), np.radians(list(s)))
    return AnklePath(t, theta, psi, "line", spec, v[:, :1] * span, a[:, :1] * span, motion)


def freeform_path(waypoints_deg: Sequence[Sequence[float]], duration_s: float, *,
                  closed: bool = False, cycles: int = 1,
                  sample_hz: float = DEFAULT_SAMPLE_HZ) -> AnklePath:
    """A drawn curve through ``[[theta, psi], ...]`` waypoints, smoothed as the sagittal
    free curves are (seed 001: rest-to-rest 4-3-...-3-4 open, periodic C2 closed), with
    times by chord length in (theta, psi) degrees."""
    from ..plans.trajectory import FreeformTrajectory

    try:
        pts = [_pair_deg(f"trajectory.waypoints_deg[{i}]", w) for i, w in enumerate(waypoints_deg)]
    except TypeError:
        raise InputError("trajectory.waypoints_deg", None, "a list of [theta_deg, psi_deg]",
                         "waypoints_deg must be a list of pairs") from None
    if len(pts) < 2:
        raise InputError("trajectory.waypoints_deg", len(pts), "at least 2 waypoints",
                         "a drawn curve needs at least two waypoints")
    for i in range(1, len(pts) + (1 if closed else 0)):
        a, b = pts[i - 1], pts[i % len(pts)]
        if math.hypot(b[0] - a[0], b[1] - a[1]) < 1e-3:
            j = i % len(pts)
            raise InputError(f"trajectory.waypoints_deg[{j}]", list(b),
                             f"at least 0.001 deg from waypoints_deg[{i - 1}]",
                             f"waypoints_deg[{j}] repeats waypoints_deg[{i - 1}]"
                             + (" (a closed curve returns to its first point by itself)"
                                if closed and j == 0 else ": remove the duplicate"))
    hz = _sample_hz(sample_hz)
    if closed and len(pts) < 3:  # the periodic spline's count, checked here in degrees
        shape = f"3..{_bounds.MAX_WAYPOINTS} [x, y] pairs"
        raise InputError("trajectory.waypoints_deg", len(pts), shape,
                         f"waypoints_deg has {len(pts)} points; {shape} are needed")
    w = np.radians(np.array(pts, dtype=float))
    try:
        ff = FreeformTrajectory(w, duration_s, closed=bool(closed), cycles=cycles)
    except InputError as e:
        raise _relabel(e, "trajectory") from None
    t = _times(ff.total_duration_s, hz)
    p, v, a = ff.evaluate(t)
    spec = {"kind": "freeform", "waypoints_deg": [list(q) for q in pts],
            "duration_s": ff.duration_s, "closed": ff.closed, "cycles": ff.cycles}
    return AnklePath(t, p[:, 0], p[:, 1], "freeform", spec, v, a, (ff, np.eye(2), np.zeros(2)))


def samples_path(theta_deg: Sequence[float], psi_deg: Sequence[float],
                 t_s: Sequence[float] | None = None, *,
                 sample_hz: float = DEFAULT_SAMPLE_HZ) -> AnklePath:
    """Given samples (degrees); without ``t_s`` they are ``1 / sample_hz`` apart."""
    th = np.asarray(theta_deg, dtype=float).ravel()
    ps = np.asarray(psi_deg, dtype=float).ravel()
    if th.shape != ps.shape:
        raise InputError("trajectory.psi_deg", int(ps.size),
                         f"as many values as theta_deg ({th.size})",
                         f"psi_deg has {ps.size} values and theta_deg {th.size}")
    if t_s is None:
        t = np.arange(th.size) / _sample_hz(sample_hz)
    else:
        t = np.asarray(t_s, dtype=float).ravel()
        if t.shape != th.shape:
            raise InputError("trajectory.t_s", int(t.size),
                             f"as many values as theta_deg ({th.size})",
                             f"t_s has {t.size} values and theta_deg {th.size}")
    for name, a in (("theta_deg", th), ("psi_deg", ps)):
        bad = ~np.isfinite(a)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise InputError(f"trajectory.{name}[{i}]", format_value(float(a[i])),
                             "a finite number", f"trajectory.{name}[{i}] is not finite")
        big = np.abs(a) > MAX_ANGLE_DEG
        if big.any():
            i = int(np.flatnonzero(big)[0])
            raise InputError(f"trajectory.{name}[{i}]", float(a[i]),
                             f"-{MAX_ANGLE_DEG:g}..{MAX_ANGLE_DEG:g} deg",
                             f"trajectory.{name}[{i}] = {a[i]:g} deg is beyond any ankle")
    spec = {"kind": "samples", "n": int(th.size)}
    path = AnklePath(t, np.radians(th), np.radians(ps), "samples", spec)
    from ..plans.trajectory import SampledTrajectory

    # the played motion: the clamped C2 spline through the samples (as the leg's); the
    # path's checks above are stricter than the spline's (times, count, finite angles
    # within +/-90 deg), so it raises nothing of its own
    spl = SampledTrajectory(path.t_s, np.stack([path.theta_rad, path.psi_rad], -1))
    v = np.asarray(spl.v_m_s)
    a = np.asarray(spl.a_m_s2)
    return AnklePath(path.t_s, path.theta_rad, path.psi_rad, "samples", spec, v, a,
                     (spl, np.eye(2), np.zeros(2)))
