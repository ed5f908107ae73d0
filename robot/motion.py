"""Motion in joint space, continuous in time: what is validated, played and run.

A trajectory (:mod:`robot.plans.trajectory`) says where the end point is at each time;
a :class:`JointMotion` says what every joint does at *any* time ``0 <= t <= duration_s``
(no samples are privileged: a player, a device link or a validator evaluates it where it
needs).  A motion whose time does not start at 0 says so with ``start_s`` (a
:class:`WarpedMotion` runs on wall time from its ramp's start).

Validation: :func:`robot.validation.validate_motion` checks any of these over continuous
time (``validate_motion(leg, motion, limits, *, device=None, sample_hz=100)`` ->
:class:`robot.validation.Report`); for a :class:`TrajectoryMotion` and a
:class:`WarpedMotion` of one the bound between its checks is proven, for any other
``JointMotion`` it is estimated (``report.checked["proven"]`` says which).
:class:`TrajectoryMotion` is a trajectory on a leg (analytic inverse kinematics, rates
and accelerations).

A *time law* maps wall time to motion time.  Played at a speed factor ``r`` the joints
move at ``q'(tau) r`` and accelerate at ``q''(tau) r^2 + q'(tau) r'``: a change of rate
(start, pause, stop, a new speed) is a :class:`RateRamp` whose rate follows the quintic
smoothstep ``S(u) = 10 u^3 - 15 u^4 + 6 u^5`` (``|S'| <= 15/8``), so the rate and the
motion time stay C2 and a ramp's extra acceleration is bounded by
``15/8 |r1 - r0| / T * max|q'|`` (:func:`ramp_duration_bound`).

Shapes: ``t_s`` (N,); ``q``, ``qd``, ``qdd`` (N, 3) in rad, rad/s, rad/s^2 with columns
(hip, knee, ankle); ``p_m`` (N, 2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["JointState", "JointMotion", "TrajectoryMotion", "RateRamp", "WarpedMotion",
           "ramp_duration_bound", "JOINT_NAMES", "SMOOTHSTEP_MAX_SLOPE"]

JOINT_NAMES = ("hip", "knee", "ankle")
SMOOTHSTEP_MAX_SLOPE = 15.0 / 8.0  # max of S'(u) = 30 u^2 (1 - u)^2, at u = 1/2


def _ro(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=float)
    a.flags.writeable = False
    return a


@dataclass(frozen=True, eq=False)
class JointState:
    """Joint-space state at the times ``t_s`` (module docstring for shapes).

    ``reachable`` (N,) is False where the end point is out of the leg's reach; ``q``,
    ``qd`` and ``qdd`` are NaN there.
    """

    t_s: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    p_m: np.ndarray
    reachable: np.ndarray

    def __post_init__(self):
        for name in ("t_s", "q", "qd", "qdd", "p_m", "reachable"):
            object.__setattr__(self, name, _ro(getattr(self, name)) if name != "reachable"
                               else np.asarray(getattr(self, name), dtype=bool))
        n = self.t_s.shape[0]
        if any(getattr(self, k).shape != (n, 3) for k in ("q", "qd", "qdd")) \
                or self.p_m.shape != (n, 2) or self.reachable.shape != (n,):
            raise ValueError("JointState: t_s (N,), q/qd/qdd (N, 3), p_m (N, 2), reachable (N,)")

    def __len__(self) -> int:
        return int(self.t_s.shape[0])


@runtime_checkable
class JointMotion(Protocol):
    """What every motion offers: its duration and its state at any times in it."""

    @property
    def duration_s(self) -> float: ...

    def joint_state(self, t_s) -> JointState: ...


class TrajectoryMotion:
    """A trajectory of the end point on one leg, as joint motion from t = 0.

    Times are measured from the trajectory's start (a ``samples`` trajectory's first
    time is its t = 0).  The ankle joint is held at 0 (the leg trajectories plan hip and
    knee only), or follows ``ankle``, an :class:`robot.ankle_profile.AnkleProfile` on the
    same time base (the one :func:`robot.validation.validate_motion` checked with it).
    Angles are the knee-flexed branch, the hip wrapped to the turn about the middle of
    its range (as :func:`robot.leg.inverse_kinematics`).
    """

    def __init__(self, leg, trajectory, ankle=None):
        self.leg = leg
        self.trajectory = trajectory
        self.ankle = ankle
        t0 = getattr(trajectory, "t_s", None)
        self._t0 = float(t0[0]) if t0 is not None else 0.0

    @property
    def duration_s(self) -> float:
        return float(self.trajectory.total_duration_s)

    def joint_state(self, t_s) -> JointState:
        from .plans.trajectory import Samples
        from .validation import _per_sample

        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        p, v, a = self.trajectory.evaluate(t + self._t0)
        rows, reach = _per_sample(self.leg, self.leg.device, Samples(t, p, v, a))
        n = t.shape[0]
        z = np.zeros(n)
        qa = qda = qdda = z
        if self.ankle is not None:
            qa, qda, qdda = self.ankle.state(
                t, start_s=0.0, duration_s=self.duration_s, hip_rad=rows["hip"],
                knee_rad=rows["knee"], hip_rate=rows["hd"], knee_rate=rows["kd"],
                hip_acc=rows["hdd"], knee_acc=rows["kdd"])
        q = np.stack([rows["hip"], rows["knee"], qa], axis=-1)
        qd = np.stack([rows["hd"], rows["kd"], qda], axis=-1)
        qdd = np.stack([rows["hdd"], rows["kdd"], qdda], axis=-1)
        return JointState(t, q, qd, qdd, p, reach)


def _s(u):
    return u**3 * (10.0 + u * (-15.0 + 6.0 * u))


def _s_d(u):
    return 30.0 * u**2 * (1.0 - u) ** 2


def _s_int(u):  # integral of S from 0 to u
    return u**4 * (2.5 + u * (-3.0 + u))


@dataclass(frozen=True)
class RateRamp:
    """The motion time ``tau`` against wall time ``t`` while the rate goes ``rate0 ->
    rate1`` over ``duration_s`` from wall time ``t0_s`` (motion time ``tau0_s``), then
    stays at ``rate1``.  ``duration_s = 0`` is a constant rate (``rate0 == rate1``).
    """

    t0_s: float
    tau0_s: float
    rate0: float
    rate1: float
    duration_s: float

    def __post_init__(self):
        vals = (self.t0_s, self.tau0_s, self.rate0, self.rate1, self.duration_s)
        if not all(math.isfinite(v) for v in vals) or self.rate0 < 0 or self.rate1 < 0 \
                or self.duration_s < 0:
            raise ValueError(f"RateRamp: finite values, rates and duration >= 0, got {vals}")
        if self.duration_s == 0.0 and self.rate0 != self.rate1:
            raise ValueError("RateRamp: a change of rate needs a ramp duration > 0")

    @property
    def end_s(self) -> float:
        return self.t0_s + self.duration_s

    @property
    def tau_end_s(self) -> float:
        """Motion time at the end of the ramp."""
        return self.tau0_s + 0.5 * (self.rate0 + self.rate1) * self.duration_s

    def at(self, t_s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(tau, rate, rate_dot)`` at wall times ``t_s >= t0_s`` (earlier: held at t0)."""
        t = np.maximum(np.asarray(t_s, dtype=float), self.t0_s)
        dt = t - self.t0_s
        T, r0, dr = self.duration_s, self.rate0, self.rate1 - self.rate0
        if T == 0.0:
            return self.tau0_s + r0 * dt, np.full_like(dt, r0), np.zeros_like(dt)
        u = np.clip(dt / T, 0.0, 1.0)
        during = dt < T
        tau = np.where(during, self.tau0_s + r0 * dt + dr * T * _s_int(u),
                       self.tau_end_s + self.rate1 * (dt - T))
        rate = np.where(during, r0 + dr * _s(u), self.rate1)
        rate_dot = np.where(during, dr * _s_d(u) / T, 0.0)
        return tau, rate, rate_dot


class WarpedMotion:
    """``motion`` played through a :class:`RateRamp` (wall time from ``ramp.t0_s``).

    ``joint_state(t)`` takes wall times; the state is the motion's at ``tau(t)`` (clamped
    to the motion), with ``qd = q' r`` and ``qdd = q'' r^2 + q' r'``.
    """

    def __init__(self, motion: JointMotion, ramp: RateRamp):
        self.motion = motion
        self.ramp = ramp

    @property
    def start_s(self) -> float:
        """Wall time of the ramp's start: the motion covers ``[start_s, start_s +
        duration_s]``."""
        return float(self.ramp.t0_s)

    @property
    def duration_s(self) -> float:
        """Wall time from the ramp's start until the motion ends: its end reached
        (motion time ``motion.duration_s``), or the rate down to 0 (a stop ramp)."""
        D, rp = float(self.motion.duration_s), self.ramp
        if rp.tau0_s >= D:
            return 0.0
        if rp.tau_end_s >= D or rp.rate1 == 0.0:
            if rp.tau_end_s < D:  # stops inside the motion
                return float(rp.duration_s)
            lo, hi = 0.0, float(rp.duration_s)  # the end is reached during the ramp
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                if float(rp.at(rp.t0_s + mid)[0]) >= D:
                    hi = mid
                else:
                    lo = mid
            return hi
        return float(rp.duration_s + (D - rp.tau_end_s) / rp.rate1)

    def joint_state(self, t_s) -> JointState:
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        tau, rate, rate_dot = self.ramp.at(t)
        tau = np.clip(tau, 0.0, self.motion.duration_s)
        js = self.motion.joint_state(tau)
        r = rate[:, None]
        qd = js.qd * r
        qdd = js.qdd * r * r + js.qd * rate_dot[:, None]
        return JointState(t, js.q, qd, qdd, js.p_m, js.reachable)


def ramp_duration_bound(peak_qd_rad_s: np.ndarray, peak_qdd_rad_s2: np.ndarray,
                        rate0: float, rate1: float, max_accel_rad_s2: np.ndarray) -> float:
    """The shortest ramp ``rate0 -> rate1`` that provably keeps every joint's
    acceleration within ``max_accel_rad_s2`` (per joint arrays, (3,)).

    During the ramp ``|qdd| <= r_max^2 max|q''| + 15/8 |r1 - r0| / T max|q'|``, with the
    peaks ``peak_qd``/``peak_qdd`` of ``|q'|``/``|q''|`` over the motion time the ramp
    covers.  Returns ``inf`` when ``r_max^2 max|q''|`` alone reaches the limit (no ramp
    is provably safe with these peaks), 0 when the rate does not change.
    """
    dr = abs(float(rate1) - float(rate0))
    if dr == 0.0:
        return 0.0
    rmax = max(float(rate0), float(rate1))
    q1 = np.asarray(peak_qd_rad_s, dtype=float)
    q2 = np.asarray(peak_qdd_rad_s2, dtype=float)
    amax = np.asarray(max_accel_rad_s2, dtype=float)
    room = amax - rmax * rmax * q2
    need = SMOOTHSTEP_MAX_SLOPE * dr * q1
    if np.any((room <= 0.0) & (need > 0.0)):
        return math.inf
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(need > 0.0, need / room, 0.0)
    return float(np.max(t))
