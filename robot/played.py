"""Motion as it is played: a :class:`robot.motion.JointMotion` through a time law.

A player (or a device link) does not play a motion at its own time: it plays it through
a *time law* ``tau(t)`` from wall time to motion time, made of
:class:`robot.motion.RateRamp` pieces (start from rest, a new speed, pause, stop, a move
along the path to another time).  Played, the joints move at ``q'(tau) tau'`` and
accelerate at ``q''(tau) tau'^2 + q'(tau) tau''``; the end point likewise at ``v tau'``
and ``a tau'^2 + v tau''``.

* :class:`LawPiece` is one ramp, forwards or backwards along the motion
  (``tau = base_s + sign * sigma(t)``, ``sigma`` the ramp's own progress, rates >= 0).
* :class:`TimeLaw` is the pieces in wall-time order; each holds from its start to the
  next one's start.  It is C1 in ``tau`` wherever a piece starts at the rate its
  predecessor has there (what the player guarantees), so the played joint speeds are
  continuous and the accelerations bounded.
* :class:`PlayedMotion` is a motion through a law: its state at wall times (the joint
  state, and for trajectory motions the end point's ``p, v, a``).  ``period_s`` plays a
  motion that returns to its start at rest over and over (``tau`` modulo the period);
  ``end_s`` holds the motion at rest once ``tau`` reaches it.
* :func:`check_played_motion` (leg) and :func:`check_played_ankle` (ankle trainer) are
  THE checks of a played stretch: dense samples (at least ``MIN_CHECK_HZ`` and
  ``MIN_POINTS_PER_RAMP`` per ramp) through the existing validators.  A continuous-time
  validator can replace their inside without changing their callers.
* :func:`stretch_peaks`, :func:`returns_to_start`, :func:`at_rest` and
  :func:`ramp_for` are what a player needs to choose ramps: the peaks of ``|q'|`` and
  ``|q''|`` over the motion time a ramp covers, whether a motion may loop, and the
  ramp duration of :func:`robot.motion.ramp_duration_bound` over those peaks.

Shapes as :mod:`robot.motion`: ``t_s`` (N,), ``q`` (N, 3) and so on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .motion import JointMotion, JointState, RateRamp, ramp_duration_bound

__all__ = ["LawPiece", "TimeLaw", "PlayedMotion", "check_played_motion", "check_played_flexion",
           "check_played_ankle",
           "stretch_peaks", "returns_to_start", "at_rest", "ramp_for", "traverse_rate",
           "LOOP_TOL_Q_RAD", "LOOP_TOL_QD_RAD_S", "LOOP_TOL_QDD_RAD_S2", "MIN_CHECK_HZ",
           "MIN_POINTS_PER_RAMP", "PEAK_MARGIN"]

#: A motion may loop when its state at the end equals its state at the start within these
#: (and it is at rest at both): 1e-6 rad is 0.4 um at the end of a 0.4 m shank.
LOOP_TOL_Q_RAD = 1e-6
LOOP_TOL_QD_RAD_S = 1e-6
LOOP_TOL_QDD_RAD_S2 = 1e-5
#: Density of the checks of a played stretch.
MIN_CHECK_HZ = 1000.0
MIN_POINTS_PER_RAMP = 200
#: Sampled peaks of |q'| and |q''| are raised by this factor before a ramp is chosen
#: (the check of the played stretch has the last word).
PEAK_MARGIN = 1.002
_PEAK_HZ = 2000.0       # samples per second of motion time for the peaks
_PEAK_MAX_POINTS = 400_000
_CHECK_CHUNK = 100_000


@dataclass(frozen=True)
class LawPiece:
    """One ramp of a time law: ``tau = base_s + sign * sigma``, ``(sigma, rate,
    rate_dot) = ramp.at(t)``.  Forwards: ``sign = +1``, ``base_s = 0`` (the ramp's
    ``tau0_s`` is the motion time); backwards: ``sign = -1``, ``base_s`` the motion time
    at the start, ``ramp.tau0_s = 0``."""

    ramp: RateRamp
    sign: int = 1
    base_s: float = 0.0

    def __post_init__(self):
        if self.sign not in (1, -1):
            raise ValueError(f"LawPiece: sign must be +1 or -1, got {self.sign!r}")

    @property
    def t0_s(self) -> float:
        return self.ramp.t0_s

    @property
    def end_s(self) -> float:
        """Wall time at which the piece's ramp is over (it goes on at ``rate1`` after)."""
        return self.ramp.end_s

    def at(self, t_s):
        """``(tau, tau_dot, tau_ddot)`` at wall times ``t_s`` (arrays)."""
        sigma, rate, rate_dot = self.ramp.at(t_s)
        return self.base_s + self.sign * sigma, self.sign * rate, self.sign * rate_dot

    def tau_at(self, t_s: float) -> float:
        return float(self.at(np.array([t_s]))[0][0])

    @staticmethod
    def starting(t0_s: float, tau_s: float, rate0: float, rate1: float, duration_s: float,
                 sign: int = 1) -> LawPiece:
        """The piece that starts at wall time ``t0_s`` from motion time ``tau_s``."""
        if sign > 0:
            return LawPiece(RateRamp(t0_s, tau_s, rate0, rate1, duration_s), 1, 0.0)
        return LawPiece(RateRamp(t0_s, 0.0, rate0, rate1, duration_s), -1, tau_s)


@dataclass(frozen=True)
class TimeLaw:
    """Pieces in wall-time order (strictly increasing starts); before the first piece's
    start the law holds the first piece's start."""

    pieces: tuple[LawPiece, ...]

    def __post_init__(self):
        if not self.pieces:
            raise ValueError("TimeLaw: at least one piece")
        starts = [p.t0_s for p in self.pieces]
        if any(b <= a for a, b in zip(starts, starts[1:], strict=False)):
            raise ValueError(f"TimeLaw: piece starts must increase, got {starts}")

    @staticmethod
    def steady(t0_s: float, tau_s: float, rate: float) -> TimeLaw:
        return TimeLaw((LawPiece.starting(t0_s, tau_s, rate, rate, 0.0),))

    def then(self, piece: LawPiece) -> TimeLaw:
        """This law until ``piece`` starts, then ``piece`` (later pieces are dropped)."""
        kept = tuple(p for p in self.pieces if p.t0_s < piece.t0_s)
        return TimeLaw(kept + (piece,))

    def since(self, t_s: float) -> TimeLaw:
        """The same law from ``t_s`` on: the piece in force then and the later ones."""
        starts = [p.t0_s for p in self.pieces]
        i = max(int(np.searchsorted(starts, t_s, side="right")) - 1, 0)
        return TimeLaw(self.pieces[i:])

    def piece_at(self, t_s: float) -> LawPiece:
        starts = [p.t0_s for p in self.pieces]
        i = max(int(np.searchsorted(starts, t_s, side="right")) - 1, 0)
        return self.pieces[i]

    def at(self, t_s):
        """``(tau, tau_dot, tau_ddot)`` at wall times ``t_s`` (vectorised)."""
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        if len(self.pieces) == 1:
            return self.pieces[0].at(t)
        starts = np.array([p.t0_s for p in self.pieces])
        idx = np.maximum(np.searchsorted(starts, t, side="right") - 1, 0)
        tau, rate, rate_dot = (np.empty_like(t) for _ in range(3))
        for i, p in enumerate(self.pieces):
            m = idx == i
            if m.any():
                tau[m], rate[m], rate_dot[m] = p.at(t[m])
        return tau, rate, rate_dot

    def state_at(self, t_s: float) -> tuple[float, float, float]:
        tau, r, rd = self.at(np.array([float(t_s)]))
        return float(tau[0]), float(r[0]), float(rd[0])

    @property
    def settles_s(self) -> float:
        """Wall time after which the law is steady (the last ramp is over)."""
        return self.pieces[-1].end_s

    @property
    def final_rate(self) -> float:
        """``|tau_dot|`` once the law is steady."""
        return self.pieces[-1].ramp.rate1

    def ramps_between(self, t0_s: float, t1_s: float) -> int:
        """How many pieces with a change of rate overlap ``[t0_s, t1_s]``."""
        n = 0
        nxt = [p.t0_s for p in self.pieces[1:]] + [math.inf]
        for p, stop in zip(self.pieces, nxt, strict=True):
            if p.ramp.duration_s > 0 and p.t0_s < t1_s and min(p.end_s, stop) > t0_s:
                n += 1
        return n


class PlayedMotion:
    """``motion`` played through ``law``: a JointMotion of wall time.

    Args:
        motion: what is played (``duration_s``, ``joint_state(tau)``); a
            :class:`robot.motion.TrajectoryMotion` also gives the end point's ``p, v, a``
            (:meth:`cartesian`).
        law: the time law.
        period_s: the motion repeats with this period (``tau`` is taken modulo it); only
            for a motion that returns to its start at rest (:func:`returns_to_start`).
        end_s: motion time (unwrapped, from 0) at which the motion stops and is held at
            rest; default ``motion.duration_s`` (``inf`` with a period: no end).
    """

    def __init__(self, motion: JointMotion, law: TimeLaw, *, period_s: float | None = None,
                 end_s: float | None = None):
        self.motion = motion
        self.law = law
        self.period_s = None if period_s is None else float(period_s)
        d = float(motion.duration_s)
        if end_s is None:
            end_s = math.inf if period_s is not None else d
        self.end_s = float(end_s)
        if self.period_s is None and self.end_s > d:
            self.end_s = d

    @property
    def duration_s(self) -> float:
        return self.law.settles_s - self.law.pieces[0].t0_s

    def motion_time(self, t_s):
        """``(tau, tau_dot, tau_ddot, tau_in_motion)``: the unwrapped motion time clamped
        to ``0..end_s`` (held there: rates 0), and where in ``0..duration_s`` that is."""
        tau, rate, rate_dot = self.law.at(t_s)
        held = (tau > self.end_s) | (tau < 0.0)
        if held.any():
            tau = np.clip(tau, 0.0, self.end_s)
            rate = np.where(held, 0.0, rate)
            rate_dot = np.where(held, 0.0, rate_dot)
        inner = tau if self.period_s is None else np.mod(tau, self.period_s)
        return tau, rate, rate_dot, np.clip(inner, 0.0, float(self.motion.duration_s))

    def joint_state(self, t_s) -> JointState:
        return self.evaluate(t_s)[0]

    def evaluate(self, t_s) -> tuple[JointState, np.ndarray, np.ndarray]:
        """``(played joint state, unwrapped motion time, tau')`` at wall times ``t_s``."""
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        tau, rate, rate_dot, inner = self.motion_time(t)
        js = self.motion.joint_state(inner)
        r = rate[:, None]
        qd = js.qd * r
        qdd = js.qdd * r * r + js.qd * rate_dot[:, None]
        return JointState(t, js.q, qd, qdd, js.p_m, js.reachable), tau, rate

    def window(self, t0_s: float, t1_s: float) -> _Window:
        """The stretch ``t0_s..t1_s`` as a JointMotion of its own (``start_s = t0_s``,
        ``duration_s = t1_s - t0_s``, wall times): what a continuous-time validator of
        JointMotions takes."""
        return _Window(self, float(t0_s), float(t1_s) - float(t0_s))

    def cartesian(self, t_s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """End point ``p, v, a`` (N, 2) as played: ``p(tau), v tau', a tau'^2 + v tau''``
        (a :class:`robot.motion.TrajectoryMotion` only)."""
        traj = getattr(self.motion, "trajectory", None)
        if traj is None:
            raise TypeError("cartesian() needs a motion with a trajectory (TrajectoryMotion)")
        t = np.atleast_1d(np.asarray(t_s, dtype=float))
        _, rate, rate_dot, inner = self.motion_time(t)
        p, v, a = traj.evaluate(inner + getattr(self.motion, "_t0", 0.0))
        r = rate[:, None]
        return p, v * r, a * r * r + v * rate_dot[:, None]


@dataclass(frozen=True)
class _Window:
    played: PlayedMotion
    start_s: float
    duration_s: float

    def joint_state(self, t_s) -> JointState:
        return self.played.joint_state(t_s)

    def cartesian(self, t_s):
        return self.played.cartesian(t_s)


# -- checks of a played stretch -----------------------------------------------------------

def _check_times(played: PlayedMotion, t0_s: float, t1_s: float) -> np.ndarray:
    if not (math.isfinite(t0_s) and math.isfinite(t1_s) and t1_s > t0_s):
        raise ValueError(f"check a stretch t0 < t1, both finite; got {t0_s}, {t1_s}")
    n = max(math.ceil((t1_s - t0_s) * MIN_CHECK_HZ) + 1,
            MIN_POINTS_PER_RAMP * max(played.law.ramps_between(t0_s, t1_s), 1) + 1)
    return np.linspace(t0_s, t1_s, n)


def check_played_motion(leg, motion: PlayedMotion, limits, t0_s: float, t1_s: float, *,
                        first_failure: bool = False):
    """Validate the played stretch ``t0_s..t1_s`` (wall time) of a leg motion against
    ``limits`` (:func:`robot.validation.make_limits`) over continuous time:
    :func:`robot.validation.validate_motion` of :meth:`PlayedMotion.window`, proven for a
    :class:`robot.motion.TrajectoryMotion` played through rate ramps, loops and holds
    (``checked["proven"]``), else checked on its dense grid.

    Returns the :class:`robot.validation.Report` (with ``first_failure``, checking
    stops at the first limit that fails).
    """
    from .validation import validate_motion

    if not (math.isfinite(t0_s) and math.isfinite(t1_s) and t1_s > t0_s):
        raise ValueError(f"check a stretch t0 < t1, both finite; got {t0_s}, {t1_s}")
    return validate_motion(leg, motion.window(t0_s, t1_s), limits, first_failure=first_failure)


#: peaks of the quintic rate ramp's ``|s'|`` and ``|s''|`` (:func:`robot.motion._s`:
#: ``s' = 30 u^2 (1 - u)^2`` peaks at u = 1/2, ``|s''|`` at u = (3 -/+ sqrt 3) / 6)
_S_D_MAX = 15.0 / 8.0
_S_DD_MAX = 10.0 / math.sqrt(3.0)


def _law_bounds(law: TimeLaw, t0_s: float, t1_s: float) -> tuple[float, float, float]:
    """Upper bounds of ``|tau'|``, ``|tau''|`` and the third derivative of ``tau`` over
    wall times ``t0_s..t1_s`` (every piece that holds there)."""
    r = rd = rdd = 0.0
    starts = [p.t0_s for p in law.pieces] + [math.inf]
    for p, nxt in zip(law.pieces, starts[1:], strict=True):
        if nxt <= t0_s or p.t0_s > t1_s:
            continue
        rp = p.ramp
        r = max(r, rp.rate0, rp.rate1)
        if rp.duration_s > 0.0:
            dr = abs(rp.rate1 - rp.rate0)
            rd = max(rd, _S_D_MAX * dr / rp.duration_s)
            rdd = max(rdd, _S_DD_MAX * dr / rp.duration_s ** 2)
    return r, rd, rdd


def check_played_flexion(motion: PlayedMotion, limits, t0_s: float, t1_s: float) -> str | None:
    """The ankle of a leg motion with a flexion profile (a function of motion time, which
    :func:`check_played_motion` does not see) over the played stretch ``t0_s..t1_s``:
    its speed ``A'(tau) tau'`` and acceleration ``A''(tau) tau'^2 + A'(tau) tau''``
    against the ankle's limits, at every instant.

    At the check points of :func:`check_played_motion` the values are exact; between two
    of them a quantity can exceed the larger of its two values by at most the bound of
    its derivative times the cell (``h``, not ``h / 2``: a cell may hold one jump of the
    acceleration, where the profile starts or ends or the motion is held at its end).
    The bounds: ``|speed'| <= A w^2 r^2 + A w r'`` and ``|accel'| <= A w^3 r^3 +
    3 A w^2 r r' + A w r''`` with the profile's ``(A w, A w^2, A w^3)``
    (:meth:`robot.ankle_profile.AnkleProfile.flexion_bounds`) and the law's peaks of
    ``r = |tau'|``, ``r'``, ``r''`` (:func:`_law_bounds`).  The ankle's range needs no
    check: a played pose is a pose of the validated motion.

    Returns None when both hold, else what fails, in words."""
    ankle = getattr(motion.motion, "ankle", None)
    if ankle is None or getattr(ankle, "mode", None) != "flexion":
        return None
    if not (math.isfinite(t0_s) and math.isfinite(t1_s) and t1_s > t0_s):
        raise ValueError(f"check a stretch t0 < t1, both finite; got {t0_s}, {t1_s}")
    d1, d2, d3 = ankle.flexion_bounds(float(motion.motion.duration_s))
    r, rd, rdd = _law_bounds(motion.law, t0_s, t1_s)
    speed_d = d2 * r * r + d1 * rd
    accel_d = d3 * r ** 3 + 3.0 * d2 * r * rd + d1 * rdd
    v_lim = float(limits.max_speed_rad_s["ankle"]) * (1.0 + 1e-9)
    a_lim = float(limits.max_accel_rad_s2["ankle"]) * (1.0 + 1e-9)
    t = _check_times(motion, t0_s, t1_s)
    for c in range(0, t.shape[0] - 1, _CHECK_CHUNK):
        tc = t[c:c + _CHECK_CHUNK + 1]  # one point shared with the next chunk
        js = motion.joint_state(tc)
        h = np.diff(tc)
        for what, x, d, lim, unit in (("speed", js.qd[:, 2], speed_d, v_lim, "deg/s"),
                                      ("acceleration", js.qdd[:, 2], accel_d, a_lim, "deg/s^2")):
            ax = np.abs(x)
            up = np.maximum(ax[:-1], ax[1:]) + d * h
            bad = np.flatnonzero(~(up <= lim))
            if bad.size:
                i = int(bad[np.argmax(up[bad])])
                return (f"ankle_{what}: the ankle's {what} may reach {math.degrees(up[i]):.1f} "
                        f"{unit} (limit {math.degrees(lim):.1f}) at t = {tc[i]:.2f} s of the "
                        "played stretch")
    return None


def check_played_ankle(design, motion: PlayedMotion, t0_s: float, t1_s: float, **checks):
    """Validate the played stretch of a foot-plate motion (columns theta, psi of ``q``)
    with :func:`robot.ankle.validation.validate_path` (ROM, inverse kinematics, k, plate
    speed and acceleration; ``checks`` are its keyword arguments), at the densities of
    :func:`check_played_motion`.  Returns the first failing chunk's report, else the last.
    """
    from .ankle.exercises import AnklePath
    from .ankle.validation import validate_path

    t = _check_times(motion, t0_s, t1_s)
    rep = None
    for a in range(0, t.shape[0], _CHECK_CHUNK):
        tc = t[max(a - 1, 0):a + _CHECK_CHUNK]
        if tc.shape[0] < 2:
            break
        js = motion.joint_state(tc)
        path = AnklePath(tc - t0_s, js.q[:, 0], js.q[:, 1], "played", {}, js.qd[:, :2],
                         js.qdd[:, :2])
        rep = validate_path(design, path, **checks)
        if not rep.valid:
            return rep
    return rep


# -- what a player needs to choose ramps ------------------------------------------------------

def stretch_peaks(motion: JointMotion, tau_a: float, tau_b: float, *, period_s: float | None = None,
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Peaks of ``|q'|`` and ``|q''|`` per joint (3,) over motion times ``tau_a..tau_b``
    (either order; wrapped modulo ``period_s`` when given, else clamped to the motion),
    sampled at 2 kHz of motion time (at least 401 points) and raised by
    :data:`PEAK_MARGIN`.  ``inf`` where a sample is unreachable."""
    lo, hi = sorted((float(tau_a), float(tau_b)))
    d = float(motion.duration_s)
    if period_s is None:
        lo, hi = max(lo, 0.0), min(hi, d)
        hi = max(hi, lo)
    n = int(min(max(math.ceil((hi - lo) * _PEAK_HZ) + 1, 401), _PEAK_MAX_POINTS))
    tau = np.linspace(lo, hi, n)
    if period_s is not None:
        tau = np.mod(tau, period_s)
    js = motion.joint_state(tau)
    qd, qdd = np.abs(js.qd), np.abs(js.qdd)
    bad = ~js.reachable | ~np.all(np.isfinite(qd), axis=1) | ~np.all(np.isfinite(qdd), axis=1)
    if bad.any():
        inf = np.full(qd.shape[1], math.inf)
        return inf, inf
    return qd.max(axis=0) * PEAK_MARGIN, qdd.max(axis=0) * PEAK_MARGIN


def at_rest(motion: JointMotion, tau_s: float) -> bool:
    """Whether the motion is at rest at ``tau_s`` (speeds within ``LOOP_TOL_QD_RAD_S``)."""
    js = motion.joint_state(np.array([float(tau_s)]))
    return bool(js.reachable.all() and np.all(np.abs(js.qd) <= LOOP_TOL_QD_RAD_S))


def returns_to_start(motion: JointMotion) -> str | None:
    """None when the motion may loop: its state at ``duration_s`` equals its state at 0
    and both are at rest with zero acceleration, within :data:`LOOP_TOL_Q_RAD`,
    :data:`LOOP_TOL_QD_RAD_S` and :data:`LOOP_TOL_QDD_RAD_S2`; else why not (a sentence)."""
    d = float(motion.duration_s)
    js = motion.joint_state(np.array([0.0, d]))
    if not js.reachable.all():
        return "its start or end is out of reach"
    dq = float(np.max(np.abs(js.q[1] - js.q[0])))
    if dq > LOOP_TOL_Q_RAD:
        return (f"it ends {math.degrees(dq):.3g} deg from where it starts (at most "
                f"{math.degrees(LOOP_TOL_Q_RAD):.1g} deg for a loop)")
    v = float(np.max(np.abs(js.qd)))
    if v > LOOP_TOL_QD_RAD_S:
        return (f"it does not start and end at rest ({math.degrees(v):.3g} deg/s at an end; "
                f"at most {math.degrees(LOOP_TOL_QD_RAD_S):.1g} deg/s for a loop)")
    a = float(np.max(np.abs(js.qdd)))
    if a > LOOP_TOL_QDD_RAD_S2:
        return (f"its acceleration at an end is {math.degrees(a):.3g} deg/s^2 (at most "
                f"{math.degrees(LOOP_TOL_QDD_RAD_S2):.1g} deg/s^2 for a loop)")
    return None


def ramp_for(motion: JointMotion, tau_s: float, sign: int, rate0: float, rate1: float,
             max_accel_rad_s2, *, period_s: float | None = None, end_s: float | None = None,
             min_s: float = 0.0) -> float:
    """The duration of a ramp ``rate0 -> rate1`` from motion time ``tau_s`` (going
    ``sign``) that :func:`robot.motion.ramp_duration_bound` proves within
    ``max_accel_rad_s2`` (3,) over the peaks of the stretch it covers (found by
    iterating: the stretch of a guess, its peaks, the bound, until the stretch covers
    the ramp).  ``inf`` when no ramp is provably safe from there; at least ``min_s``."""
    amax = np.asarray(max_accel_rad_s2, dtype=float)
    if rate0 == rate1:
        return 0.0
    guess = max(min_s, 0.25)
    rmax = max(rate0, rate1)
    for _ in range(24):
        far = tau_s + sign * rmax * guess
        if end_s is not None and sign > 0:
            far = min(far, end_s)
        q1, q2 = stretch_peaks(motion, tau_s, far, period_s=period_s)
        if not (np.all(np.isfinite(q1)) and np.all(np.isfinite(q2))):
            return math.inf
        T = ramp_duration_bound(q1, q2, rate0, rate1, amax)
        if not math.isfinite(T):
            return math.inf
        T = max(T, min_s)
        if T <= guess:
            return T
        guess = T * 1.25
    return math.inf


def traverse_rate(motion: JointMotion, tau_a: float, tau_b: float, max_accel_rad_s2,
                  rate_cap: float, *, period_s: float | None = None) -> float:
    """The top rate ``r`` of a rest-to-rest move along the motion from ``tau_a`` to
    ``tau_b`` made of two ramps ``0 -> r -> 0`` of ``T = |tau_b - tau_a| / r`` each,
    provably within ``max_accel_rad_s2`` (3,) by :func:`robot.motion.ramp_duration_bound`:
    ``r^2 <= D amax / (D max|q''| + 15/8 max|q'|)`` per joint, and at most ``rate_cap``."""
    from .motion import SMOOTHSTEP_MAX_SLOPE

    dist = abs(float(tau_b) - float(tau_a))
    q1, q2 = stretch_peaks(motion, tau_a, tau_b, period_s=period_s)
    amax = np.asarray(max_accel_rad_s2, dtype=float)
    if not (np.all(np.isfinite(q1)) and np.all(np.isfinite(q2))) or dist == 0.0:
        return 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        r2 = np.where(dist * q2 + SMOOTHSTEP_MAX_SLOPE * q1 > 0.0,
                      dist * amax / (dist * q2 + SMOOTHSTEP_MAX_SLOPE * q1), math.inf)
    return float(min(math.sqrt(float(np.min(r2))), rate_cap))
