"""Time-optimal timing along a trajectory's path, jerk bounded, validated.

Uniform scaling (:mod:`robot.plans.fastest`) slows the whole path down for its single
worst point.  Here the path is kept and the *speed along it* varies: fast where every
limit has room, slow where one is tight.

1. **The path.**  Each trajectory is cut into rest-to-rest pieces, each a geometric
   path ``p(tau)`` with its own parameter ``tau`` (the trajectory's time at its given
   timing, phase ramps removed): a circle's laps (one piece, constant angular speed in
   ``tau``), a closed curve's laps (one piece), a line's way out and way back (two
   pieces a cycle: the leg stops at each turn), an open curve's passes (one a pass), a
   samples trajectory (one piece).  Repeated cycles of a line or an open curve repeat
   the timing of the first.
2. **toppra** (Pham and Pham, reachability analysis; the maintained ``toppra`` package,
   its seidel LP solver) finds the fastest ``tau_dot(tau)`` on a grid of the path under,
   at every grid point, with ``q' = dq/dtau`` and ``q'' = d^2q/dtau^2`` from the
   inverse kinematics of the path at unit rate:

   * joint speed ``|q'_j| tau_dot <= (1 - h) v_j`` and lead-screw speed
     ``|lever_j q'_j| tau_dot <= (1 - h) V_screw`` (ESCM devices);
   * joint acceleration ``|q'_j tau_ddot + q''_j tau_dot^2| <= (1 - h) a_j``;
   * joint torque (hip, knee, ankle) ``|A_j tau_ddot + B_j tau_dot^2 + G_j| <= (1 - h)
     T_j + h |G_j|``: the torque is affine in ``(tau_ddot, tau_dot^2)``, with ``G`` the
     gravity torque (the model at rest), ``A = M q'`` and ``B = M q'' + C(q, q') q'``
     read off the validator's own inverse dynamics at three states.  The headroom ``h``
     applies to what gravity leaves free, so a pose that holds near the torque limit
     still moves.

   ``h`` is the comfort headroom (default 10 %): the planner aims below every limit, as
   a therapist would, and leaves room for the smoothing of step 3.
3. **Jerk kept bounded.**  toppra's answer is bang-bang: the path acceleration
   ``tau_ddot`` is piecewise constant, so it jumps (infinite jerk).  Its rate
   ``r(t) = tau_dot`` (piecewise linear in time) is therefore averaged over a moving
   window of ``w`` seconds (a box filter, exactly: ``tau_w(t) = (Phi(t + w/2) - Phi(t -
   w/2)) / w`` with ``Phi`` the integral of ``tau(t)``, the leg at rest before and after).
   The averaged law covers the same path in ``w`` more seconds, starts and ends at rest
   with zero acceleration, is C2, and its third derivative is ``(tau_ddot(t + w/2) -
   tau_ddot(t - w/2)) / w``: at most ``2 max|tau_ddot| / w``.  Default ``w``: 2 % of
   toppra's duration, at least 0.04 s and at most 0.08 s.  A wider window lowers the
   jerk but averages the rate across the slow stretches (a sharp bend), raising it
   there: at 0.15 s drawn curves overshoot their acceleration limit by up to 30 %, and
   the back-off of step 4 costs more than the window saves.
4. **Validated, backed off.**  The smooth motion is sampled (100 Hz, at least 64
   samples a piece, denser where needed so that neighbouring samples stay within 0.8 of
   the validator's ``max_step``) and returned as a ``samples`` trajectory: the clamped C2 cubic
   spline through those samples is the motion, and it is what
   :func:`robot.validation.validate_motion` checks over continuous time.  If a check
   fails (the grid and the averaging are approximations), the motion is played slower
   as a whole (``time_scaled``, by the failing check's ratio, at least 1 %) and checked
   again, until it passes.  A path that fails a check no timing changes (the
   workspace, a screw's stroke) is refused at once.  The returned motion's jerk is the
   spline's, piecewise constant: its exact maximum is ``max_jerk_m_s3``.

The answer is thus never shorter than what passes the validator: it *is* a motion that
passed.  :func:`time_optimal` does not compare with uniform scaling; the REST layer does
(one validation of the uniform timing at the same duration).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..bounds import MAX_FASTEST_CHECK_POINTS
from ..errors import InputError
from ..leg import Leg
from ..validation import Limits, Report, _per_sample, make_limits, validate_motion
from .trajectory import (
    CircleTrajectory,
    FreeformTrajectory,
    LineTrajectory,
    SampledTrajectory,
    Samples,
    time_scaled,
)

__all__ = ["TimeOptimalResult", "Piece", "path_pieces", "time_optimal", "smooth_law",
           "DEFAULT_HEADROOM", "MAX_BACKOFF_STEPS"]

DEFAULT_HEADROOM = 0.10
MAX_BACKOFF_STEPS = 12
GRID_PER_PIECE = 200          # toppra grid intervals per piece (per lap for circles)
MAX_GRID = 4000
OUT_HZ = 100.0                # samples of the returned motion
MIN_SAMPLES_PER_PIECE = 64
MAX_SAMPLES_PER_PIECE = 50_000
WINDOW_FRACTION, WINDOW_MIN_S, WINDOW_MAX_S = 0.02, 0.04, 0.08


@dataclass(frozen=True)
class Piece:
    """A rest-to-rest stretch of path: ``path.evaluate(tau)`` for ``tau0 <= tau <= tau1``
    gives ``p, dp/dtau, d^2p/dtau^2``; ``laps`` scales its grid."""

    path: object
    tau0: float
    tau1: float
    laps: float = 1.0


@dataclass(frozen=True)
class TimeOptimalResult:
    feasible: bool
    duration_s: float | None
    trajectory: object | None       # a SampledTrajectory (or a time_scaled one)
    report: Report | None
    reason: str
    toppra_duration_s: float | None = None   # toppra's own (bang-bang) duration
    window_s: float | None = None
    backoff: float = 1.0                     # the final slow-down factor (1 = none)
    steps: int = 0                           # validations run
    max_jerk_m_s3: float | None = None       # max end-point jerk of the returned motion (exact)


class _Segment:
    """The straight path ``a + tau (b - a)``, ``0 <= tau <= 1`` (a line's way out or back:
    its own quintic timing would crawl at the ends)."""

    def __init__(self, a, b):
        self.a, self.d = np.asarray(a, dtype=float), np.asarray(b, dtype=float) - np.asarray(a)

    def evaluate(self, tau):
        tau = np.asarray(tau, dtype=float)[..., None]
        return self.a + tau * self.d, np.broadcast_to(self.d, tau.shape[:-1] + (2,)).copy(), \
            np.zeros(tau.shape[:-1] + (2,))


def path_pieces(traj) -> tuple[list[Piece], int]:
    """The rest-to-rest pieces of one cycle of ``traj`` and how often that cycle repeats."""
    if isinstance(traj, CircleTrajectory):
        flat = CircleTrajectory(traj.center_m, traj.radius_m, traj.period_s, traj.cycles,
                                traj.start_angle_rad, traj.direction, 0.0)
        return [Piece(flat, 0.0, traj.cycles * traj.period_s, traj.cycles)], 1
    if isinstance(traj, LineTrajectory):
        return [Piece(_Segment(traj.start_m, traj.end_m), 0.0, 1.0),
                Piece(_Segment(traj.end_m, traj.start_m), 0.0, 1.0)], traj.cycles
    if isinstance(traj, FreeformTrajectory):
        if traj.closed:
            flat = FreeformTrajectory(traj.waypoints_m, traj.duration_s, True, traj.cycles, 0.0)
            return [Piece(flat, 0.0, traj.cycles * traj.duration_s, traj.cycles)], 1
        D = traj.duration_s
        if traj.cycles == 1:
            return [Piece(traj, 0.0, D)], 1
        two = FreeformTrajectory(traj.waypoints_m, D, False, 2)
        pieces = [Piece(two, 0.0, D), Piece(two, D, 2 * D)]
        if traj.cycles % 2 == 0:
            return pieces, traj.cycles // 2
        return [*pieces * ((traj.cycles - 1) // 2), Piece(two, 0.0, D)], 1
    if isinstance(traj, SampledTrajectory):
        return [Piece(traj, float(traj.t_s[0]), float(traj.t_s[-1]))], 1
    raise TypeError(f"time_optimal: a circle, line, freeform or samples trajectory, got "
                    f"{type(traj).__name__}")


def _arc_grid(pc: Piece, n: int) -> np.ndarray:
    """``n + 1`` grid points of ``[tau0, tau1]`` evenly spaced in arc length plus turning:
    ``dm = |p'| (1 + L kappa / (2 pi)) dtau`` (L the piece's length, kappa its curvature),
    so a circle's grid is even in angle, a line's in length, and a drawn curve's sharp
    bends get the points they need (a path's own parameter may also crawl near its ends:
    an open curve's quartic ends)."""
    fine = np.linspace(pc.tau0, pc.tau1, 8 * n + 1)
    _, v, a = pc.path.evaluate(fine)
    speed = np.hypot(v[:, 0], v[:, 1])
    dtau = np.diff(fine)
    arc = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * dtau)])
    if not arc[-1] > 0.0:
        return np.linspace(pc.tau0, pc.tau1, n + 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        turn = np.abs(v[:, 0] * a[:, 1] - v[:, 1] * a[:, 0]) / speed**2   # kappa |p'|
    turn = np.where(np.isfinite(turn), turn, 0.0)
    dm = speed + arc[-1] / (2.0 * math.pi) * turn
    m = np.concatenate([[0.0], np.cumsum(0.5 * (dm[1:] + dm[:-1]) * dtau)])
    grid = np.interp(np.linspace(0.0, m[-1], n + 1), m, fine)
    grid[0], grid[-1] = pc.tau0, pc.tau1
    keep = np.concatenate([[True], np.diff(grid) > 1e-12 * (pc.tau1 - pc.tau0)])
    return grid[keep]


# -- step 2: toppra ------------------------------------------------------------------

def _constraint_data(leg: Leg, lim: Limits, piece: Piece, grid: np.ndarray, headroom: float):
    """Per grid point: the squared-rate bound from the speed limits (N+1,) and the rows
    ``a u + b x + c`` (normalised to |.| <= 1) of the acceleration and torque limits."""
    dev = leg.device
    p, ps, pss = piece.path.evaluate(grid)
    zero = np.zeros_like(p)
    rows, reach = _per_sample(leg, dev, Samples(grid, p, ps, pss))
    if not reach.all():
        i = int(np.flatnonzero(~reach)[0])
        raise _Unreachable(float(grid[i]))
    g_rows, _ = _per_sample(leg, dev, Samples(grid, p, zero, zero))
    a_rows, _ = _per_sample(leg, dev, Samples(grid, p, zero, ps))
    keep = 1.0 - headroom
    qs = np.stack([rows["hd"], rows["kd"]], -1)
    qss = np.stack([rows["hdd"], rows["kdd"]], -1)
    vmax = np.array([lim.max_speed_rad_s["hip"], lim.max_speed_rad_s["knee"]]) * keep
    with np.errstate(divide="ignore"):
        xcap = np.min((vmax / np.abs(qs)) ** 2, axis=1)
        if dev.actuator_kind == "escm" and lim.screw_max_speed_m_s is not None:
            ls = np.stack([rows["hip_lever"] * rows["hd"], rows["knee_lever"] * rows["kd"]], -1)
            xcap = np.minimum(xcap, np.min((keep * lim.screw_max_speed_m_s / np.abs(ls)) ** 2, axis=1))
    amax = np.array([lim.max_accel_rad_s2["hip"], lim.max_accel_rad_s2["knee"]]) * keep
    G = np.stack([g_rows[f"tau_{j}"] for j in ("hip", "knee", "ankle")], -1)
    A = np.stack([a_rows[f"tau_{j}"] for j in ("hip", "knee", "ankle")], -1) - G
    B = np.stack([rows[f"tau_{j}"] for j in ("hip", "knee", "ankle")], -1) - G
    T = np.array([lim.max_torque_nm[j] for j in ("hip", "knee", "ankle")])
    tlim = keep * T + headroom * np.abs(G)
    if np.any(np.abs(G) >= T):
        i = int(np.flatnonzero(np.any(np.abs(G) >= T, axis=1))[0])
        raise _Static(float(grid[i]))
    a = np.concatenate([qs / amax, A / tlim], axis=1)
    b = np.concatenate([qss / amax, B / tlim], axis=1)
    c = np.concatenate([np.zeros_like(qs), G / tlim], axis=1)
    # where the path's own parameter stops (an open curve's ends: dp/dtau = 0) the rows
    # bind nothing; the neighbour's rows bound the first and the last step instead
    speed = np.hypot(ps[:, 0], ps[:, 1])
    for end, nb in ((0, 1), (-1, -2)):
        if speed[end] <= 1e-9 * max(float(speed.max()), 1e-300):
            a[end], b[end], c[end] = a[nb], b[nb], c[nb]
    bad = ~(np.isfinite(a).all(1) & np.isfinite(b).all(1) & np.isfinite(c).all(1))
    if bad.any():  # a removable singularity the validator interpolates: take the neighbours'
        good = ~bad
        for arr in (a, b, c):
            for k in range(arr.shape[1]):
                arr[bad, k] = np.interp(grid[bad], grid[good], arr[good, k])
    return xcap, a, b, c


class _Unreachable(Exception):
    pass


class _Static(Exception):
    pass


def _toppra(xcap, a, b, c, grid):
    """``x = tau_dot^2`` at the grid points, rest to rest (None: not controllable)."""
    import toppra
    import toppra.algorithm as algo
    import toppra.constraint as tc

    toppra.setup_logging("ERROR")
    # first-order interpolation (toppra's "Interpolation" discretisation): the rows of
    # step i hold at both of its ends, at (u, x) and at (u, x + 2 delta u)
    d = np.diff(grid)[:, None]
    a = np.concatenate([a, np.vstack([a[1:] + 2.0 * d * b[1:], a[-1:]])], axis=1)
    b = np.concatenate([b, np.vstack([b[1:], b[-1:]])], axis=1)
    c = np.concatenate([c, np.vstack([c[1:], c[-1:]])], axis=1)
    m = a.shape[1]

    class _Rows(tc.LinearConstraint):
        def __init__(self):
            super().__init__()
            self.identical = True
            self.dof = 1

        def compute_constraint_params(self, path, gridpoints):
            F = np.vstack([np.eye(m), -np.eye(m)])
            g = np.ones(2 * m)
            xb = np.column_stack([np.zeros_like(xcap), np.minimum(xcap, 1e12)])
            return a, b, c, F, g, None, xb

    class _Path:
        dof = 1
        path_interval = np.array([grid[0], grid[-1]])

    try:
        inst = algo.TOPPRA([_Rows()], _Path(), gridpoints=grid, solver_wrapper="seidel")
        _, sd, _ = inst.compute_parameterization(0.0, 0.0)
    except (ValueError, ArithmeticError, IndexError):  # a degenerate problem: not timed
        return None
    if sd is None or not np.all(np.isfinite(sd)):
        return None
    x = np.maximum(np.asarray(sd, dtype=float), 0.0) ** 2
    if np.any((x[:-1] + x[1:]) <= 0.0):  # the path would have to stop inside a step
        return None
    return x


# -- step 3: the smoothed time law -----------------------------------------------------

@dataclass(frozen=True)
class _Law:
    """toppra's law: knots ``t`` (N+1,), ``tau``, rate ``r``, constant accel ``u`` (N,)."""

    t: np.ndarray
    tau: np.ndarray
    r: np.ndarray
    u: np.ndarray
    Phi: np.ndarray   # integral of tau from t[0] at the knots

    @property
    def duration_s(self) -> float:
        return float(self.t[-1] - self.t[0])

    def eval(self, tt):
        """tau, r, u, Phi at times ``tt`` (rest before 0 and after the end)."""
        t, T = self.t, self.t[-1]
        tc = np.clip(tt, 0.0, T)
        i = np.clip(np.searchsorted(t, tc, side="right") - 1, 0, t.shape[0] - 2)
        d = tc - t[i]
        r0, u0, x0 = self.r[i], self.u[i], self.tau[i]
        tau = x0 + r0 * d + 0.5 * u0 * d * d
        r = r0 + u0 * d
        Phi = self.Phi[i] + x0 * d + 0.5 * r0 * d * d + u0 * d**3 / 6.0
        before, after = tt < 0.0, tt > T
        Phi = np.where(before, 0.0, np.where(after, self.Phi[-1] + self.tau[-1] * (tt - T), Phi))
        u = np.where(before | after, 0.0, u0)
        r = np.where(before | after, 0.0, r)
        return tau, r, u, Phi


def _law(grid: np.ndarray, x: np.ndarray) -> _Law:
    sd = np.sqrt(x)
    dtau = np.diff(grid)
    dt = 2.0 * dtau / (sd[:-1] + sd[1:])
    u = (x[1:] - x[:-1]) / (2.0 * dtau)
    t = np.concatenate([[0.0], np.cumsum(dt)])
    tau = grid - grid[0]
    Phi = np.concatenate([[0.0], np.cumsum(tau[:-1] * dt + 0.5 * sd[:-1] * dt**2 + u * dt**3 / 6.0)])
    return _Law(t, tau, sd, u, Phi)


def smooth_law(law: _Law, w: float, tt):
    """The box-averaged law at times ``tt`` of ``[0, T + w]``: ``tau, tau_dot, tau_ddot``
    (module docstring, step 3)."""
    tau_p, r_p, _, Phi_p = law.eval(tt)   # the window [t - w, t] (shifted by w/2)
    tau_m, r_m, _, Phi_m = law.eval(tt - w)
    return (Phi_p - Phi_m) / w, (tau_p - tau_m) / w, (r_p - r_m) / w


# -- the whole ---------------------------------------------------------------------------

def _window(T: float) -> float:
    return min(WINDOW_MAX_S, max(WINDOW_MIN_S, WINDOW_FRACTION * T))


#: checks that no timing changes (the path itself fails them)
_GEOMETRIC = {"workspace", "actuator_stroke"}


def _backoff_factor(rep: Report) -> float:
    """How much slower to play a motion that failed: from its failing checks' ratios
    (speed ~ 1/c, acceleration and torque ~ 1/c^2), at least 1 %."""
    f = 1.01
    for ch in rep.checks:
        if ch.ok or ch.severity != "error" or ch.worst is None or not ch.limit:
            continue
        ratio = abs(float(ch.worst)) / abs(float(ch.limit))
        if not math.isfinite(ratio):
            continue
        if ch.name in ("joint_speed", "actuator_speed"):
            f = max(f, ratio * 1.002)
        elif ch.name in ("joint_acceleration", "joint_torque"):
            f = max(f, math.sqrt(ratio) * 1.002)
    return min(f, 2.0)


def _sample_piece(pc: Piece, law: _Law, w: float, D: float, max_step_m: float):
    """The smoothed motion of one piece at times ``(0, D]`` and its points there, sampled
    at ``OUT_HZ`` (at least ``MIN_SAMPLES_PER_PIECE``) and denser until neighbouring
    points lie within 0.8 ``max_step_m`` (at most about ``MAX_SAMPLES_PER_PIECE``)."""
    n = max(MIN_SAMPLES_PER_PIECE, int(math.ceil(D * OUT_HZ)))
    while True:  # samples well within the validator's largest step
        tt = np.linspace(0.0, D, n + 1)
        tau, _, _ = smooth_law(law, w, tt)
        tau[-1] = law.tau[-1]
        p, _, _ = pc.path.evaluate(pc.tau0 + np.clip(tau, 0.0, law.tau[-1]))
        step = float(np.max(np.hypot(*np.diff(p, axis=0).T)))
        if step <= 0.8 * max_step_m or n >= MAX_SAMPLES_PER_PIECE:
            break
        n = int(math.ceil(n * min(4.0, 1.05 * step / (0.8 * max_step_m))))
    return tt[1:], p[1:]


def time_optimal(leg: Leg, trajectory, limits: Limits | None = None, *,
                 headroom: float = DEFAULT_HEADROOM, window_s: float | None = None,
                 sample_hz: float = 100.0, max_value_s: float = 600.0) -> TimeOptimalResult:
    """The time-optimal, jerk-bounded, validated timing of ``trajectory``'s path.

    Args:
        trajectory: a trajectory value (SI).
        headroom: fraction of every limit left free by the planner (0 <= h < 0.5).
        window_s: the averaging window (None: 2 % of toppra's duration, 0.04..0.08 s).
        sample_hz: density of the returned report's samples only.
        max_value_s: give up above this total duration.

    Raises:
        InputError: a bad ``headroom`` or ``window_s``, or a trajectory the time-optimal
            timing cannot take.
    """
    base = trajectory
    if not (isinstance(headroom, (int, float)) and math.isfinite(headroom) and 0.0 <= headroom < 0.5):
        raise InputError("headroom", headroom, "0 <= headroom < 0.5")
    if window_s is not None and not (isinstance(window_s, (int, float)) and math.isfinite(window_s)
                                     and 0.0 < window_s <= 5.0):
        raise InputError("jerk_window_s", window_s, "0 < jerk_window_s <= 5 s")
    lim = limits or make_limits(leg.device)
    pieces, repeat = path_pieces(base)

    laws = []
    for pc in pieces:
        n = int(min(MAX_GRID, max(GRID_PER_PIECE, round(GRID_PER_PIECE * pc.laps))))
        grid = _arc_grid(pc, n)
        try:
            xcap, a, b, c = _constraint_data(leg, lim, pc, grid, float(headroom))
        except (_Unreachable, _Static) as e:
            return _refused(leg, base, lim, sample_hz, e)
        x = _toppra(xcap, a, b, c, grid)
        if x is None:
            return _refused(leg, base, lim, sample_hz, None)
        law = _law(grid, x)
        if not (np.all(np.isfinite(law.t)) and np.all(np.isfinite(law.Phi))):
            return _refused(leg, base, lim, sample_hz, None)
        laws.append((pc, grid, law))
    t_top = repeat * sum(law.duration_s for _, _, law in laws)
    n_out = repeat * sum(max(MIN_SAMPLES_PER_PIECE, math.ceil((law.duration_s + _window(law.duration_s))
                                                              * OUT_HZ)) for _, _, law in laws)
    if 4 * n_out > MAX_FASTEST_CHECK_POINTS:
        raise InputError("trajectory", n_out, f"at most {MAX_FASTEST_CHECK_POINTS // 4} samples "
                         "of the time-optimal motion", "this motion is too long to time "
                         "time-optimally: fewer cycles or waypoints")

    # the smoothed motion, sampled piece by piece
    ts, ps = [np.zeros(1)], [pieces[0].path.evaluate(np.array([pieces[0].tau0]))[0]]
    t_end = 0.0
    ws = []
    for _ in range(repeat):
        for pc, _grid, law in laws:
            w = float(window_s) if window_s is not None else _window(law.duration_s)
            ws.append(w)
            D = law.duration_s + w
            tt, p = _sample_piece(pc, law, w, D, lim.max_step_m)
            ts.append(t_end + tt)
            ps.append(p)
            t_end += D
    t_all = np.concatenate(ts)
    p_all = np.concatenate(ps)
    motion = SampledTrajectory(t_all, p_all)
    n_check = motion.check_segments().n_points
    if n_check > MAX_FASTEST_CHECK_POINTS:
        raise InputError("trajectory", n_check, f"at most {MAX_FASTEST_CHECK_POINTS} check points",
                         "this motion is too long to time: fewer cycles or waypoints")

    factor, steps = 1.0, 0
    while True:
        cand = motion if factor == 1.0 else time_scaled(motion, 1.0 / factor)
        rep = validate_motion(leg, cand, lim, sample_hz=sample_hz)
        steps += 1
        dur = float(cand.total_duration_s)
        if rep.valid:
            jerk = 6.0 * float(np.max(np.hypot(motion.coefficients[:, 3, 0],
                                               motion.coefficients[:, 3, 1]))) / factor**3
            return TimeOptimalResult(True, dur, cand, rep,
                                     f"time-optimal timing that passes every check: {dur:.2f} s",
                                     t_top, max(ws), factor, steps, jerk)
        if steps >= MAX_BACKOFF_STEPS or dur > max_value_s or set(rep.failed) & _GEOMETRIC:
            return TimeOptimalResult(False, None, None, rep,
                                     "no time-optimal timing passes: " + ", ".join(rep.failed),
                                     t_top, max(ws), factor, steps)
        factor *= _backoff_factor(rep)


def _refused(leg, base, lim, sample_hz, exc) -> TimeOptimalResult:
    """The path cannot be timed: the report of its given timing says why."""
    rep = validate_motion(leg, base, lim, sample_hz=sample_hz)
    if isinstance(exc, _Unreachable):
        why = "the path leaves the leg's reach"
    elif isinstance(exc, _Static):
        why = "holding the leg still on the path needs more torque than allowed"
    else:
        why = "no speed along the path meets every limit"
    failed = ", ".join(rep.failed) if not rep.valid else why
    return TimeOptimalResult(False, None, None, rep, f"no time-optimal timing: {why} ({failed})")
